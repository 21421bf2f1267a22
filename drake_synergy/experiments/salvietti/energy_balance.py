"""The energy balance of a run's own simulation (Salvietti et al. §III's
passivity, measured on the run itself): moving references, perturbations
and the sample-and-hold loop included, at every plant step.

``run_energy_balance(result)``: the closed loop's balance (H = T + V_d + the
object's potential, less the work of the port inputs) and the s-IPC's own at
the joints; ``simulate_with_energy_logs(scenario)``: a run with the logs it
needs. The constant-reference checks are in passivity.py.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator

from drake_synergy.experiments.salvietti.diagram import make_diagram
from drake_synergy.experiments.salvietti.held_commands import (
    COMMAND_MODEL_TOLERANCE,
    SipcCommandModel,
    lock_timing,
    model_commands,
    steps_of,
)
from drake_synergy.experiments.salvietti.runs import initialize_holds
from drake_synergy.experiments.salvietti.scenarios import Sipc
from drake_synergy.systems.recorder import pose_to_vector

# Per-step roundoff allowance (J) of run_energy_balance. Its balances
# subtract potentials of up to ~3 J (the hand's and the object's gravity
# potentials about the world origin) in double precision: ~1e-15 J of
# rounding, kept a thousandfold below this. The smallest excess a 4 ms hold
# adds over the plant's own 1 ms sampling of the springs, K θ̇² h² at
# 0.05 rad/s (K ~ 7.7 N m/rad), is ~2e-8 J.
ROUNDOFF_TOLERANCE = 1e-12


def energy_residuals(
    *,
    kinetic,
    potential,
    potential_after,
    object_potential,
    hand_gravity_potential,
    command_work,
    port_work,
) -> tuple:
    """(closed_loop, controller): the residual (J) of each plant step k of
    the two energy balances of run_energy_balance.

    Args (per sample, K + 1 entries, or per step, K):
        kinetic: T_k of the hand and the object.
        potential: V_d(q_k, ρ_k), ρ_k the references step k's command used.
        potential_after: per step, V_d(q_{k+1}, ρ_k) (the same references).
        object_potential: the object's gravity potential V_o,k.
        hand_gravity_potential: the hand's gravity potential V_g,k.
        command_work: per step, u_k · Δθ_k of the command the s-IPC computes
            from the true state (actuator order, N m · rad).
        port_work: per step, the work of every port input but the
            references' (external forces, actuation cut, sensor noise,
            joint lock).

    closed_loop_k = ΔT_k + [V_d(q_{k+1}, ρ_k) − V_d(q_k, ρ_k)] + ΔV_o,k
    − port_work_k: the rise of H = T + V_d + V_o over the step less the
    ports' work. The references' own step, V_d(q_{k+1}, ρ_{k+1}) −
    V_d(q_{k+1}, ρ_k), is their work at fixed configuration and drops out.
    controller_k = command_work_k + [V_d(q_{k+1}, ρ_k) − V_d(q_k, ρ_k)]
    − ΔV_g,k: the work the s-IPC's command did on the joints beyond the
    energy its springs released and the hand's gravity potential it lifted
    (eq. (8)'s compensation): zero for a passive spring, damper and
    compensation evaluated continuously, and the same for both balances at
    constant references apart from the plant's own dissipation.
    """
    kinetic = np.asarray(kinetic, dtype=float)
    potential = np.asarray(potential, dtype=float)
    spring_step = np.asarray(potential_after, dtype=float) - potential[:-1]
    closed_loop = (
        np.diff(kinetic)
        + spring_step
        + np.diff(np.asarray(object_potential, dtype=float))
        - np.asarray(port_work, dtype=float)
    )
    controller = (
        np.asarray(command_work, dtype=float)
        + spring_step
        - np.diff(np.asarray(hand_gravity_potential, dtype=float))
    )
    return closed_loop, controller


def sampled_spring_tolerance(spring_work, potential, potential_after) -> np.ndarray:
    """Per-step tolerance (J): ROUNDOFF_TOLERANCE plus the energy the
    springs would inject in the step if the controller were evaluated at
    every plant step, e_k = −∇V_d(q_k, ρ_k) · Δθ_k + V_d(q_{k+1}, ρ_k) −
    V_d(q_k, ρ_k) = ½ Δθ_kᵀ ∇²V_d Δθ_k + O(Δθ³) (the ½ h² θ̇ᵀ K θ̇ of a
    spring held over one step; ``spring_work`` = −∇V_d(q_k, ρ_k) · Δθ_k).
    The plant's 1 ms time step makes that error whatever the controller; a
    hold over N steps adds K i Δθ² at its i-th step, which is the deployed
    loop's and which its damping must beat."""
    error = (
        np.asarray(spring_work, dtype=float)
        + np.asarray(potential_after, dtype=float)
        - np.asarray(potential, dtype=float)[:-1]
    )
    return ROUNDOFF_TOLERANCE + np.maximum(error, 0.0)


@dataclasses.dataclass
class RunEnergyBalance:
    """The energy balance of one run, per plant step (run_energy_balance).

    ``closed_loop``: ΔH_k − W_k, H = T + V_d + V_o, W the work of the
    references' motion, the external forces, the actuation cut, the sensor
    noise and a joint lock. ``controller``: the s-IPC's own balance at the
    joints (energy_residuals). A violation: a checked step where
    ``controller`` exceeds ``tolerance`` (sampled_spring_tolerance) or
    ``closed_loop`` exceeds ``tolerance + contact_release``.
    """

    times: np.ndarray  # (K,) start of each plant step, s
    closed_loop: np.ndarray  # (K,) J
    controller: np.ndarray  # (K,) J
    tolerance: np.ndarray  # (K,) J
    # (K,) J: the contacts' normal work on separating bodies in each step,
    # the release of the elastic energy SAP's contact stored, which H does
    # not hold: the closed loop's allowance on top of ``tolerance``.
    contact_release: np.ndarray
    checked: np.ndarray  # (K,) bool: the steps the counts cover
    # (K,) J per port: "reference", "object_forces" (support and
    # disturbances), "pulls", "cut", "noise", "lock".
    work: dict
    # Why a step is not checked, or what its residual holds besides the
    # controller's (one line each).
    notes: list
    command_error: float  # max |modelled − logged command|, N m
    steps: int
    violations: int  # checked steps over tolerance in either balance
    closed_loop_violations: int
    controller_violations: int
    max_residual: float  # largest residual of a checked step, J
    first_violation_time: float | None
    wall_time_s: float

    @property
    def passive(self) -> bool:
        return self.violations == 0


def simulate_with_energy_logs(scenario):
    """(built, simulator): the scenario simulated as runs.run_scenario does
    (initialized holds, timed actions), with make_diagram's energy logs and
    without its metrics; run_energy_balance(built,
    simulator.get_context(), scenario) then balances it."""
    from drake_synergy.experiments.salvietti.runs import advance_to

    built = make_diagram(scenario, record_energy=True)
    simulator = Simulator(built.diagram)
    simulator.Initialize()
    initialize_holds(built, simulator.get_mutable_context())
    advance_to(simulator, built, scenario.duration)
    return built, simulator


def _references(built, root_context, logs, num_samples, reference_steps):
    """Per sample: (R_des, x_des, rest lengths), the references the
    controller read at that sample. They are logged when they update, every
    ``reference_steps`` plant steps: the log at t_m shows those of samples
    m − reference_steps + 1 ... m; the samples after the run's last log
    time, those of its final context."""
    poses, lengths = logs["X_WO_desired"], logs["rest_lengths"]
    expected = (num_samples - 1) // reference_steps + 1
    if len(poses) != expected:
        raise ValueError(
            f"run_energy_balance: {len(poses)} reference samples, expected "
            f"{expected} (one every {reference_steps} plant steps)"
        )
    reference = built.diagram.GetSubsystemByName("sipc_reference")
    context = reference.GetMyContextFromRoot(root_context)
    final = pose_to_vector(reference.GetOutputPort("X_WO_desired").Eval(context))
    poses = np.vstack([poses, final])
    lengths = np.vstack(
        [lengths, reference.GetOutputPort("rest_lengths").Eval(context)]
    )
    updates = []
    for pose, length in zip(poses, lengths, strict=True):
        wxyz = pose[3:7] / np.linalg.norm(pose[3:7])
        R = np.ascontiguousarray(RotationMatrix(Quaternion(wxyz)).matrix())
        updates.append(
            (R, np.ascontiguousarray(pose[:3]), np.ascontiguousarray(length))
        )
    k = np.arange(num_samples)
    return [updates[m] for m in -(-k // reference_steps)]  # ⌈k / steps⌉


def _run_parts(result_or_built, root_context, scenario):
    built = getattr(result_or_built, "built", result_or_built)
    if scenario is None:
        scenario = getattr(result_or_built, "scenario", None)
    if root_context is None:
        root_context = getattr(result_or_built, "root_context", None)
        root_context = root_context or getattr(result_or_built, "context", None)
        simulator = getattr(result_or_built, "simulator", None)
        if root_context is None and simulator is not None:
            root_context = simulator.get_context()
    if root_context is None or scenario is None:
        raise ValueError(
            "run_energy_balance needs the run's root context and scenario: pass "
            "(built, root_context, scenario), or a result that carries them "
            "(root_context, context or simulator, and scenario), as "
            "runs.run_scenario's RunResult does"
        )
    if built.energy_logs is None:
        raise ValueError(
            "run_energy_balance: the run has no energy logs; build it with "
            "make_diagram(..., record_energy=True) (run_scenario(..., "
            "record_energy=True))"
        )
    if not isinstance(scenario.controller, Sipc):
        raise ValueError(
            "run_energy_balance: the scenario's controller is not an s-IPC"
        )
    return built, root_context, scenario


def run_energy_balance(
    result_or_built, root_context=None, scenario=None
) -> RunEnergyBalance:
    """The energy balance of a run's own simulation, at every plant step.

    ``result_or_built``: a runs.RunResult of run_scenario(...,
    record_energy=True), a BuiltDiagram of make_diagram(...,
    record_energy=True) simulated in ``root_context`` (as
    simulate_with_energy_logs does), or an object with ``built``,
    ``scenario`` and ``root_context`` (or ``context``, or ``simulator``).

    Two balances per plant step k (energy_residuals), from the per-step
    energy logs (diagram_logs.add_energy_logs):

    * closed loop: the rise of H = T (hand and object) + V_d + V_o (the
      object's gravity potential) less the work of the port inputs: the
      references' motion (their step at fixed configuration), the object's
      support and disturbances (F · Δp of its centre of mass), fingertip
      pulls (F · J Δq), an actuation cut ((u_delivered − u_commanded) ·
      Δθ, its gravity compensation included), sensor noise ((u(measured) −
      u(true)) · Δθ) and a joint lock (the kinetic energy it takes). The
      hand's gravity is not in H: its work and the controller's held
      compensation together leave the compensation's hold error, which
      counts as the controller's. Contact is internal. SAP's compliant
      contact, here in its near-rigid regime (a stiffness 1/(h (h + τ) R)
      from its Delassus estimate R, not a potential of the state), stores
      energy that H does not hold; what it gives back in a step is at most
      its normal forces' work on separating bodies (ContactNormalPower),
      which the closed loop allows for. It also dissipates much more than
      it stores (relaxation time τ = 0.1 s): in contact, this balance
      cannot tell the s-IPC's damping from none, since the contacts and
      the URDF's joint damping dissipate what an undamped sampled spring
      injects.
    * controller: the s-IPC's own balance at the joints, the work of its
      command computed from the true state less the energy its springs
      released and the hand's gravity potential it lifted: what tells a
      damped loop from an undamped one, in contact or not.

    Each held command is modelled from the logs (command_samples,
    damping_design_samples, the controller's own kernels) and must
    reproduce the logged one to COMMAND_MODEL_TOLERANCE, else ValueError.
    A violation: a checked step whose controller residual exceeds
    sampled_spring_tolerance, or whose closed-loop residual exceeds it
    plus the contacts' release. Step 0 of a held loop is not checked: its
    sample is published by Simulator.Initialize before runs.initialize_holds
    sets the holds, so the logs do not show its command.
    """
    start = time.perf_counter()
    built, root_context, scenario = _run_parts(result_or_built, root_context, scenario)
    logs = {
        name: np.ascontiguousarray(sink.FindLog(root_context).data().T)
        for name, sink in built.energy_logs.items()
    }
    times = built.energy_logs["hand_state"].FindLog(root_context).sample_times()
    h = scenario.plant_config.time_step
    control_steps = steps_of(scenario.control_period, h)
    model = SipcCommandModel(built, scenario.controller.params)
    x_h = logs["hand_state"]
    K = x_h.shape[0] - 1
    references = _references(
        built, root_context, logs, K + 1,
        steps_of(scenario.controller.reference_period, h),
    )  # fmt: skip
    lock = lock_timing(scenario, built.spec, model.hand, x_h, h, control_steps)
    notes = list(lock.notes)

    # 1. Each step's command, modelled (and checked against the log).
    commands = model_commands(
        model, logs, references, lock, control_steps,
        steps_of(scenario.controller.params.damping_period, h),
    )  # fmt: skip
    first = 1 if control_steps else 0
    logged = ~commands.unseen
    logged[:first] = False
    commanded = logs.get("actuation_command", logs["actuation"])
    delivered = logs["actuation"]
    command_error = float(np.abs(commands.modelled[logged] - commanded[logged]).max())
    if command_error > COMMAND_MODEL_TOLERANCE:
        raise ValueError(
            "run_energy_balance: the modelled commands differ from the logged "
            f"ones by {command_error:.3g} N m: the timing model does not "
            "describe this run"
        )
    if control_steps:
        # Step 0 ran on the hold runs.initialize_holds set (see above).
        delivered, commanded = delivered.copy(), commanded.copy()
        delivered[0] = commanded[0] = commands.modelled[0]
        notes.append(
            "step 0 not checked: its sample precedes runs.initialize_holds, "
            "the logs do not show its command"
        )

    # 2. Per sample: energies, V_d at the references each step's command
    #    used, and the external forces' work.
    terms = _sample_terms(
        built, scenario, logs, model, references, commands.reference_sample, times
    )

    # 3. The joints' motion, the ports' work and the two balances.
    hand = model.hand
    theta = x_h[:, hand.independent_v]  # independent joints
    dtheta = np.diff(theta[:, hand.independent_of_actuator], axis=0)
    noisy = "measured_hand_state" in logs
    work = {
        "reference": terms["potential"][1:] - terms["potential_after"],
        "object_forces": terms["object_work"],
        "pulls": terms["pull_work"],
        "cut": np.sum((delivered[:K] - commanded[:K]) * dtheta, axis=1),
        "noise": np.sum((commanded[:K] - commands.true[:K]) * dtheta, axis=1)
        if noisy
        else np.zeros(K),
        "lock": np.zeros(K),
    }
    if lock.step is not None:
        # The step starts from the sample's state with the finger stopped.
        stopped = _kinetic_energy(built, lock.stopped, logs["object_state"][lock.step])
        work["lock"][lock.step] = stopped - terms["kinetic"][lock.step]
    closed_loop, controller = energy_residuals(
        kinetic=terms["kinetic"],
        potential=terms["potential"],
        potential_after=terms["potential_after"],
        object_potential=terms["object_potential"],
        hand_gravity_potential=terms["hand_gravity_potential"],
        command_work=np.sum(commands.true[:K] * dtheta, axis=1),
        port_work=sum(w for name, w in work.items() if name != "reference"),
    )
    tolerance = sampled_spring_tolerance(
        np.sum(terms["spring"][:K] * np.diff(theta, axis=0), axis=1),
        terms["potential"],
        terms["potential_after"],
    )
    # Sample k + 1 shows step k's contact results (see diagram_logs.add_energy_logs).
    contact_release = h * logs["contact_power"][1:, 1]
    checked = ~commands.unseen[:K]
    checked[:first] = False
    closed_loop_over = checked & (closed_loop > tolerance + contact_release)
    controller_over = checked & (controller > tolerance)
    bad = np.flatnonzero(closed_loop_over | controller_over)
    return RunEnergyBalance(
        times=times[:K],
        closed_loop=closed_loop,
        controller=controller,
        tolerance=tolerance,
        contact_release=contact_release,
        checked=checked,
        work=work,
        notes=notes,
        command_error=command_error,
        steps=int(checked.sum()),
        violations=int(bad.size),
        closed_loop_violations=int(closed_loop_over.sum()),
        controller_violations=int(controller_over.sum()),
        max_residual=float(max(closed_loop[checked].max(), controller[checked].max())),
        first_violation_time=float(times[bad[0]]) if bad.size else None,
        wall_time_s=time.perf_counter() - start,
    )


def _sample_terms(built, scenario, logs, model, references, reference_sample, times):
    """Per sample k: kinetic energy, the object's and the hand's gravity
    potentials, V_d(q_k, ρ_k) and −∇V_d there; per step: V_d(q_{k+1}, ρ_k)
    and the work of the object's support and disturbances and of the
    fingertip pulls, as SAP's step does it (forces at x_k, positions moved
    by h v_{k+1})."""
    plant, hand_instance, spec = built.plant, built.hand_instance, built.spec
    x_h, x_o = logs["hand_state"], logs["object_state"]
    K = x_h.shape[0] - 1
    h = scenario.plant_config.time_step
    n_q = model.hand.n_q
    scratch = plant.CreateDefaultContext()
    object_body = built.object_body
    object_instance = object_body.model_instance()
    mass = object_body.default_mass()
    g = plant.gravity_field().gravity_vector()
    p_BoBcm = object_body.default_spatial_inertia().get_com()
    support = built.diagram.GetSubsystemByName("object_support")
    if support.num_input_ports() > 0:
        raise ValueError(
            "run_energy_balance: the object's support holds a stand or a "
            "release rule, whose forces ObjectSupport.force_at does not give"
        )
    pulls = []
    for pull in scenario.fingertip_pulls:  # as physics.add_scenario_physics
        finger = spec.fingers.index(pull.finger)
        body = plant.GetBodyByName(spec.tip_bodies[finger], hand_instance)
        pulls.append((body, np.asarray(spec.tip_offsets[finger], dtype=float)))
    pull_forces = logs.get("pull_forces")
    hand_v = plant.GetVelocitiesFromArray(
        hand_instance, np.arange(plant.num_velocities(), dtype=float)
    ).astype(int)
    world = plant.world_frame()
    terms = {
        name: np.empty(K + 1)
        for name in ("kinetic", "object_potential", "hand_gravity_potential")
    }
    terms["potential"] = np.empty(K + 1)
    terms["spring"] = np.empty((K + 1, model.hand.n_ind))
    terms["object_work"] = np.zeros(K)
    terms["pull_work"] = np.zeros(K)
    for k in range(K + 1):
        plant.SetPositionsAndVelocities(scratch, hand_instance, x_h[k])
        plant.SetPositionsAndVelocities(scratch, object_instance, x_o[k])
        terms["kinetic"][k] = plant.CalcKineticEnergy(scratch)
        V_o = -mass * g @ x_o[k, 4:7]
        terms["object_potential"][k] = V_o
        terms["hand_gravity_potential"][k] = plant.CalcPotentialEnergy(scratch) - V_o
        terms["potential"][k], terms["spring"][k], _ = model.spring_terms(
            x_h[k], references[reference_sample[k]]
        )
        if k == K:
            break
        force = support.force_at(times[k])
        if force.any():
            v_com = x_o[k + 1, 10:13]
            if p_BoBcm.any():  # the centre of mass off the body origin
                wxyz = x_o[k, :4] / np.linalg.norm(x_o[k, :4])
                R_WB = RotationMatrix(Quaternion(wxyz)).matrix()
                v_com = v_com + np.cross(x_o[k + 1, 7:10], R_WB @ p_BoBcm)
            terms["object_work"][k] = h * force @ v_com
        if pull_forces is not None and pull_forces[k].any():
            v_next = x_h[k + 1, n_q:]
            for p, (body, p_BT) in enumerate(pulls):
                F = pull_forces[k, 3 * p : 3 * p + 3]
                if F.any():
                    J = plant.CalcJacobianTranslationalVelocity(
                        scratch, JacobianWrtVariable.kV, body.body_frame(), p_BT,
                        world, world,
                    )  # fmt: skip
                    terms["pull_work"][k] += h * F @ (J[:, hand_v] @ v_next)
    # V_d(q_{k+1}, ρ_k): the next sample's, but where the command's
    # references change.
    after = terms["potential"][1:].copy()
    for k in np.flatnonzero(reference_sample[1:] != reference_sample[:-1]):
        after[k], _, _ = model.spring_terms(x_h[k + 1], references[reference_sample[k]])
    terms["potential_after"] = after
    return terms


def _kinetic_energy(built, hand_state, object_state) -> float:
    """T of the plant with the hand and the object at these states."""
    plant = built.plant
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, built.hand_instance, hand_state)
    plant.SetPositionsAndVelocities(
        context, built.object_body.model_instance(), object_state
    )
    return plant.CalcKineticEnergy(context)
