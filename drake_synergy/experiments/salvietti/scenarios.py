"""Scenarios of the object-based mapping + s-IPC experiments (Salvietti et al. §V).

A scenario is a dataclass loaded with ``yaml_load_typed`` from
``diagrams/*.scenarios.yaml``, where several named scenarios share one file
and reuse each other through YAML anchors. ``load_scenario(name)`` finds a
named scenario in the shipped files; ``validate`` checks every field before
any simulation.
"""

import dataclasses
import math
from pathlib import Path

from pydrake.common.schema import Transform
from pydrake.multibody.plant import MultibodyPlantConfig

from drake_synergy.experiments import scenario_files as _scenario_files
from drake_synergy.experiments.scenario_files import (  # apply_override: --set
    apply_override as apply_override,
)
from drake_synergy.experiments.scenario_files import top_level_keys
from drake_synergy.hands import models
from drake_synergy.hands.object_definitions import OBJECTS, scaled_size
from drake_synergy.object_mapping.sipc_params import SipcParams
from drake_synergy.synergies import profiles
from drake_synergy.synergies.profiles import Knots, Ramp, Sinusoid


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
class Disturbance:
    """A constant force on the object's centre during a time window."""

    # Force in world (N).
    force: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Window [start, end) in simulated time (s).
    start: float = 0.0
    end: float = 0.0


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


# A run lasts at least this many control periods (control_period, or the
# plant's time step without one): shorter, its metrics mean nothing.
MIN_CONTROL_PERIODS = 5

# The S5FH grasps of Ficuciello et al. have their own schema (s5fh_experiment).
_OTHER_SCHEMAS = ("s5fh.scenarios.yaml",)


def scenario_files() -> list[Path]:
    """The shipped files of Scenario-schema scenarios."""
    paths = models.data_folder("diagrams").glob("*.scenarios.yaml")
    return sorted(p for p in paths if p.name not in _OTHER_SCHEMAS)


def scenario_names() -> list[str]:
    """Every named scenario in the shipped files, in file order."""
    return [name for path in scenario_files() for name in top_level_keys(path)]


def _file_of(name: str) -> Path:
    for path in scenario_files():
        if name in top_level_keys(path):
            return path
    if Path(name).is_dir():  # e.g. `run diagrams`: say so, not "unknown"
        _scenario_files.check_is_file(Path(name))
    raise ValueError(
        f"unknown scenario {name!r}; the scenarios are: {', '.join(scenario_names())}"
    )


def load_scenario(name: str, *, text: str | None = None) -> Scenario:
    """The named scenario of the shipped files (or of ``text``), validated.

    ``name`` may also be a file of your own, ``FILE.yaml[:NAME]`` (see
    load_scenario_file). Every error is one ValueError line naming the file,
    the scenario and the field (a YAML syntax error: the line and column).
    """
    if text is not None:
        scenario = _scenario_files.load_typed(Scenario, name=name, text=text)
        where = "scenario text"
    elif _scenario_files.is_file_reference(name):
        return load_scenario_file(*_scenario_files.split_file_reference(name))
    else:
        path = _file_of(name)
        scenario = _scenario_files.load_typed(Scenario, name=name, filename=path)
        where = _scenario_files.shown(path)
    _scenario_files.set_origin(scenario, where, name)
    validate(scenario)
    with _scenario_files.errors_from(_scenario_files.origin_of(scenario)):
        complete_start(scenario)
    return scenario


def load_scenario_file(path: str | Path, name: str | None = None) -> Scenario:
    """Scenario ``name`` of the YAML file ``path`` (fields: Scenario),
    validated. Without a name: the file's only scenario, or the whole file
    when it is one bare scenario (its top-level keys are Scenario fields)."""
    path = Path(path)
    _scenario_files.check_is_file(path)
    child = _scenario_files.resolve_name(path, name, Scenario)
    scenario = _scenario_files.load_typed(Scenario, name=child, filename=path)
    _hand_relative_to(scenario, path)
    _scenario_files.set_origin(scenario, str(path), child)
    validate(scenario)
    with _scenario_files.errors_from(_scenario_files.origin_of(scenario)):
        complete_start(scenario)
    return scenario


def scenario_descriptions() -> dict[str, str]:
    """{name: one-line description} of the shipped scenarios (the first
    sentence of the comment above each in its file)."""
    found = {}
    for path in scenario_files():
        found.update(_scenario_files.descriptions(path))
    return {name: found.get(name, "") for name in scenario_names()}


def object_radius(scenario: Scenario) -> float:
    """The object's radius (m): a sphere's or a cylinder's, else half the
    box's smallest extent."""
    size = scaled_size(scenario.object.name, scenario.object.scale)
    if OBJECTS[scenario.object.name].shape in ("sphere", "cylinder"):
        return float(size[0])
    return 0.5 * float(min(size))


def complete_start(scenario: Scenario, log=None) -> None:
    """Fills what a scenario left to the rules, in place: the palm facing
    down (palm_down); an empty object.position_in_palm of a shipped hand
    (SHIPPED_HAND_OBJECT_POSITION); for a hand of your own, when both
    initial_positions and object.position_in_palm are empty, the generic
    grasp start (printed to stderr, or to ``log``, so that it can be pinned
    in the file)."""
    import sys

    from drake_synergy.experiments.salvietti import grasp_start

    spec = scenario_hand(scenario)
    if scenario.palm_down:
        from pydrake.math import RigidTransform, RotationMatrix

        X_WP = scenario.X_WP.GetDeterministicValue()
        R_WP = RotationMatrix(grasp_start.palm_down_rotation(spec))
        scenario.X_WP = Transform(RigidTransform(R_WP, X_WP.translation()))
    obj = scenario.object
    if obj.position_in_palm:
        return
    if spec.shipped:
        obj.position_in_palm = list(SHIPPED_HAND_OBJECT_POSITION)
        return
    if scenario.initial_positions:
        _fail(
            "object.position_in_palm",
            "3 values when initial_positions is given (or leave both out for "
            "the generic grasp start)",
            obj.position_in_palm,
        )
    start = grasp_start.grasp_start(spec, object_radius(scenario))
    if not start.reached:
        raise ValueError(
            "scenario fields initial_positions and object.position_in_palm: the "
            f"generic grasp start cannot surround the {obj.name} with "
            f"{spec.name}'s fingertips; the closest it got: "
            + start.summary(spec).split(": ", 1)[1]
            + "; give both fields"
        )
    scenario.initial_positions = [float(v) for v in start.q_independent]
    obj.position_in_palm = [float(v) for v in start.position_in_palm]
    (log or (lambda line: print(line, file=sys.stderr)))(start.summary(spec))


def scenario_hand(scenario: Scenario) -> models.HandSpec:
    """The scenario's robot hand (a relative description path was made
    absolute, relative to its scenario file, when the file was loaded)."""
    return models.resolve_hand(scenario.hand)


def _hand_relative_to(scenario: Scenario, path: Path) -> None:
    """A relative hand description path, made relative to the scenario file."""
    hand = str(scenario.hand)
    if hand.endswith((".yaml", ".yml")) and not Path(hand).is_absolute():
        scenario.hand = str((path.parent / hand).resolve())


def _fail(field: str, allowed: str, got) -> None:
    raise ValueError(f"scenario field {field} must be {allowed}, got {got!r}")


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


def validate(scenario: Scenario) -> None:
    """Raises ValueError naming the first bad field and its allowed range,
    after the file and scenario the scenario was loaded from (if it was)."""
    with _scenario_files.errors_from(_scenario_files.origin_of(scenario)):
        _validate_fields(scenario)


def _validate_fields(scenario: Scenario) -> None:
    non_finite = _scenario_files.non_finite_field(scenario)
    if non_finite is not None:
        field, value = non_finite
        if field == "duration":  # e.g. --duration inf
            raise ValueError(
                f"scenario field duration must be a finite time (s), got {value}; "
                "for a session that lasts until you stop it, use run --interactive"
            )
        _fail(field, "a finite number (not NaN or infinity)", value)
    if not (_finite(scenario.log_period) and scenario.log_period > 0):
        _fail("log_period", "> 0 (s)", scenario.log_period)
    robots = [h for h in models.HAND_NAMES if h != "paradigmatic_hand"]
    if scenario.hand not in robots and not str(scenario.hand).endswith(
        (".yaml", ".yml")
    ):
        _fail("hand", f"one of {robots} or a hand description (.yaml)", scenario.hand)
    try:
        spec = scenario_hand(scenario)
        spec.check_fully_actuated()
    except ValueError as error:
        raise ValueError(f"scenario field hand: {error}") from None
    n_ind = len(spec.independent_joint_names)
    if scenario.initial_positions and len(scenario.initial_positions) != n_ind:
        _fail(
            "initial_positions",
            f"empty or {n_ind} values (independent joints of {scenario.hand})",
            scenario.initial_positions,
        )
    config = scenario.plant_config
    if not (_finite(config.time_step) and config.time_step > 0):
        _fail("plant_config.time_step", "> 0 (a discrete SAP plant)", config.time_step)
    if config.discrete_contact_approximation != "sap":
        _fail(
            "plant_config.discrete_contact_approximation",
            '"sap" (the hands have coupled joints)',
            config.discrete_contact_approximation,
        )
    obj = scenario.object
    if obj.name not in models.OBJECT_NAMES:
        _fail("object.name", f"one of {list(models.OBJECT_NAMES)}", obj.name)
    if not (_finite(obj.scale) and obj.scale > 0):
        _fail("object.scale", "> 0", obj.scale)
    if obj.position_in_palm and (
        len(obj.position_in_palm) != 3 or not all(map(_finite, obj.position_in_palm))
    ):
        _fail(
            "object.position_in_palm",
            "3 finite values (m), or empty (the generic grasp start)",
            obj.position_in_palm,
        )
    if obj.friction is not None and not (_finite(obj.friction) and obj.friction >= 0):
        _fail("object.friction", ">= 0", obj.friction)
    if obj.mass is not None and not (_finite(obj.mass) and obj.mass > 0):
        _fail("object.mass", "> 0 (kg)", obj.mass)
    if not (isinstance(scenario.num_synergies, int) and scenario.num_synergies >= 1):
        _fail("num_synergies", "an integer >= 1", scenario.num_synergies)
    if scenario.synergies == "default":
        from drake_synergy.synergies.basis import default_paradigmatic_size

        size = default_paradigmatic_size()
        if scenario.num_synergies > size:
            _fail(
                "num_synergies",
                f"<= {size} (the size of the default basis)",
                scenario.num_synergies,
            )
    try:
        profiles.validate(scenario.profile, scenario.num_synergies)
    except ValueError as error:
        raise ValueError(f"scenario field profile: {error}") from None
    controller = scenario.controller
    if isinstance(controller, Sipc):
        try:
            controller.params.validate(spec.num_fingers)
        except ValueError as error:
            raise ValueError(f"scenario field controller.params: {error}") from None
        if not (_finite(controller.alpha) and controller.alpha >= 0):
            _fail("controller.alpha", ">= 0", controller.alpha)
        if not (_finite(controller.preload) and controller.preload >= 0):
            _fail("controller.preload", ">= 0 (m)", controller.preload)
        if not (
            _finite(controller.reference_period) and controller.reference_period > 0
        ):
            _fail("controller.reference_period", "> 0 (s)", controller.reference_period)
    else:
        for field in ("kp", "kd"):
            value = getattr(controller, field)
            if not (_finite(value) and value > 0):
                _fail(f"controller.{field}", "> 0", value)
        if not _finite(controller.preload):
            _fail("controller.preload", "finite (rad)", controller.preload)
        if not _finite(controller.contact_preload):
            _fail(
                "controller.contact_preload", "finite (rad)", controller.contact_preload
            )
        if not (
            _finite(controller.reference_period) and controller.reference_period > 0
        ):
            _fail("controller.reference_period", "> 0 (s)", controller.reference_period)
    if not (_finite(scenario.joint_noise_std) and scenario.joint_noise_std >= 0):
        _fail("joint_noise_std", ">= 0 (rad)", scenario.joint_noise_std)
    if not (_finite(scenario.control_period) and scenario.control_period >= 0):
        _fail("control_period", ">= 0 (s)", scenario.control_period)
    if not (_finite(scenario.support_release_time)):
        _fail("support_release_time", "finite (s)", scenario.support_release_time)
    # A finger struck from a time on: its actuation cut, or jammed.
    for field in ("contact_loss", "finger_block"):
        struck = getattr(scenario, field)
        if struck is None:
            continue
        if struck.finger not in spec.fingers:
            _fail(f"{field}.finger", f"one of {list(spec.fingers)}", struck.finger)
        if not (_finite(struck.time) and struck.time >= 0):
            _fail(f"{field}.time", ">= 0 (s)", struck.time)
    for k, pull in enumerate(scenario.fingertip_pulls):
        if pull.finger not in spec.fingers:
            _fail(
                f"fingertip_pulls[{k}].finger",
                f"one of {list(spec.fingers)}",
                pull.finger,
            )
        if not (_finite(pull.force) and pull.force >= 0):
            _fail(f"fingertip_pulls[{k}].force", ">= 0 (N)", pull.force)
        if not (_finite(pull.start) and _finite(pull.end) and pull.end >= pull.start):
            _fail(f"fingertip_pulls[{k}].end", ">= start (finite, s)", pull.end)
    for k, disturbance in enumerate(scenario.disturbances):
        if len(disturbance.force) != 3 or not all(map(_finite, disturbance.force)):
            _fail(f"disturbances[{k}].force", "3 finite values (N)", disturbance.force)
        if not (disturbance.end >= disturbance.start):
            _fail(f"disturbances[{k}].end", ">= start", disturbance.end)
    if not (_finite(scenario.duration) and scenario.duration > 0):
        _fail("duration", "> 0 (s)", scenario.duration)
    control_period = scenario.control_period or config.time_step
    shortest = MIN_CONTROL_PERIODS * control_period
    if scenario.duration < shortest - 1e-12:
        _fail(
            "duration",
            f">= {shortest:g} s ({MIN_CONTROL_PERIODS} control periods of "
            f"{control_period:g} s)",
            scenario.duration,
        )
    vis = scenario.visualization
    if not (_finite(vis.publish_period) and vis.publish_period > 0):
        _fail("visualization.publish_period", "> 0 (s)", vis.publish_period)
    if len(vis.human_offset) != 3:
        _fail("visualization.human_offset", "3 values (m)", vis.human_offset)
