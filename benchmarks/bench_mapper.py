"""Per-step cost of the VirtualSphereMapper (µs): all outputs evaluated once
per step, the context's inputs changed between calls so no cache hides work.

    python benchmarks/bench_mapper.py
"""

from __future__ import annotations

import numpy as np

from drake_synergy.benchmarks.eval_timing import eval_cost_us
from drake_synergy.hands import models
from drake_synergy.synergies import basis as synergies
from drake_synergy.systems.virtual_sphere_mapper import VirtualSphereMapper


def _basis():
    if hasattr(synergies, "default_paradigmatic"):
        return synergies.default_paradigmatic(2)
    rng = np.random.default_rng(0)
    S = np.linalg.qr(rng.normal(size=(20, 2)))[0]
    return synergies.SynergyBasis(
        S, np.full(20, 0.3), synergies.PARADIGMATIC_JOINT_NAMES
    )


def step_cost_us(n_calls: int = 2000, robot: str | None = None) -> float:
    """Median µs of one step of the mapper (sphere + twist, and eq. (5) when a
    robot is given) on a recorded-like sinusoidal synergy input."""
    spec = models.hand_spec(robot) if robot else None
    dut = VirtualSphereMapper(synergies=_basis(), robot=spec)
    context = dut.CreateDefaultContext()
    z_port, zdot_port = dut.GetInputPort("z"), dut.GetInputPort("zdot")
    outputs = [
        dut.GetOutputPort(n) for n in ("human_positions", "sphere", "sphere_twist")
    ]
    if spec is not None:
        n_x = 2 * len(spec.joint_names)
        dut.GetInputPort("robot_state").FixValue(context, np.zeros(n_x))
        outputs.append(dut.GetOutputPort("robot_joint_velocities"))
    z_value = z_port.FixValue(context, np.zeros(2))
    zdot_value = zdot_port.FixValue(context, np.ones(2))
    dut.ExecuteInitializationEvents(context)
    t_steps = [1e-3 * i for i in range(n_calls)]
    z = [np.array([0.5 * np.sin(2 * t), 0.3 * np.sin(3 * t)]) for t in t_steps]
    zdot = [np.array([np.cos(2 * t), 0.9 * np.cos(3 * t)]) for t in t_steps]
    return eval_cost_us(context, outputs, [(z_value, z), (zdot_value, zdot)])


def main() -> None:
    print(f"VirtualSphereMapper: {step_cost_us():.1f} µs/step")
    print(
        "VirtualSphereMapper + eq. (5) DLR: "
        f"{step_cost_us(robot='dlr_hand_ii'):.1f} µs/step"
    )


if __name__ == "__main__":
    main()
