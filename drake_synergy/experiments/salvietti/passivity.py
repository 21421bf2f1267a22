"""Passivity checks of the s-IPC: with constant references the closed-loop
energy E = ½ vᵀM v + V_d(q) must never grow (Salvietti et al. §III).

``check_passivity``: the controller alone, evaluated at every 1 ms plant step
(a unit check of the control law). ``check_deployed_passivity``: the loop a
scenario runs, with its sample and hold, the damping refresh and the object
(constant references). ``colgate_numbers``: the discrete-time condition
b > K T / 2 of a sampled spring. The energy balance of a run's own
simulation, moving references and perturbations included:
energy_balance.py (what ``trials`` and ``robustness`` count).
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantValueSource,
    ConstantVectorSource,
    LogVectorOutput,
)

from drake_synergy.experiments.salvietti import scenarios
from drake_synergy.experiments.salvietti.diagram import make_diagram
from drake_synergy.experiments.salvietti.runs import initialize_holds
from drake_synergy.experiments.salvietti.scenarios import Sipc, scenario_hand
from drake_synergy.hands import kinematics, models
from drake_synergy.object_mapping import sipc_damping
from drake_synergy.object_mapping.sipc_frame import object_frame
from drake_synergy.object_mapping.sipc_params import SipcParams
from drake_synergy.synergies.profiles import Ramp, make_evaluator
from drake_synergy.systems.sipc_controller import SipcController

# Per-step tolerance on a rise of E (J): the plant holds the actuation over a
# step, so the spring's work misses −ΔV_d by ~½h²θ̇ᵀK_θθ̇ (≤ 5e-6 J for the
# DLR Hand II at 0.5 rad/s), while the damping removes an order more; a
# controller injecting energy adds ~1e-4 J per step.
ENERGY_TOLERANCE = 1e-6


@dataclasses.dataclass
class PassivityResult:
    max_rise: float  # largest per-step rise of E (J)
    initial_energy: float
    final_energy: float

    @property
    def passive(self) -> bool:
        return (
            self.max_rise <= ENERGY_TOLERANCE
            and self.final_energy < self.initial_energy
        )


def check_passivity(
    seed: int,
    *,
    hand: str = "dlr_hand_ii",
    params: SipcParams | None = None,
    duration: float = 0.5,
    speed: float = 0.5,
) -> PassivityResult:
    """No object, gravity on, constant references offset from a random
    initial state drawn from ``seed``; E sampled at every plant step."""
    spec = models.resolve_hand(hand)
    rng = np.random.default_rng(seed)
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap")
    plant, _ = AddMultibodyPlant(config, builder)
    instance = models.add_hand(plant, spec)
    plant.Finalize()
    controller = SipcController.AddToBuilder(
        builder=builder, plant=plant, hand_instance=instance, hand=spec, params=params
    )
    context = plant.CreateDefaultContext()
    joints = [plant.GetJointByName(n, instance) for n in spec.independent_joint_names]
    lower = np.array([j.position_lower_limits()[0] for j in joints])
    upper = np.array([j.position_upper_limits()[0] for j in joints])
    q_ind = rng.uniform(lower + 0.2 * (upper - lower), upper - 0.2 * (upper - lower))
    C = kinematics.coupling_matrix(spec)
    state = np.concatenate([C @ q_ind, C @ rng.normal(0.0, speed, len(q_ind))])
    X_WO, distances = controller.CalcVirtualObject(state)
    offset = RigidTransform(
        RollPitchYaw(rng.uniform(-0.1, 0.1, 3)), rng.uniform(-0.01, 0.01, 3)
    )
    desired = builder.AddSystem(ConstantValueSource(AbstractValue.Make(X_WO @ offset)))
    builder.Connect(desired.get_output_port(), controller.GetInputPort("X_WO_desired"))
    lengths = builder.AddSystem(
        ConstantVectorSource(distances + rng.uniform(-0.005, 0.005, spec.num_fingers))
    )
    builder.Connect(lengths.get_output_port(), controller.GetInputPort("rest_lengths"))
    V_log = LogVectorOutput(controller.GetOutputPort("potential_energy"), builder)
    x_log = LogVectorOutput(plant.get_state_output_port(instance), builder)
    simulator = Simulator(builder.Build())
    root = simulator.get_mutable_context()
    plant.SetPositionsAndVelocities(plant.GetMyContextFromRoot(root), instance, state)
    simulator.AdvanceTo(duration)
    V = V_log.FindLog(simulator.get_context()).data()[0]
    x = x_log.FindLog(simulator.get_context()).data()
    n_q = plant.num_positions()
    kinetic = np.empty(x.shape[1])
    for k in range(x.shape[1]):
        plant.SetPositionsAndVelocities(context, x[:, k])
        v = x[n_q:, k]
        kinetic[k] = 0.5 * v @ plant.CalcMassMatrix(context) @ v
    E = kinetic + V
    return PassivityResult(float(np.diff(E).max()), float(E[0]), float(E[-1]))


# ------------------------------------------------------- the deployed loop


@dataclasses.dataclass
class DeployedPassivityResult:
    """Energy balance of the deployed loop, per plant step."""

    max_rise: float  # largest per-step rise of H (J)
    violations: int  # steps whose rise exceeds ENERGY_TOLERANCE
    steps: int
    initial_energy: float
    final_energy: float
    first_violation_time: float | None

    @property
    def passive(self) -> bool:
        return self.violations == 0


def deployed_scenario(
    name_or_scenario="sipc_ball_grasp",
    *,
    seed: int = 0,
    with_object: bool = True,
    overrides=(),
    duration: float = 0.5,
    speed: float = 0.5,
):
    """(scenario, v0): the scenario's deployed loop (its control period,
    sample and hold, damping refresh) with constant references: the
    synergies held at their start values, so the sphere twist, hence every
    reference, is constant. With the object, the hand starts at the
    scenario's posture around it and the object has no support (gravity
    acts). Without it, the object floats supported 1 m away, the hand starts
    at random joints and the springs are loaded by a random 0-10 mm. v0:
    random initial joint speeds, N(0, speed) rad/s per independent joint."""
    if isinstance(name_or_scenario, str):
        scenario = scenarios.load_scenario(name_or_scenario)
    else:  # e.g. a trial's variant: work on a copy
        scenario = copy.deepcopy(name_or_scenario)
    for assignment in overrides:
        scenarios.apply_override(scenario, assignment)
    if not isinstance(scenario.controller, Sipc):
        raise ValueError("deployed_scenario: the scenario's controller is not an s-IPC")
    z0, _ = make_evaluator(scenario.profile, scenario.num_synergies)(0.0)
    scenario.profile = Ramp(start_time=0.0, duration=1.0, start=list(z0), end=list(z0))
    scenario.duration = duration
    scenario.contact_loss = None
    scenario.disturbances = []
    scenario.joint_noise_std = 0.0
    spec = scenario_hand(scenario)
    rng = np.random.default_rng(seed)
    if with_object:
        scenario.support_release_time = -1.0
    else:
        scenario.support_release_time = 1e9
        scenario.object.position_in_palm = [0.0, 0.0, 1.0]
        scenario.controller.preload_to_contact = False
        scenario.controller.preload = float(rng.uniform(0.0, 0.01))
        plant = MultibodyPlant(0.0)
        instance = models.add_hand(plant, spec)
        plant.Finalize()
        joints = [
            plant.GetJointByName(n, instance) for n in spec.independent_joint_names
        ]
        lower = np.array([j.position_lower_limits()[0] for j in joints])
        upper = np.array([j.position_upper_limits()[0] for j in joints])
        scenario.initial_positions = rng.uniform(
            lower + 0.2 * (upper - lower), upper - 0.2 * (upper - lower)
        ).tolist()
    scenarios.validate(scenario)
    v0 = rng.normal(0.0, speed, len(spec.independent_joint_names))
    return scenario, v0


def check_deployed_passivity(
    name_or_scenario="sipc_ball_grasp", *, initialize_hold: bool = True, **setup
) -> DeployedPassivityResult:
    """The energy balance of the loop the scenario runs (make_diagram, as
    deployed_scenario sets it up), at every plant step.

    H = T (hand and object) + V_d + the object's gravity potential. The
    hand's gravity is the controller's to compensate (its held compensation
    counts as the controller's); the contacts are internal (they dissipate
    and store, the object's potential counted in H); with constant
    references H must not rise by more than ENERGY_TOLERANCE per step.

    ``initialize_hold``: start the control loop's holds from the
    controller's output at t = 0 (runs.initialize_holds, as every run does);
    False leaves Drake's zero start. ``setup``: deployed_scenario's keywords
    (seed, with_object, overrides, duration, speed).
    """
    scenario, v0 = deployed_scenario(name_or_scenario, **setup)
    built = make_diagram(scenario, record_energy=True)
    plant, hand = built.plant, built.hand_instance
    simulator = Simulator(built.diagram)
    root = simulator.get_mutable_context()
    C = kinematics.coupling_matrix(built.spec)
    plant.SetVelocities(plant.GetMyMutableContextFromRoot(root), hand, C @ v0)
    simulator.Initialize()
    if initialize_hold:
        initialize_holds(built, root)
    simulator.AdvanceTo(scenario.duration)
    logs = {k: sink.FindLog(root) for k, sink in built.energy_logs.items()}
    x_h = logs["hand_state"].data()
    x_o = logs["object_state"].data()
    V = logs["V_d"].data()[0]
    scratch = plant.CreateDefaultContext()
    obj = built.object_body.model_instance()
    mass = built.object_body.default_mass()
    g = -plant.gravity_field().gravity_vector()
    H = np.empty(x_h.shape[1])
    for k in range(x_h.shape[1]):
        plant.SetPositionsAndVelocities(scratch, hand, x_h[:, k])
        plant.SetPositionsAndVelocities(scratch, obj, x_o[:, k])
        H[k] = plant.CalcKineticEnergy(scratch) + V[k] + mass * g @ x_o[4:7, k]
    rises = np.diff(H)
    bad = np.flatnonzero(rises > ENERGY_TOLERANCE)
    times = logs["hand_state"].sample_times()
    return DeployedPassivityResult(
        max_rise=float(rises.max()),
        violations=int(bad.size),
        steps=int(rises.size),
        initial_energy=float(H[0]),
        final_energy=float(H[-1]),
        first_violation_time=float(times[bad[0]]) if bad.size else None,
    )


def colgate_numbers(name_or_scenario="sipc_ball_grasp", q_independent=None) -> dict:
    """Colgate and Schenkel's discrete-time condition for a sampled spring,
    b > K T / 2, at the scenario's start posture (or ``q_independent``).

    K: the largest eigenvalue of the s-IPC's joint stiffness J_totᵀ K_x J_tot
    (eqs. (9)-(10)); T: the control period; b: the plant's smallest physical
    joint damping (the URDF's), the damping the condition counts. The
    controller's own D (its largest eigenvalue is reported too) is sampled
    and held with the spring, so it does not count as b."""
    if isinstance(name_or_scenario, str):
        scenario = scenarios.load_scenario(name_or_scenario)
    else:
        scenario = name_or_scenario
    params = scenario.controller.params
    spec = scenario_hand(scenario)
    plant = MultibodyPlant(0.0)
    instance = models.add_hand(plant, spec, scenario.X_WP.GetDeterministicValue())
    plant.Finalize()
    context = plant.CreateDefaultContext()
    q = np.asarray(
        scenario.initial_positions if q_independent is None else q_independent, float
    )
    kinematics.set_hand_positions(plant, context, spec, instance, q)
    tips_kinematics = kinematics.FingertipKinematics(plant, spec, instance)
    tips = tips_kinematics.positions(context)
    C = kinematics.coupling_matrix(spec)
    frame = object_frame(tips)
    J_tip = tips_kinematics.jacobian(context)
    J_tot = sipc_damping.task_jacobian_from_tips(frame, tips) @ J_tip @ C
    K_x = sipc_damping.stiffness_block(
        params.K_t_matrix(),
        params.K_r_matrix(),
        params.K_hc_vector(spec.num_fingers),
        frame.R,
    )
    K = float(np.linalg.eigvalsh(J_tot.T @ K_x @ J_tot).max())
    M = C.T @ plant.CalcMassMatrix(context) @ C
    D = sipc_damping.joint_damping_matrix(
        J_tot, M, K_x, params.xi, params.joint_damping
    )
    b = min(
        plant.GetJointByName(n, instance).default_damping()
        for n in spec.independent_joint_names
    )
    T = scenario.control_period
    return {
        "joint_stiffness_max": K,  # N m/rad
        "control_period_s": T,
        "KT_over_2": K * T / 2,  # N m s/rad
        "KT_over_2_at_1ms": K * 1e-3 / 2,
        "physical_joint_damping": float(b),  # N m s/rad
        "controller_damping_max": float(np.linalg.eigvalsh(D).max()),
        "condition_met": bool(b > K * T / 2),
        "condition_met_at_1ms": bool(b > K * 1e-3 / 2),
    }
