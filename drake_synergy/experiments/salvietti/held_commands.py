"""The s-IPC's held commands rebuilt from a run's logs (for the run's energy
balance, energy_balance.py): which logged state, references and damping
matrix each plant step's command was computed from, and the commands the
controller's own kernels give on them.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_synergy.object_mapping.sipc_frame import frame_pair_indices
from drake_synergy.object_mapping.sipc_potentials import (
    sipc_actuation_kernel,
    sipc_spring_kernel,
)
from drake_synergy.systems.hand_control_plant import HandControlPlant
from drake_synergy.systems.sipc_controller import SipcController

# The modelled commands must reproduce the logged ones to this (N m): then
# the timing model (which state, references and damping matrix each held
# command was computed from) is the run's own, to rounding.
COMMAND_MODEL_TOLERANCE = 1e-9


def command_samples(num_steps: int, control_steps: int) -> tuple:
    """(state_sample, reference_sample), each (num_steps,): the log sample
    whose plant state, and the one whose references and damping matrix,
    plant step k's command was computed from.

    A discrete MultibodyPlant steps in an unrestricted update, which Drake
    runs before the discrete updates of the same time, so a hold that
    ticks at t_i latches the controller's output at the stepped state
    x_{i+1} with the references and D of sample i (their own updates at
    t_i are discrete updates, simultaneous with the hold's). With a hold
    every ``control_steps`` plant steps from t = 0, step k >= 1 runs on
    u(x_{i+1}, r_i, D_i), i = control_steps ⌊(k − 1) / control_steps⌋, and
    step 0 on the hold runs.initialize_holds set, u(x_0, r_0, D_0).
    Without a hold (control_steps = 0) step k runs on u(x_k, r_k, D_k).
    """
    k = np.arange(num_steps)
    if control_steps <= 0:
        return k, k.copy()
    reference = control_steps * ((k - 1) // control_steps)
    reference[0] = 0
    state = reference + 1
    state[0] = 0
    return state, reference


def damping_design_samples(samples, damping_steps: int) -> np.ndarray:
    """For each log sample s, the sample d whose refresh designed the
    damping matrix D that sample s shows: D is refreshed every
    ``damping_steps`` plant steps from t = 0 (SipcDampingUpdates) at the
    state its update sees, x_{d+1}, and shows from sample d + 1 on; −1: the
    initialization event's design, at x_0 (sample 0)."""
    samples = np.asarray(samples)
    design = damping_steps * ((samples - 1) // damping_steps)
    return np.where(samples == 0, -1, design)


class SipcCommandModel:
    """The s-IPC's computation, offline: the controller's kernels on its
    calculator plant, and its damping design on a twin controller that
    designs D at every evaluation."""

    def __init__(self, built, params):
        spec, plant = built.spec, built.plant
        gravity = plant.gravity_field().gravity_vector()
        self.hand = HandControlPlant(spec, built.X_WP, gravity)
        n = spec.num_fingers
        self.pairs = frame_pair_indices(n)
        self.gains = (params.K_t_matrix(), params.K_r_matrix(), params.K_hc_vector(n))
        self.buffers = (
            np.eye(3),
            np.zeros(3),
            np.zeros((3, 3 * n)),
            np.zeros(6),
            np.zeros(n),
        )
        self.spring = np.zeros(self.hand.n_ind)
        self.u = np.zeros(self.hand.n_u)
        self.saturated = np.zeros(self.hand.n_u)
        self.v_ind = self.hand.n_q + self.hand.independent_v
        twin = SipcController(
            spec,
            dataclasses.replace(params, damping_period=0.0),
            built.X_WP,
            gravity_vector=gravity,
        )
        self.twin, self.twin_context = twin, twin.CreateDefaultContext()

    def spring_terms(self, state, reference):
        """(V_d, −∇V_d (n_ind,), gravity compensation (n_ind,)) at the hand
        state and references (R_des, x_des, rest lengths); arrays copied."""
        tips, J_ind, gravity = self.hand.hand_terms(state)
        _, V_d = sipc_spring_kernel(
            tips, *self.pairs, J_ind, reference, self.gains, *self.buffers,
            self.spring,
        )  # fmt: skip
        return V_d, self.spring.copy(), gravity.copy()

    def damping(self, state, reference):
        """D designed at the hand state (as read) and references."""
        R_des, x_des, rest_lengths = reference
        context = self.twin_context
        self.twin.GetInputPort("hand_state").FixValue(context, state)
        self.twin.GetInputPort("X_WO_desired").FixValue(
            context, RigidTransform(RotationMatrix(R_des), x_des)
        )
        self.twin.GetInputPort("rest_lengths").FixValue(context, rest_lengths)
        return self.twin.GetDampingMatrix(context)

    def command(self, state, reference, D):
        """Eq. (8) on the actuators at a hand state (as read), with D."""
        _, spring, gravity = self.spring_terms(state, reference)
        if D is None:
            D = self.damping(state, reference)
        sipc_actuation_kernel(
            spring,
            gravity,
            D,
            np.ascontiguousarray(state[self.v_ind]),
            self.hand.independent_of_actuator,
            self.hand.effort_limits,
            self.u,
            self.saturated,
        )
        return self.u.copy()


def steps_of(period: float, time_step: float) -> int:
    """A period in plant steps (0 for 0); it must be a whole number of
    them, as the timing model assumes."""
    steps = int(round(period / time_step))
    if period > 0 and (steps < 1 or abs(steps * time_step - period) > 1e-9):
        raise ValueError(
            f"run_energy_balance: the period {period} s is no whole number of "
            f"plant steps of {time_step} s"
        )
    return steps


@dataclasses.dataclass
class LockTiming:
    step: int | None = None  # the plant step a lock on the grid precedes
    stopped: np.ndarray | None = None  # that sample's state, finger stopped
    read_states: np.ndarray | None = None  # states the controller read
    unseen_samples: tuple = ()  # samples a held command read before a lock
    notes: list = dataclasses.field(default_factory=list)


def lock_timing(scenario, spec, hand, x_h, h, control_steps) -> LockTiming:
    """Where a finger_block's lock falls among the logs. runs.advance_to
    locks at the block's time, after that time's sample is published; the
    lock zeroes the finger's independent joint velocities (positions, and
    so the damping design, stay). On a plant step m, sample m shows the
    state before the lock and step m starts from it with the finger
    stopped: the lock's work is the kinetic energy it takes, and a
    controller without a hold reads the stopped state. Between steps m and
    m + 1, sample m + 1 shows the locked state while a hold that ticked at
    t_m latched the state before the lock, which no sample shows: the
    steps on that command are not checked."""
    lock = LockTiming()
    block = scenario.finger_block
    num_samples = x_h.shape[0]
    if block is None or block.time >= (num_samples - 1) * h:
        return lock
    finger = spec.fingers.index(block.finger)
    locked = [
        hand.n_q + hand.plant.GetJointByName(name, hand.instance).velocity_start()
        for name in spec.independent_joint_names
        if spec.finger_of_joint(name) == finger
    ]
    at = block.time / h
    if abs(at - round(at)) < 1e-9:
        lock.step = int(round(at))
        lock.stopped = x_h[lock.step].copy()
        lock.stopped[locked] = 0.0
        if not control_steps:
            lock.read_states = x_h.copy()
            lock.read_states[lock.step] = lock.stopped
            lock.unseen_samples = (lock.step,)
            lock.notes.append(
                f"step {lock.step} not checked: the controller read the stopped "
                "state, its sample (published before the lock) shows the "
                "command of the state before"
            )
        return lock
    m = int(np.floor(at))
    lock.notes.append(
        f"finger_block at {block.time} s, inside plant step {m}: the lock's "
        "energy removal (<= 0) is inside that step's closed-loop residual "
        "(the state it stopped is not logged)"
    )
    if control_steps and m % control_steps == 0:
        lock.unseen_samples = (m + 1,)
        lock.notes.append(
            f"steps {m + 1}-{m + control_steps} not checked: the hold at "
            f"t = {m * h:.4f} s latched the state before the lock, which no "
            "sample shows"
        )
    return lock


@dataclasses.dataclass
class ModelledCommands:
    modelled: np.ndarray  # (K + 1, n_u): on the state the controller read
    true: np.ndarray  # (K + 1, n_u): the same on the true state
    reference_sample: np.ndarray  # (K + 1,): command_samples
    unseen: np.ndarray  # (K + 1,) bool: read a state no sample shows


def model_commands(model, logs, references, lock, control_steps, damping_steps):
    """Each plant step's command from the logs: the state (with its sensor
    noise), references and damping matrix it was computed from
    (command_samples, damping_design_samples), through the controller's
    kernels."""
    x_h = logs["hand_state"]
    measured = logs.get("measured_hand_state", x_h)
    noise = measured - x_h  # the sensor noise of each sample's time
    noisy = "measured_hand_state" in logs
    num_samples = x_h.shape[0]
    state_sample, reference_sample = command_samples(num_samples, control_steps)
    unseen = np.isin(state_sample, lock.unseen_samples)
    designs = {}

    def damping_shown(sample):
        if damping_steps == 0:
            return None  # designed at every evaluation
        design = int(damping_design_samples(sample, damping_steps))
        if design not in designs:
            if design < 0:
                # The initialization event reads the references' state
                # before their own initialization: identity, zero, zero
                # (D depends on R_des only for anisotropic K_t, K_r).
                refs = (np.eye(3), np.zeros(3), references[0][2])
                designs[design] = model.damping(measured[0], refs)
            else:
                designs[design] = model.damping(
                    x_h[design + 1] + noise[design], references[design]
                )
        return designs[design]

    commanded = logs.get("actuation_command", logs["actuation"])
    x_read = lock.read_states if lock.read_states is not None else x_h
    modelled = np.empty((num_samples, model.hand.n_u))
    true = np.empty_like(modelled)
    for k in range(num_samples):
        if k > 1 and state_sample[k] == state_sample[k - 1]:
            modelled[k], true[k] = modelled[k - 1], true[k - 1]
            continue
        if unseen[k] and lock.read_states is None:
            # Read a state before a lock that no sample shows: not modelled,
            # not checked (lock_timing).
            modelled[k] = true[k] = commanded[k]
            continue
        s, r = state_sample[k], reference_sample[k]
        D = damping_shown(r)
        # What the controller read: the stepped state with the noise of
        # the tick's time (sample r), or sample k's reading without a hold.
        read = x_read[s] + noise[r if control_steps and k > 0 else k]
        modelled[k] = model.command(read, references[r], D)
        true[k] = model.command(x_read[s], references[r], D) if noisy else modelled[k]
    return ModelledCommands(modelled, true, reference_sample, unseen)
