"""Where an S5FH grasp of Table II starts, its plant and stand, and the
stepping to the stand's release and through the hold.

The stand (§V: objects "held up by supports appropriate to the grasp ...
always disposed in the same position") is released once every employed
finger has a frozen motor (§IV-C), or at a time-out; ``advance`` runs the
simulator to that release and then for the hold. grasp_run adds the
servos, the set-point ramp, the CLIK and the logs.
"""

import dataclasses

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import EventStatus

from drake_synergy.experiments.ficuciello.grasp_setup import GraspSetup, grasp_setup
from drake_synergy.experiments.ficuciello.placement import (
    FINGER_MOTORS,
    HandObjectGeometry,
    object_model,
    object_start_pose,
    preshape_for,
    start_motors,
)
from drake_synergy.experiments.ficuciello.scenarios import (
    HAND_NAME,
    S5fhGraspScenario,
)
from drake_synergy.hands import models
from drake_synergy.s5fh import grasp_library
from drake_synergy.s5fh.object_geometry import ObjectModel
from drake_synergy.systems.object_support import ObjectSupport, ReleaseRule
from drake_synergy.systems.object_support_config import ObjectSupportConfig


@dataclasses.dataclass
class GraspStart:
    """Where a grasp starts: its pre-shape, the synergies, the hand's motors
    and the object's pose (palm frame) at t = 0, with the depths of the
    pre-shape's employed fingertips in the object (placement.StandPose)."""

    entry: grasp_library.PreshapeEntry
    S_s: np.ndarray
    m_bar: np.ndarray
    employed: list
    m_start: np.ndarray
    p_PO: np.ndarray
    R_PO: np.ndarray
    preshape_depths: dict
    # The placed object (shape, scaled size, pose): the model the CLIK and
    # the measure use, moved to the object's pose where it is measured.
    object: ObjectModel
    # What the start was computed from (the scenario's grasp fields).
    setup: GraspSetup


def grasp_start(scenario: S5fhGraspScenario) -> GraspStart:
    """The start of a validated scenario (the pre-shape, the start motors,
    the stand position; raises ValueError for an object inside the hand):
    the scenario is read once (grasp_setup), and the placement works on
    that."""
    setup = grasp_setup(scenario)
    entry = preshape_for(setup)
    S_s, m_bar, _ = grasp_library.load_s5fh_synergies()
    spec = models.hand_spec(HAND_NAME)
    employed = [finger in entry.fingers for finger in spec.fingers]
    m_start = start_motors(setup.hand_start, S_s, m_bar)
    pose = object_start_pose(setup, entry)
    _check_start_clearance(setup, m_start, pose.p_PO, pose.R_PO)
    return GraspStart(
        entry,
        S_s,
        m_bar,
        employed,
        m_start,
        pose.p_PO,
        pose.R_PO,
        pose.depths,
        object_model(setup.object, pose.p_PO, pose.R_PO),
        setup,
    )


@dataclasses.dataclass
class GraspPlant:
    """The physics of a grasp diagram: the plant with the hand (at rest at
    the start motors) and the object, and the object's stand."""

    plant: object
    scene_graph: object
    hand: object
    instance: object
    body: object
    stand: ObjectSupport
    X_WP: RigidTransform
    X_WO: RigidTransform
    # The stand's weld constraint (support_kind "weld"), else None.
    weld: object = None
    # The object's floating joint, locked until the release (support_kind
    # "lock"), else None.
    locked_joint: object = None
    # The release rule of a locked stand with support_release "frozen"
    # (ObjectSupport.ReleaseRule): ``advance`` applies it to the freeze mask
    # at every plant step (the stand itself applies no force). None: the
    # stand latches its release itself, or the release is fixed.
    release_rule: object = None

    def hold(self, plant_context) -> None:
        """Engages the stand (at the start of a run)."""
        if self.locked_joint is not None:
            self.locked_joint.Lock(plant_context)

    def release(self, plant_context) -> None:
        """Removes the stand."""
        if self.weld is not None:
            self.plant.SetConstraintActiveStatus(plant_context, self.weld, False)
        if self.locked_joint is not None:
            self.locked_joint.Unlock(plant_context)

    @property
    def rigid_stand(self) -> bool:
        return self.weld is not None or self.locked_joint is not None


def add_grasp_plant(builder, scenario: S5fhGraspScenario, start: GraspStart):
    """Adds the plant (hand welded at X_WP, at rest at start.m_start; the
    object at start.p_PO) and the stand to ``builder``, wired to each other:
    everything of run_grasp's diagram but the controllers and loggers.

    The stand (§V: objects "held up by supports appropriate to the grasp ...
    always disposed in the same position") is, for support_kind "lock", the
    object's floating joint locked (Joint.Lock, SAP: rigid, the closing
    does not move the object), unlocked at the release by ``advance``; for
    "weld", a SAP weld constraint of the object to a fixed body, switched
    off at the release (near-rigid, but its stiffness is set by the object's
    mass and the time step: ~5.6e3 N/m for the 15 g bipodal ball at 1 ms,
    so the closing forces move it ~1 mm, measured). ObjectSupport cancels
    the object's weight until the release ("weld", "spring"; a locked
    object needs no force, and its stand's force port is left unconnected).
    (A weld to the world body itself crashes drake 1.51.1's SAP in
    AdvanceTo, measured; to a body welded to the world it works.) For
    "spring", ObjectSupport's spring of support_stiffness.
    With support_release "frozen", the stand's ``frozen`` input is left for
    the caller (the CLIK's freeze mask). Returns the GraspPlant; the hand's
    actuation input is left for the caller."""
    spec = models.hand_spec(HAND_NAME)
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    X_WP = scenario.X_WP.GetDeterministicValue()
    hand = models.add_hand(plant, HAND_NAME, X_WP)
    for name, angle in zip(spec.joint_names, spec.S_m @ start.m_start, strict=True):
        plant.GetJointByName(name, hand).set_default_angle(angle)
    obj = scenario.object
    X_WO = X_WP @ RigidTransform(RotationMatrix(start.R_PO), start.p_PO)
    instance = models.add_object(
        plant, obj.name, X_WO, scale=obj.scale, friction=obj.friction or None
    )
    body = plant.GetBodyByName(obj.name, instance)
    weld = None
    if scenario.support_kind == "weld":
        stand_body = plant.AddRigidBody(
            "object_stand",
            plant.AddModelInstance("object_stand"),
            SpatialInertia.SolidSphereWithMass(0.01, 0.005),
        )
        plant.WeldFrames(plant.world_frame(), stand_body.body_frame(), X_WO)
        weld = plant.AddWeldConstraint(
            stand_body, RigidTransform(), body, RigidTransform()
        )
    plant.Finalize()
    locked_joint = None
    if scenario.support_kind == "lock":
        (locked_joint,) = (
            plant.get_joint(j)
            for j in plant.GetJointIndices(instance)
            if plant.get_joint(j).num_velocities() == 6
        )
    groups = release_rule = None
    if scenario.support_release == "frozen":
        groups = [FINGER_MOTORS[spec.finger_index(f)] for f in start.entry.fingers]
        if locked_joint is not None:
            # The lock needs no force from the stand, so no stand system in
            # the loop: advance's monitor applies the rule.
            release_rule = ReleaseRule(
                groups, len(spec.motor_names), scenario.support_release_time
            )
            groups = None
    stand = builder.AddNamedSystem(
        "stand",
        ObjectSupport(
            ObjectSupportConfig(
                release_time=scenario.support_release_time,
                hold_stiffness=scenario.support_stiffness
                if scenario.support_kind == "spring"
                else 0.0,
                release_period=scenario.plant_config.time_step,
            ),
            plant=plant,
            body_index=body.index(),
            p_WO=X_WO.translation(),
            release_groups=groups,
        ),
    )
    if stand.HasInputPort("object_state"):
        builder.Connect(
            plant.get_state_output_port(instance), stand.GetInputPort("object_state")
        )
    if locked_joint is None:
        # A locked object ignores applied forces, and once unlocked the
        # stand applies none: the lock needs no force (and its Python
        # output no evaluation at every plant step).
        builder.Connect(
            stand.GetOutputPort("spatial_forces"),
            plant.get_applied_spatial_force_input_port(),
        )
    return GraspPlant(
        plant,
        scene_graph,
        hand,
        instance,
        body,
        stand,
        X_WP,
        X_WO,
        weld,
        locked_joint,
        release_rule,
    )


def advance(
    simulator,
    physics: GraspPlant,
    scenario,
    weld_off_time=None,
    frozen=None,
    on_release=None,
) -> dict:
    """Runs the grasp: the plant until the stand's release (one AdvanceTo
    whose monitor stops it at the first step boundary after the latch,
    where the weld is switched off), then
    hold_duration more ("frozen" release, never past ``duration``), or to
    ``duration`` ("fixed"). ``weld_off_time`` replays a recorded run's
    switch instead. ``frozen``: the freeze mask's output port (the CLIK's
    ``frozen``), needed for a locked stand's release rule
    (physics.release_rule), which the monitor applies at every step as the
    stand's own latch would: the rule at t, the lock off at the end of the
    next step. ``on_release(root_context)``, if given, runs once at the
    release (after the stand goes, before the hold). Returns {release_time_s,
    release_rule, weld_off_time_s, simulated_s}: release_rule "all_frozen"
    (every employed finger froze first), "timeout" (released at
    support_release_time) or "fixed"."""
    plant = physics.plant
    dt = scenario.plant_config.time_step
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    fixed = scenario.support_release == "fixed"
    end = scenario.duration
    if weld_off_time is None and fixed:
        weld_off_time = scenario.support_release_time
    welded = physics.rigid_stand
    if welded:
        physics.hold(plant_context)
    if weld_off_time is not None:
        if welded or on_release is not None:
            simulator.AdvanceTo(weld_off_time)
        if welded:
            physics.release(plant_context)
        if on_release is not None:
            on_release(context)
        simulator.AdvanceTo(end)
        released = scenario.support_release_time if fixed else weld_off_time
    else:
        # One AdvanceTo with a monitor (called after every step, each step
        # ending on a plant step boundary): it stops the run once the
        # stand's release has latched, to switch the weld off there, and
        # once the hold is over.
        stand = physics.stand
        stand_context = stand.GetMyContextFromRoot(context)
        latch = (
            stand.GetOutputPort("release_time")
            if stand.HasOutputPort("release_time")
            else None
        )
        rule = physics.release_rule
        if rule is not None:
            if frozen is None:
                raise ValueError("a locked stand's release rule needs frozen")
            frozen_context = frozen.get_system().GetMyContextFromRoot(context)
        released = np.inf
        latched = False  # the rule held at the previous step's end
        nothing = EventStatus.DidNothing()  # one object for every step

        def monitor(root_context):
            nonlocal released, latched
            t = root_context.get_time()
            if latched:
                # A stand's latch at t takes effect after the step from t.
                latched = False
                return EventStatus.ReachedTermination(stand, "released")
            if not np.isfinite(released):
                if rule is not None:
                    # What the stand's update at t would read: the mask
                    # after the step ending at t.
                    if rule.due(t, frozen.Eval(frozen_context)):
                        released = min(t, rule.release_time)
                        latched = True
                elif latch is not None:
                    released = float(latch.Eval(stand_context)[0])
                    if np.isfinite(released):
                        return EventStatus.ReachedTermination(stand, "released")
            elif t >= released + scenario.hold_duration:
                return EventStatus.ReachedTermination(stand, "held")
            return nothing

        simulator.set_monitor(monitor)
        try:
            simulator.AdvanceTo(end)
            if latched:
                # The rule first held at the run's last step: a stand's
                # update there never runs.
                released = np.inf
            if np.isfinite(released):
                if welded:
                    physics.release(plant_context)
                    weld_off_time = float(context.get_time())
                if on_release is not None:
                    on_release(context)
                simulator.AdvanceTo(end)  # the hold
        finally:
            simulator.clear_monitor()
    if fixed:
        rule = "fixed"
    elif not np.isfinite(released):
        rule = "never"
    else:
        rule = (
            "all_frozen"
            if released < scenario.support_release_time - 0.5 * dt
            else "timeout"
        )
    return {
        "release_time_s": float(released) if np.isfinite(released) else None,
        "release_rule": rule,
        "weld_off_time_s": weld_off_time,
        "simulated_s": float(context.get_time()),
    }


def replay_scenario(scenario: S5fhGraspScenario, metrics: dict) -> S5fhGraspScenario:
    """A copy of a run's scenario whose stand releases exactly as the run's
    did, with no CLIK to watch ("fixed" release). The stand's force ends as
    in the run: a latched release takes effect at the plant step after the
    latch, a time-out at the latch itself (t >= support_release_time). The
    lock or weld goes at the run's weld_off_time_s (one plant step after
    the latch in both cases): pass it to ``advance``."""
    replayed = dataclasses.replace(scenario)
    if scenario.support_release == "frozen" and metrics["release_time_s"] is not None:
        latched = metrics["release_time_s"]
        dt = scenario.plant_config.time_step
        if metrics["release_rule"] == "all_frozen":
            latched += 0.5 * dt
        replayed.support_release = "fixed"
        replayed.support_release_time = latched
        replayed.duration = metrics["simulated_s"]
    return replayed


def _check_start_clearance(setup, m_start, p_PO, R_PO):
    distances = HandObjectGeometry(setup.object).distances(m_start, p_PO, R_PO=R_PO)
    inside = {name: d for name, d in distances.items() if d < 0.0}
    if inside:
        name, depth = min(inside.items(), key=lambda item: item[1])
        raise ValueError(
            f"object.position_in_palm {np.round(1e3 * p_PO, 1).tolist()} mm puts "
            f"the {setup.object.name} {-1e3 * depth:.1f} mm inside the hand's "
            f"{name} at the start posture; move it out of the hand"
        )
