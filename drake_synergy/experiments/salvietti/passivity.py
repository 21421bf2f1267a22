"""Passivity check of the s-IPC: with constant references the closed-loop
energy E = ½ vᵀM v + V_d(q) of the hand must never grow (Salvietti et al. §III)."""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantValueSource,
    ConstantVectorSource,
    LogVectorOutput,
)

from drake_synergy.hands import kinematics, models
from drake_synergy.object_mapping.sipc_params import SipcParams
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
    spec = models.hand_spec(hand)
    rng = np.random.default_rng(seed)
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap")
    plant, _ = AddMultibodyPlant(config, builder)
    instance = models.add_hand(plant, hand)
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
