"""The fields of a Salvietti et al. scenario (§V): the dataclasses that
``yaml_load_typed`` fills from ``diagrams/*.scenarios.yaml``, every field
commented. Loading and validation: scenarios.py.

No ``from __future__ import annotations``: yaml_load_typed reads the fields'
real types.
"""

import dataclasses

from pydrake.common.schema import Transform
from pydrake.multibody.plant import MultibodyPlantConfig

from drake_synergy.object_mapping.sipc_params import SipcParams
from drake_synergy.synergies.profiles import Knots, Ramp, Sinusoid

# A constant force on the object's centre during a time window (force in
# world, N; window [start, end), s): the stand's own (systems.ObjectSupport).
from drake_synergy.systems.object_support_config import Disturbance


@dataclasses.dataclass
class Sipc:
    """The s-IPC (Salvietti et al. §III) driven by the virtual sphere (§IV)."""

    # Stiffnesses, damping ratio and damping refresh period of the s-IPC.
    params: SipcParams = dataclasses.field(default_factory=SipcParams)
    # α of eq. (11): rest-length rate per relative sphere-radius rate.
    alpha: float = 0.2
    # True: each finger's initial rest length is its fingertip-centroid
    # distance l_off minus that tip's gap to the object at t = 0
    # (physics.contact_gaps): the springs start with the tips at contact and
    # zero force, so the grip comes from the mapped synergy (eqs. (4), (11))
    # alone; ``preload`` is then ignored.
    preload_to_contact: bool = True
    # Otherwise the rest lengths are l_off minus this (m, >= 0); make_diagram
    # rejects a preload larger than the smallest fingertip gap (a squeeze
    # that does not come from the synergy).
    preload: float = 0.0
    # Period (s) at which the sphere twist is integrated into the references
    # (and so the mapper evaluated): human synergy motion is slow (profiles
    # change over ~1 s). 50 Hz instead of 100 Hz changes the default run's
    # tracking RMS by 0.02 mm and the contact-loss displacement by < 0.1 mm,
    # and cuts the closed loop's overhead ratio by ~0.1.
    reference_period: float = 0.02


@dataclasses.dataclass
class JointMapping:
    """The baseline: eq. (5) joint-space mapping integrated into joint
    references, tracked by a joint impedance controller with gravity
    compensation."""

    # Joint stiffness (N m/rad) and damping (N m s/rad), per independent joint.
    kp: float = 3.0
    kd: float = 0.05
    # True: each finger's initial joint references are its initial joints
    # plus the flexion offset that brings the finger onto the object at t = 0
    # (physics.contact_flexion_offsets), the s-IPC's "preload only to
    # contact"; ``preload`` is then ignored.
    preload_to_contact: bool = False
    # Otherwise the initial joint references are the initial joints plus this
    # closing offset on every flexion joint (rad).
    preload: float = 0.15
    # With preload_to_contact: added to every flexion joint's contact offset
    # (rad; negative opens). The grip's knob of the baseline, as eq. (11)'s
    # alpha is the s-IPC's (robustness.match_grip sets it so that both
    # controllers hold the object with the same grip).
    contact_preload: float = 0.0
    # Period (s) at which the mapped joint velocities are integrated (and so
    # the eq. (5) mapping evaluated).
    reference_period: float = 0.01


# Where the object starts in a shipped hand's palm when a scenario does not
# say (m): the DLR Hand II's ball grasp (sipc_ball_grasp).
SHIPPED_HAND_OBJECT_POSITION = (0.0, 0.0924, 0.074)


@dataclasses.dataclass
class GraspedObject:
    """The object and where it starts."""

    # One of models.OBJECT_NAMES.
    name: str = "ball"
    # Lengths scaled by this, mass by its cube (> 0).
    scale: float = 1.0
    # Position of the object centre in the robot palm frame (m). Empty: for
    # a shipped hand SHIPPED_HAND_OBJECT_POSITION (the DLR Hand II's ball
    # grasp); for a hand of your own, with initial_positions empty too, the
    # generic grasp start (experiments/salvietti/grasp_start.py), which
    # prints what it chose.
    position_in_palm: list[float] = dataclasses.field(default_factory=list)
    # Coulomb friction of the object (>= 0); None keeps the model's.
    friction: float | None = None
    # Mass of the object (kg, > 0); None: the model's, scaled with its size.
    mass: float | None = None


@dataclasses.dataclass
class ContactLoss:
    """One finger's actuation cut at a time: the finger goes limp (and so
    loses its contact). Not the paper's case, a finger that is still
    controlled and loses contact (FingerBlock, FingertipPull); kept as one
    perturbation among these."""

    # A finger of the robot hand.
    finger: str = "index"
    # Simulated time of the loss (s, >= 0).
    time: float = 2.0


@dataclasses.dataclass
class FingerBlock:
    """One finger jammed from a time on: its independent joints are locked
    (Drake's Joint::Lock; their followers keep to them through the
    couplings), so it cannot follow the mapped motion while it stays
    controlled."""

    # A finger of the robot hand.
    finger: str = "index"
    # Simulated time (s, >= 0) from which the finger is jammed.
    time: float = 2.0


@dataclasses.dataclass
class FingertipPull:
    """An external force that pulls one fingertip off the object for a time
    window, then lets go: the finger stays controlled and loses its
    contact (the paper's "contact lost")."""

    # A finger of the robot hand.
    finger: str = "index"
    # Magnitude (N, >= 0), on the tip point, directed from the object's
    # centre to the tip.
    force: float = 3.0
    # Window [start, end) in simulated time (s).
    start: float = 2.0
    end: float = 2.5


@dataclasses.dataclass
class Visualization:
    """What the HTML replay shows."""

    # Draw the paradigmatic hand beside the robot, moving along the synergies.
    show_human_hand: bool = True
    # Human palm position in the robot palm frame (m), fingers aligned.
    human_offset: list[float] = dataclasses.field(
        default_factory=lambda: [0.25, 0.0, 0.0]
    )
    # Recording frame period (s, > 0).
    publish_period: float = 1.0 / 30.0
    # Draw the object opaque; by default it is translucent, so that the
    # s-IPC's virtual object frame and springs inside it show.
    opaque_object: bool = False


@dataclasses.dataclass
class Scenario:
    """One run of the synergy → virtual sphere → hand-controller pipeline."""

    # The robot hand: a shipped hand (dlr_hand_ii, schunk_s5fh) or a hand
    # description file (.yaml, relative to the scenario file; drake-synergy
    # import-hand writes one for a third-party model).
    hand: str = "dlr_hand_ii"
    # Pose of the robot palm in world.
    X_WP: Transform = dataclasses.field(default_factory=Transform)
    # True: X_WP's rotation is replaced by the palm facing down (its hand
    # description's palm_normal along world -z, the fingers along +x), so
    # that gravity pulls the object out of the hand; its translation stays.
    palm_down: bool = False
    # Independent joint positions of the robot hand at t = 0 (rad). Empty:
    # all zero for a shipped hand; for a hand of your own (with
    # object.position_in_palm empty too) the generic grasp start.
    initial_positions: list[float] = dataclasses.field(default_factory=list)
    # The simulation plant (SAP with point contact: the hands have coupled
    # joints, which SAP supports).
    plant_config: MultibodyPlantConfig = dataclasses.field(
        default_factory=lambda: MultibodyPlantConfig(
            time_step=1e-3,
            discrete_contact_approximation="sap",
            contact_model="point",
        )
    )
    # The grasped object.
    object: GraspedObject = dataclasses.field(default_factory=GraspedObject)
    # Synergy basis: "default" (the project's own) or a CSV path; how many.
    synergies: str = "default"
    num_synergies: int = 2
    # Synergy activations over time.
    profile: Knots | Ramp | Sinusoid = dataclasses.field(
        default_factory=lambda: Ramp(
            start_time=0.2, duration=1.0, start=[0, 0], end=[1, 0]
        )
    )
    # The hand controller: !Sipc {...} or !JointMapping {...}.
    controller: Sipc | JointMapping = dataclasses.field(default_factory=Sipc)
    # The controller's output is sampled and held every control_period (s)
    # (a real hand's control loop); 0: evaluated at every plant step.
    control_period: float = 0.0
    # A support force cancels the object's gravity until this time (s); < 0:
    # no support.
    support_release_time: float = 1.5
    # Perturbations: one finger's actuation cut (contact_loss), one finger
    # jammed (finger_block), fingertips pulled off the object
    # (fingertip_pulls), forces on the object (disturbances, below).
    contact_loss: ContactLoss | None = None
    finger_block: FingerBlock | None = None
    fingertip_pulls: list[FingertipPull] = dataclasses.field(default_factory=list)
    # Joint-sensor noise seen by the controller: standard deviation (rad)
    # of the measured joint positions (velocities get 10x that, rad/s), and
    # its seed.
    joint_noise_std: float = 0.0
    noise_seed: int = 0
    # External disturbance forces on the object.
    disturbances: list[Disturbance] = dataclasses.field(default_factory=list)
    # Simulated duration (s, > 0).
    duration: float = 3.0
    # Sampling period of the logs behind the metrics and plots (s, > 0);
    # peaks shorter than it (e.g. of contact forces) can be missed. Each
    # sample costs ~0.3 ms of wall time.
    log_period: float = 0.02
    # What the replay shows.
    visualization: Visualization = dataclasses.field(default_factory=Visualization)
