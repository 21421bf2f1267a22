"""What a Python LeafSystem costs before any of its maths, not a test.

Quoted by benchmarks/README.md ("What the missed targets run into").

Two floors, each measured alternating with what it bounds (>= 5 repeats,
median and min-max):

* **The CLIK's update.** A system shaped as S5fhSynergyClik (its two
  vector inputs, its 13 discrete-state groups, the same reads and writes
  per tick: two input evaluations and finiteness checks, three state
  reads, four state writes) but no kinematics and no kernel, driven as
  bench_s5fh drives the CLIK (a fixed input changed, the unique periodic
  update evaluated and written back), against the CLIK's plain tick.
* **A controller at 1 kHz.** The ``sipc_ball_manipulation`` physics
  replaying its recorded actuation (bench_closed_loop.replay) plus a Python
  feedthrough system that reads the hand state and writes the actuation
  size, sampled by a ZeroOrderHold at 1 ms and added to the replayed
  actuation (it outputs zeros): doing nothing, and busy for 20 and 40 µs per
  evaluation. Its ratio to the replay alone is what any Python controller
  ticking at 1 kHz pays for being there, and the slope what each µs of its
  own work costs in the loop.

    python benchmarks/investigations/bench_python_floor.py [--repeats N]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Adder, TrajectorySource, ZeroOrderHold
from pydrake.trajectories import PiecewisePolynomial

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from benchmarks import bench_closed_loop, bench_s5fh  # noqa: E402
from drake_synergy.experiments.salvietti import scenarios  # noqa: E402
from drake_synergy.experiments.salvietti.physics import (  # noqa: E402
    add_scenario_physics,
)

# S5fhSynergyClik's discrete-state groups (n_s = 3, five fingers, all
# employed): sigma, m_d, frozen, x_r, then the ones its plain tick leaves
# alone (dx_q, quality, gradient, ticks, sigma_q, values, warm, m_q, free_q).
_CLIK_GROUPS = (3, 9, 9, 15, 15, 1, 3, 2, 3, 7, 15, 9, 9)


class ClikShapedUpdate(LeafSystem):
    """The CLIK's ports, state and per-tick reads and writes, no maths."""

    def __init__(self):
        super().__init__()
        groups = [self.DeclareDiscreteState(n) for n in _CLIK_GROUPS]
        self._sigma, self._m_d, self._frozen, self._x_r = groups[:4]
        self.DeclarePeriodicDiscreteUpdateEvent(1e-3, 0.0, self._update)
        self._m = self.DeclareVectorInputPort("motor_positions", 9)
        self._c = self.DeclareVectorInputPort("motor_currents", 9)
        self._buffers = (np.zeros(3), np.zeros(9), np.zeros(15))

    def _update(self, context, discrete_state):
        state = context.get_discrete_state()
        m = self._m.Eval(context)
        math.isfinite(m @ m)
        self._c.Eval(context)
        state.get_vector(self._sigma).get_value()
        frozen = state.get_vector(self._frozen).get_value().copy()
        state.get_vector(self._m_d).get_value()
        sigma, m_d, x_r = self._buffers
        math.isfinite(m_d @ m_d)
        discrete_state.set_value(self._sigma, sigma)
        discrete_state.set_value(self._m_d, m_d)
        discrete_state.set_value(self._frozen, frozen)
        discrete_state.set_value(self._x_r, x_r)


def clik_shaped_update_us(n: int = 3000) -> float:
    """Median µs of one ClikShapedUpdate tick, driven as bench_s5fh does."""
    dut = ClikShapedUpdate()
    context = dut.CreateDefaultContext()
    m_value = dut.GetInputPort("motor_positions").FixValue(context, np.zeros(9))
    dut.GetInputPort("motor_currents").FixValue(context, np.zeros(9))
    times = np.empty(n)
    for i in range(n):
        m = np.full(9, 1e-3 * i)
        start = time.perf_counter()
        m_value.GetMutableData().set_value(m)
        context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))
        times[i] = time.perf_counter() - start
    return float(np.median(times) * 1e6)


class IdleController(LeafSystem):
    """Reads the hand state, optionally spins ``busy_us``, outputs zeros."""

    def __init__(self, num_states: int, num_actuators: int, busy_us: float):
        super().__init__()
        self._state = self.DeclareVectorInputPort("hand_state", num_states)
        self._zeros = np.zeros(num_actuators)
        self._busy = busy_us * 1e-6
        self.DeclareVectorOutputPort("actuation", num_actuators, self._calc)

    def _calc(self, context, output):
        self._state.Eval(context)
        start = time.perf_counter()
        while time.perf_counter() - start < self._busy:
            pass
        output.SetFromVector(self._zeros)


def replay_with_controller(scenario, times, u, busy_us=None) -> float:
    """Wall time (s) of the replay, with an IdleController at 1 kHz unless
    ``busy_us`` is None."""
    builder = DiagramBuilder()
    physics = add_scenario_physics(builder, scenario)
    plant = physics.plant
    source = builder.AddSystem(
        TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, u))
    )
    actuation = plant.get_actuation_input_port(physics.hand_instance)
    if busy_us is None:
        builder.Connect(source.get_output_port(), actuation)
    else:
        n_u = u.shape[0]
        controller = builder.AddSystem(
            IdleController(
                plant.num_multibody_states(physics.hand_instance), n_u, busy_us
            )
        )
        builder.Connect(
            plant.get_state_output_port(physics.hand_instance),
            controller.get_input_port(),
        )
        hold = builder.AddSystem(ZeroOrderHold(1e-3, n_u))
        builder.Connect(controller.get_output_port(), hold.get_input_port())
        adder = builder.AddSystem(Adder(2, n_u))
        builder.Connect(source.get_output_port(), adder.get_input_port(0))
        builder.Connect(hold.get_output_port(), adder.get_input_port(1))
        builder.Connect(adder.get_output_port(), actuation)
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(scenario.duration)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    if not 1 <= args.repeats <= 100:
        parser.error(f"--repeats must be in [1, 100], got {args.repeats}")

    clik, shaped = [], []
    for _ in range(args.repeats):
        clik.append(bench_s5fh.clik_step_cost_us(False, n=3000)["all"])
        shaped.append(clik_shaped_update_us())
    print(
        f"S5fhSynergyClik plain tick {np.median(clik):.1f} µs "
        f"({min(clik):.1f}-{max(clik):.1f}); the same ports and state with no "
        f"maths {np.median(shaped):.1f} µs ({min(shaped):.1f}-{max(shaped):.1f})"
    )

    scenario = scenarios.load_scenario("sipc_ball_manipulation")
    _, times, u, _ = bench_closed_loop.closed_loop(scenario)
    cases = (None, 0.0, 20.0, 40.0)
    walls = {case: [] for case in cases}
    for _ in range(args.repeats):
        for case in cases:
            walls[case].append(replay_with_controller(scenario, times, u, case))
    replay = np.median(walls[None])
    print(
        f"sipc_ball_manipulation replay: {replay:.3f} s for "
        f"{scenario.duration} s ({1e3 * replay / scenario.duration:.0f} µs "
        "per 1 ms step)"
    )
    for case in cases[1:]:
        ratios = [w / r for w, r in zip(walls[case], walls[None], strict=True)]
        print(
            f"  + a Python controller at 1 kHz, busy {case:.0f} µs: ratio "
            f"{np.median(walls[case]) / replay:.3f} "
            f"(pairs {min(ratios):.3f}-{max(ratios):.3f})"
        )


if __name__ == "__main__":
    main()
