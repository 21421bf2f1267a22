"""Cost of one s-IPC control step on the DLR Hand II.

Evaluates the ``actuation`` output of an SipcController (the static
Intrinsically Passive Controller of Salvietti, Wimböck and Prattichizzo) on
hand states around the ball grasp of the experiments, a new state each call
so that no cache hides the work; and the damping redesign the controller
triggers every ``damping_period``, amortised over the control ticks of that
period. Run as ``python benchmarks/bench_sipc.py``.
"""

import argparse
import time

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from drake_synergy.hands import kinematics, models
from drake_synergy.object_mapping.sipc_params import SipcParams
from drake_synergy.systems.sipc_controller import SipcController

# The ball grasp posture (abd, prox, med of thumb, index, middle, ring), rad.
GRASP_Q = np.radians([0, 10, 29.5, 0, 20, 62, 0, 10, 29.5, 0, 20, 62])
PRELOAD = 0.01  # m


def realistic_states(n, seed=0, hand="dlr_hand_ii", grasp_q=GRASP_Q):
    """n hand states near the grasp: joints within ±0.05 rad of it, joint
    speeds of a closing hand (0.3 rad/s standard deviation)."""
    spec = models.resolve_hand(hand)
    C = kinematics.coupling_matrix(spec)
    q0 = kinematics.coupling_offsets(spec)
    rng = np.random.default_rng(seed)
    q_ind = grasp_q + rng.uniform(-0.05, 0.05, (n, grasp_q.size))
    v_ind = rng.normal(0.0, 0.3, (n, grasp_q.size))
    return np.hstack((q_ind @ C.T + q0, v_ind @ C.T))


def step_costs_us(
    n_calls=2000, params=None, control_period=0.004, hand="dlr_hand_ii", grasp_q=None
):
    """Median wall times of the s-IPC's work, µs.

    Args:
        n_calls: Number of timed evaluations, each on a new hand state.
        params: SipcParams (default SipcParams(); with damping_period = 0 the
            damping design is part of every evaluation).
        control_period: The period at which the loop evaluates the
            controller (s): the ticks per damping redesign are
            damping_period / control_period.

    Returns:
        {"tick": one ``actuation`` evaluation with D held, "redesign": one
        damping redesign (the periodic discrete update, on the evaluated
        kinematics), "amortised": tick + redesign * control_period /
        damping_period (= tick when damping_period = 0)}.
    """
    params = SipcParams() if params is None else params
    spec = models.resolve_hand(hand)
    grasp_q = GRASP_Q if grasp_q is None else np.asarray(grasp_q, dtype=float)
    controller = SipcController(spec, params)
    context = controller.CreateDefaultContext()
    # References as a grasp sets them: the initial frame, preloaded lengths.
    plant = MultibodyPlant(time_step=1e-3)
    instance = models.add_hand(plant, spec)
    plant.Finalize()
    plant_context = plant.CreateDefaultContext()
    kinematics.set_hand_positions(plant, plant_context, spec, instance, grasp_q)
    X_WO, distances = controller.CalcVirtualObject(
        plant.GetPositions(plant_context, instance)
    )
    controller.GetInputPort("X_WO_desired").FixValue(context, X_WO)
    controller.GetInputPort("rest_lengths").FixValue(context, distances - PRELOAD)
    state_port = controller.GetInputPort("hand_state")
    actuation = controller.GetOutputPort("actuation")
    states = realistic_states(n_calls + 1, hand=spec, grasp_q=grasp_q)
    state_port.FixValue(context, states[-1])
    controller.ExecuteInitializationEvents(context)
    actuation.Eval(context)  # warm-up
    redesigning = params.damping_period > 0.0
    discrete = controller.AllocateDiscreteVariables()
    ticks = np.empty(n_calls)
    redesigns = np.empty(n_calls)
    for k in range(n_calls):
        state_port.FixValue(context, states[k])
        start = time.perf_counter()
        actuation.Eval(context)
        ticks[k] = time.perf_counter() - start
        if redesigning:
            # The callback of the periodic damping event, on the kinematics
            # the tick evaluated (as in a simulation step).
            start = time.perf_counter()
            controller._update_damping(context, discrete)
            redesigns[k] = time.perf_counter() - start
    tick = float(np.median(ticks) * 1e6)
    if not redesigning:
        return {"tick": tick, "redesign": 0.0, "amortised": tick}
    redesign = float(np.median(redesigns) * 1e6)
    share = control_period / params.damping_period
    return {"tick": tick, "redesign": redesign, "amortised": tick + redesign * share}


def step_cost_us(n_calls=2000, params=None, control_period=0.004):
    """The amortised figure of `step_costs_us` (µs per control tick)."""
    return step_costs_us(n_calls, params, control_period)["amortised"]


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n_calls", type=int, default=2000)
    args = parser.parse_args()
    print(f"s-IPC, DLR Hand II, medians of {args.n_calls} calls:")
    for control_period in (0.004, 0.001):
        held = step_costs_us(
            args.n_calls, SipcParams(damping_period=0.02), control_period
        )
        print(
            f"  at {1 / control_period:.0f} Hz, D every 0.02 s: tick "
            f"{held['tick']:.1f} µs + redesign {held['redesign']:.1f} µs "
            f"-> {held['amortised']:.1f} µs per tick"
        )
    fresh = step_cost_us(args.n_calls, SipcParams(damping_period=0.0))
    print(f"  damping redesigned every call (damping_period = 0): {fresh:.1f} µs")


if __name__ == "__main__":
    main()
