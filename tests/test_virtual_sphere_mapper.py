"""VirtualSphereMapper (Salvietti et al. eqs. (1)-(5)) on the paradigmatic hand,
against the plant's kinematics, finite differences and eq. (5)."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from drake_synergy.hands import kinematics, models
from drake_synergy.object_mapping import virtual_sphere as mapping
from drake_synergy.synergies.basis import load_synergies
from drake_synergy.synergies.profiles import Sinusoid
from drake_synergy.systems.synergy_source import SynergySource
from drake_synergy.systems.virtual_sphere_mapper import VirtualSphereMapper

SANTELLO = Path(__file__).resolve().parents[2] / "shared" / "data" / "santello"


def _santello(n=2):
    if not (SANTELLO / "santello_S_20x15.csv").exists():
        pytest.skip("Santello reference data not present")
    return load_synergies(
        SANTELLO / "santello_S_20x15.csv",
        mean_path=SANTELLO / "santello_qm_1x20.csv",
        n=n,
    )


def _default(n=2):
    from drake_synergy.synergies import basis as synergies

    if not hasattr(synergies, "default_paradigmatic"):
        pytest.skip("default synergies not available")
    return synergies.default_paradigmatic(n)


BASES = {"santello": _santello, "default": _default}


class _Human:
    """An independent plant of the paradigmatic hand (palm at the origin)."""

    def __init__(self):
        self.spec = models.hand_spec("paradigmatic_hand")
        self.plant = MultibodyPlant(0.0)
        self.instance = models.add_hand(self.plant, "paradigmatic_hand")
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()

    def tips(self, q):
        self.plant.SetPositions(self.context, self.instance, q)
        return kinematics.fingertip_positions(
            self.plant, self.context, self.spec, self.instance
        )


def _evaluate(dut, context, z, zdot):
    dut.GetInputPort("z").FixValue(context, z)
    dut.GetInputPort("zdot").FixValue(context, zdot)
    return {
        name: dut.GetOutputPort(name).Eval(context).copy()
        for name in ("human_positions", "sphere", "sphere_twist")
    }


@pytest.mark.parametrize("basis_name", list(BASES))
def test_positions_sphere_and_twist_match_kinematics(basis_name):
    basis = BASES[basis_name]()
    dut = VirtualSphereMapper(synergies=basis)
    context = dut.CreateDefaultContext()
    human = _Human()
    rng = np.random.default_rng(0)
    for _ in range(5):
        z = rng.uniform(-1.0, 1.0, basis.n_z)
        zdot = rng.uniform(-1.0, 1.0, basis.n_z)
        out = _evaluate(dut, context, z, zdot)
        q = basis.mean + basis.S @ z
        np.testing.assert_allclose(out["human_positions"], q, atol=1e-15)
        tips = human.tips(q)
        center, radius = mapping.minimum_enclosing_sphere(tips)
        np.testing.assert_allclose(out["sphere"], np.append(center, radius))
        # Eq. (3) with the tip velocities from central differences along zdot.
        h = 1e-6
        tips_dot = (
            human.tips(q + h * basis.S @ zdot) - human.tips(q - h * basis.S @ zdot)
        ) / (2 * h)
        A_h = mapping.sphere_motion_matrix(tips, center)
        expected = np.linalg.pinv(A_h) @ tips_dot.ravel()
        np.testing.assert_allclose(out["sphere_twist"], expected, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("basis_name", list(BASES))
def test_twist_is_the_best_sphere_motion_of_the_fingertips(basis_name):
    """Along synergies 1 and 2, the twist's motion A_h t of the reference
    points is the least-squares fit of their finite-difference motion: the
    residual is orthogonal to every sphere motion (normal equations), and a
    step along the twist predicts the sphere-fitted fingertips."""
    basis = BASES[basis_name]()
    dut = VirtualSphereMapper(synergies=basis)
    context = dut.CreateDefaultContext()
    human = _Human()
    for k in range(2):
        zdot = np.eye(basis.n_z)[k]
        for z1 in (-0.5, 0.0, 0.5):
            z = np.zeros(basis.n_z)
            z[0] = z1
            out = _evaluate(dut, context, z, zdot)
            q = basis.mean + basis.S @ z
            tips = human.tips(q)
            h = 1e-6
            fd = (
                human.tips(q + h * basis.S[:, k]) - human.tips(q - h * basis.S[:, k])
            ) / (2 * h)
            A_h = mapping.sphere_motion_matrix(tips, out["sphere"][:3])
            residual = fd.ravel() - A_h @ out["sphere_twist"]
            scale = np.linalg.norm(A_h) * np.linalg.norm(fd)
            assert np.abs(A_h.T @ residual).max() < 1e-6 * scale
            # The sphere-like part of the motion is a real part of it.
            assert np.linalg.norm(A_h @ out["sphere_twist"]) > 0.2 * np.linalg.norm(fd)


def _robot_context(spec, q_ind):
    plant = MultibodyPlant(0.0)
    instance = models.add_hand(plant, spec.name)
    plant.Finalize()
    plant_context = plant.CreateDefaultContext()
    kinematics.set_hand_positions(plant, plant_context, spec, instance, q_ind)
    return plant, instance, plant_context


@pytest.mark.parametrize("robot_name", ["dlr_hand_ii", "schunk_s5fh"])
def test_eq5_robot_tips_follow_the_scaled_sphere_motion(robot_name):
    basis = _santello(2) if SANTELLO.exists() else _default(2)
    spec = models.hand_spec(robot_name)
    dut = VirtualSphereMapper(synergies=basis, robot=spec)
    context = dut.CreateDefaultContext()
    n_ind = len(spec.independent_joint_names)
    q_ind = np.full(n_ind, 0.3)
    plant, instance, plant_context = _robot_context(spec, q_ind)
    state = plant.GetPositionsAndVelocities(plant_context, instance)
    dut.GetInputPort("robot_state").FixValue(context, state)
    dut.GetInputPort("z").FixValue(context, [0.2, -0.1])
    dut.GetInputPort("zdot").FixValue(context, [1.0, 0.5])
    dut.ExecuteInitializationEvents(context)
    qdot = dut.GetOutputPort("robot_joint_velocities").Eval(context)
    twist = dut.GetOutputPort("sphere_twist").Eval(context)
    # k = r_r / r_h at start.
    human = _Human()
    _, r_h = mapping.minimum_enclosing_sphere(
        human.tips(basis.mean + basis.S @ [0.2, -0.1])
    )
    tips_r = kinematics.fingertip_positions(plant, plant_context, spec, instance)
    center_r, r_r = mapping.minimum_enclosing_sphere(tips_r)
    assert dut.scale(context) == pytest.approx(r_r / r_h, rel=1e-12)
    target = mapping.sphere_motion_matrix(tips_r, center_r) @ (
        mapping.scaling_matrix(r_r / r_h) @ twist
    )
    J_r = kinematics.fingertip_jacobian(plant, plant_context, spec, instance)
    J_r = J_r @ kinematics.coupling_matrix(spec)
    achieved = J_r @ qdot
    if J_r.shape[0] <= J_r.shape[1]:  # DLR Hand II: 12 x 12, reachable
        np.testing.assert_allclose(achieved, target, atol=1e-9 * np.abs(target).max())
    else:  # S5FH: 15 x 9, least squares (normal equations)
        normal = J_r.T @ (achieved - target)
        assert np.abs(normal).max() < 1e-9 * np.abs(J_r.T @ target).max()
        assert np.linalg.norm(achieved - target) < np.linalg.norm(target)


def test_mapper_rejects_a_basis_of_another_hand():
    from drake_synergy.synergies.basis import SynergyBasis

    basis = SynergyBasis(np.ones((3, 1)), np.zeros(3), ("a", "b", "c"))
    with pytest.raises(ValueError, match="paradigmatic hand's joints"):
        VirtualSphereMapper(synergies=basis)


@pytest.mark.parametrize("robot_name", ["dlr_hand_ii", "schunk_s5fh"])
def test_user_diagram_wires_source_and_mapper_to_a_robot(robot_name):
    """A plain DiagramBuilder, no project builder: source -> mapper, robot
    state from the simulation plant; the mapped joint velocities are logged
    at every step, finite and driven by the profile."""
    basis = _santello(2) if SANTELLO.exists() else _default(2)
    spec = models.hand_spec(robot_name)
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap")
    plant, _ = AddMultibodyPlant(config, builder)
    plant.mutable_gravity_field().set_gravity_vector([0, 0, 0])
    instance = models.add_hand(plant, robot_name)
    plant.Finalize()
    profile = Sinusoid(offset=[0.0, 0.0], amplitude=[0.5, 0.3], frequency_hz=1.0)
    source = builder.AddSystem(SynergySource(n_z=2, profile=profile))
    mapper = builder.AddSystem(VirtualSphereMapper(synergies=basis, robot=spec))
    builder.Connect(source.GetOutputPort("z"), mapper.GetInputPort("z"))
    builder.Connect(source.GetOutputPort("zdot"), mapper.GetInputPort("zdot"))
    builder.Connect(
        plant.get_state_output_port(instance), mapper.GetInputPort("robot_state")
    )
    logger = builder.AddSystem(VectorLogSink(len(spec.independent_joint_names)))
    builder.Connect(
        mapper.GetOutputPort("robot_joint_velocities"), logger.get_input_port()
    )
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.1)
    data = logger.FindLog(simulator.get_context()).data()
    assert data.shape[1] >= 100 and np.all(np.isfinite(data))
    assert np.abs(data).max() > 1e-3  # the sinusoid really drives the robot
