"""Per-step cost of SphereToSipcReference (µs): one periodic integration of
the sphere twist into the s-IPC references, a new twist each call.

    python benchmarks/bench_reference.py
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from drake_synergy.hands import kinematics, models
from drake_synergy.systems.sphere_to_sipc_reference import SphereToSipcReference


def step_cost_us(n_calls: int = 5000) -> float:
    spec = models.hand_spec("dlr_hand_ii")
    plant = MultibodyPlant(0.0)
    instance = models.add_hand(plant, spec)
    plant.Finalize()
    plant_context = plant.CreateDefaultContext()
    kinematics.set_hand_positions(
        plant, plant_context, spec, instance, np.full(12, 0.3)
    )
    dut = SphereToSipcReference(hand=spec)
    context = dut.CreateDefaultContext()
    dut.GetInputPort("sphere").FixValue(context, [0.0, 0.05, -0.04, 0.06])
    twist = dut.GetInputPort("sphere_twist").FixValue(context, np.zeros(7))
    dut.GetInputPort("hand_state").FixValue(
        context, plant.GetPositionsAndVelocities(plant_context)
    )
    dut.ExecuteInitializationEvents(context)
    rng = np.random.default_rng(0)
    times = np.empty(n_calls)
    for i in range(n_calls):
        twist.GetMutableData().set_value(rng.normal(0, 0.1, 7))
        start = time.perf_counter()
        updated = dut.EvalUniquePeriodicDiscreteUpdate(context)
        context.SetDiscreteState(updated)
        times[i] = time.perf_counter() - start
    return float(np.median(times) * 1e6)


if __name__ == "__main__":
    print(f"SphereToSipcReference: {step_cost_us():.1f} µs/step")
