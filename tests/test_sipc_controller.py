"""Tests of the s-IPC controller system and the actuation cut.

Every check is against a computation on the simulation plant that does not
go through the controller: gravity from that plant's
CalcGravityGeneralizedForces and actuation matrix, potentials from the
fingertips of that plant, damping from its mass matrix.
"""

import numpy as np
import pytest
import scipy.optimize
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    ApplyMultibodyPlantConfig,
    ExternallyAppliedSpatialForce,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import (
    ConstantValueSource,
    ConstantVectorSource,
    LogVectorOutput,
)

from drake_synergy.hands import kinematics, models
from drake_synergy.object_mapping.sipc_damping import (
    joint_damping_matrix,
    stiffness_block,
    task_jacobian_from_tips,
)
from drake_synergy.object_mapping.sipc_frame import object_frame
from drake_synergy.object_mapping.sipc_params import SipcParams
from drake_synergy.object_mapping.sipc_potentials import (
    connection_potential,
    sipc_potential_and_gradient,
    spatial_spring_potential,
)
from drake_synergy.systems.actuation_cut import ActuationCut
from drake_synergy.systems.recorder import pose_to_vector
from drake_synergy.systems.sipc_controller import SipcController

DLR = models.hand_spec("dlr_hand_ii")
PLANT_CONFIG = MultibodyPlantConfig(
    time_step=1e-3, discrete_contact_approximation="sap", contact_model="point"
)
# The ball grasp (independent joints abd, prox, med of thumb, index, middle,
# ring): thumb and middle close on the 35 mm-radius ball at about proximal
# 10 deg, medial 30 deg (opened by 0.5 deg so that nothing touches at t = 0),
# index and ring flexed around its sides below the equator. Every hand
# geometry is 0.5-4 mm from the ball.
GRASP_Q = np.radians([0, 10, 29.5, 0, 20, 62, 0, 10, 29.5, 0, 20, 62])
BALL_IN_PALM = np.array([0.0, 0.0924, 0.074])
# Gains for the grasp with a lost finger. The virtual object is the tip
# centroid, so a limp finger still moves it; for n = 4 the remaining fingers
# keep the object where it is when K_t ~ (1 + (n - 1)^2) / (n - 1) K_hc
# ~ 3.3 K_hc (the linearised balance of the spatial spring against the
# connecting springs), and a soft K_r keeps the limp finger's turn of the
# frame from wringing the object.
GRASP_PARAMS = SipcParams(K_t=[1000.0] * 3, K_r=[0.05] * 3)
PRELOAD = 0.010  # m, rest lengths this much shorter than the initial distances
SUPPORT_RELEASE = 0.5  # s


def add_dlr_plant(builder, X_WP=None, with_ball=False):
    plant, _ = AddMultibodyPlant(PLANT_CONFIG, builder)
    hand = models.add_hand(plant, "dlr_hand_ii", X_WP)
    if with_ball:
        X_WP = X_WP if X_WP is not None else RigidTransform()
        models.add_object(plant, "ball", X_WP @ RigidTransform(BALL_IN_PALM))
    plant.Finalize()
    return plant, hand


def bare_plant(name, X_WP=None):
    """A plant of one hand without SceneGraph (no contact), SAP."""
    plant = MultibodyPlant(time_step=1e-3)
    ApplyMultibodyPlantConfig(PLANT_CONFIG, plant)
    hand = models.add_hand(plant, name, X_WP)
    plant.Finalize()
    return plant, hand


def joint_limits(plant, hand, spec):
    joints = [plant.GetJointByName(n, hand) for n in spec.independent_joint_names]
    low = np.array([j.position_lower_limits()[0] for j in joints])
    high = np.array([j.position_upper_limits()[0] for j in joints])
    return low, high


def random_hand_state(plant, hand, spec, rng, speed=0.0):
    """[q; v] with independent joints in the middle of their ranges."""
    low, high = joint_limits(plant, hand, spec)
    C = kinematics.coupling_matrix(spec)
    q_ind = low + (high - low) * rng.uniform(0.3, 0.7, low.size)
    v_ind = rng.normal(0.0, speed, low.size) if speed > 0.0 else np.zeros(low.size)
    return np.concatenate((C @ q_ind, C @ v_ind))


def _actuator_columns(plant, hand):
    return [
        int(plant.get_joint_actuator(index).input_start())
        for index in plant.GetJointActuatorIndices(hand)
    ]


def gravity_actuation(plant, context, hand, spec):
    """The actuation u that balances gravity, from the plant alone: the
    reduced statics C^T (B u + tau_g) = 0, B the plant's actuation matrix."""
    columns = kinematics.hand_velocity_columns(plant, spec, hand)
    B = plant.MakeActuationMatrix()[columns][:, _actuator_columns(plant, hand)]
    tau_g = plant.CalcGravityGeneralizedForces(context)[columns]
    C = kinematics.coupling_matrix(spec)
    return np.linalg.solve(C.T @ B, -C.T @ tau_g)


def fix_references(dut, context, X_WO_desired, rest_lengths):
    dut.GetInputPort("X_WO_desired").FixValue(context, X_WO_desired)
    dut.GetInputPort("rest_lengths").FixValue(context, rest_lengths)


def connect_references(builder, dut, X_WO_desired, rest_lengths):
    """Feeds the controller's two references from constant sources."""
    source = builder.AddSystem(ConstantValueSource(AbstractValue.Make(X_WO_desired)))
    builder.Connect(source.get_output_port(), dut.GetInputPort("X_WO_desired"))
    lengths = builder.AddSystem(ConstantVectorSource(rest_lengths))
    builder.Connect(lengths.get_output_port(), dut.GetInputPort("rest_lengths"))


def offset_pose(X, rng, angle=0.09, distance=0.01):
    """X turned by `angle` (rad) about a random axis and shifted by
    `distance` (m) in a random direction."""
    axis = rng.normal(size=3)
    shift = rng.normal(size=3)
    rotation = RotationMatrix(AngleAxis(angle, axis / np.linalg.norm(axis)))
    return RigidTransform(
        rotation @ X.rotation(),
        X.translation() + distance * shift / np.linalg.norm(shift),
    )


# ---------------------------------------------------------------- statics


@pytest.mark.parametrize("name", ["dlr_hand_ii", "schunk_s5fh", "paradigmatic_hand"])
def test_equilibrium_references_give_pure_gravity_compensation(name):
    spec = models.hand_spec(name)
    X_WP = RigidTransform(RollPitchYaw(0.4, -0.7, 1.1), [0.1, -0.2, 0.3])
    plant, hand = bare_plant(name, X_WP)
    plant_context = plant.CreateDefaultContext()
    dut = SipcController(spec, X_WP=X_WP)
    context = dut.CreateDefaultContext()
    n_u = plant.num_actuated_dofs(hand)
    assert dut.GetInputPort("hand_state").size() == 2 * len(spec.joint_names)
    assert dut.GetInputPort("rest_lengths").size() == spec.num_fingers
    assert dut.GetOutputPort("actuation").size() == n_u
    rng = np.random.default_rng(1)
    for _ in range(3):
        state = random_hand_state(plant, hand, spec, rng)
        plant.SetPositionsAndVelocities(plant_context, hand, state)
        dut.GetInputPort("hand_state").FixValue(context, state)
        X_WO, distances = dut.CalcVirtualObject(state)
        fix_references(dut, context, X_WO, distances)
        u = dut.GetOutputPort("actuation").Eval(context)
        assert not dut.GetOutputPort("saturated").Eval(context).any()
        expected = gravity_actuation(plant, plant_context, hand, spec)
        np.testing.assert_allclose(u, expected, rtol=0.0, atol=1e-9)
        assert dut.GetOutputPort("potential_energy").Eval(context)[0] == pytest.approx(
            0.0, abs=1e-12
        )


def test_monitoring_outputs_match_the_plant_fingertips():
    plant, hand = bare_plant("dlr_hand_ii")
    plant_context = plant.CreateDefaultContext()
    dut = SipcController(DLR, GRASP_PARAMS)
    context = dut.CreateDefaultContext()
    rng = np.random.default_rng(2)
    state = random_hand_state(plant, hand, DLR, rng)
    plant.SetPositionsAndVelocities(plant_context, hand, state)
    tips = kinematics.fingertip_positions(plant, plant_context, DLR, hand)
    frame = object_frame(tips)
    X_WO, distances = dut.CalcVirtualObject(state)
    np.testing.assert_allclose(X_WO.rotation().matrix(), frame.R, atol=1e-12)
    np.testing.assert_allclose(X_WO.translation(), tips.mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(
        distances, np.linalg.norm(tips - tips.mean(axis=0), axis=1), atol=1e-12
    )

    X_des = offset_pose(X_WO, rng)
    rest_lengths = distances - 0.01
    dut.GetInputPort("hand_state").FixValue(context, state)
    fix_references(dut, context, X_des, rest_lengths)
    V_d, _, terms = sipc_potential_and_gradient(
        tips,
        X_des,
        rest_lengths,
        GRASP_PARAMS.K_t_matrix(),
        GRASP_PARAMS.K_r_matrix(),
        GRASP_PARAMS.K_hc_vector(4),
    )
    X_out = dut.GetOutputPort("X_WO").Eval(context)
    assert X_out.IsNearlyEqualTo(X_WO, 1e-12)
    assert dut.GetOutputPort("potential_energy").Eval(context)[0] == pytest.approx(
        V_d, rel=1e-12
    )
    np.testing.assert_allclose(
        dut.GetOutputPort("object_wrench").Eval(context),
        terms.object_wrench,
        rtol=1e-12,
    )
    np.testing.assert_allclose(
        dut.GetOutputPort("connection_forces").Eval(context),
        300.0 * 0.01 * np.ones(4),
        rtol=1e-12,
    )
    assert dut.GetOutputPort("singular").Eval(context)[0] == 0.0

    # The stacked telemetry: the same values, the pose as pose_to_vector.
    telemetry = dut.GetOutputPort("telemetry").Eval(context)
    layout = dut.telemetry_layout()
    assert [name for name, _ in layout] == [
        "X_WO",
        "object_wrench",
        "connection_forces",
        "potential_energy",
    ]
    assert telemetry.shape == (sum(size for _, size in layout),)
    pieces = np.split(telemetry, np.cumsum([size for _, size in layout])[:-1])
    np.testing.assert_allclose(pieces[0], pose_to_vector(X_out), rtol=0, atol=1e-12)
    for (name, _), piece in zip(layout[1:], pieces[1:], strict=True):
        np.testing.assert_array_equal(piece, dut.GetOutputPort(name).Eval(context))
    # The actuation and the telemetry in one vector, for one hold.
    np.testing.assert_array_equal(
        dut.GetOutputPort("actuation_and_telemetry").Eval(context),
        np.concatenate((dut.GetOutputPort("actuation").Eval(context), telemetry)),
    )


def test_singular_frame_is_reported_without_nan():
    # Index and ring abducted towards each other until their tips meet:
    # x_2 = x_4, a singular frame of eq. (7).
    plant, hand = bare_plant("dlr_hand_ii")
    plant_context = plant.CreateDefaultContext()
    q_ind = np.radians([0, 10, 30, 0, 10, 10, 0, 10, 30, 0, 10, 10])

    def index_tip_x(abduction):
        q_ind[3], q_ind[9] = abduction, -abduction
        kinematics.set_hand_positions(plant, plant_context, DLR, hand, q_ind)
        return kinematics.fingertip_positions(plant, plant_context, DLR, hand)[1, 0]

    scipy.optimize.brentq(index_tip_x, -0.52, 0.0, xtol=1e-14)
    tips = kinematics.fingertip_positions(plant, plant_context, DLR, hand)
    np.testing.assert_allclose(tips[1], tips[3], atol=1e-12)
    state = np.concatenate((plant.GetPositions(plant_context, hand), np.zeros(16)))
    state[16:] = 0.1  # moving, so the damping is exercised too
    dut = SipcController(DLR, SipcParams(damping_period=0.0))
    context = dut.CreateDefaultContext()
    dut.GetInputPort("hand_state").FixValue(context, state)
    fix_references(dut, context, RigidTransform(tips.mean(axis=0)), np.full(4, 0.03))
    assert dut.GetOutputPort("singular").Eval(context)[0] == 1.0
    for port in ("actuation", "object_wrench", "connection_forces"):
        assert np.all(np.isfinite(dut.GetOutputPort(port).Eval(context))), port
    D = dut.GetDampingMatrix(context)
    assert np.all(np.isfinite(D)) and np.linalg.eigvalsh(D).min() > 0.0


# ------------------------------------------------------ gradient, damping


def potential_through_plant(plant, context, hand, q_ind, X_des, rest_lengths):
    """V_d(theta) from the plant's fingertips and the potential functions."""
    kinematics.set_hand_positions(plant, context, DLR, hand, q_ind)
    tips = kinematics.fingertip_positions(plant, context, DLR, hand)
    frame = object_frame(tips)
    R_des, x_des = X_des.rotation().matrix(), X_des.translation()
    V_s = spatial_spring_potential(
        frame.R,
        frame.x,
        R_des,
        x_des,
        GRASP_PARAMS.K_t_matrix(),
        GRASP_PARAMS.K_r_matrix(),
    )
    V_hc = connection_potential(
        tips, frame.x, rest_lengths, GRASP_PARAMS.K_hc_vector(4)
    )
    return V_s + V_hc


def test_spring_torque_is_minus_the_gradient_of_the_potential():
    plant, hand = bare_plant("dlr_hand_ii")
    plant_context = plant.CreateDefaultContext()
    fd_context = plant.CreateDefaultContext()
    dut = SipcController(DLR, GRASP_PARAMS)
    context = dut.CreateDefaultContext()
    independent = DLR.independent_joint_names
    order = [independent.index(name) for name in dut.actuator_joint_names]
    C = kinematics.coupling_matrix(DLR)
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(4):
        state = random_hand_state(plant, hand, DLR, rng)
        plant.SetPositionsAndVelocities(plant_context, hand, state)
        X_WO, distances = dut.CalcVirtualObject(state)
        X_des = offset_pose(X_WO, rng, angle=np.radians(10.0))
        rest_lengths = distances + rng.uniform(-0.01, 0.01, 4)
        dut.GetInputPort("hand_state").FixValue(context, state)
        fix_references(dut, context, X_des, rest_lengths)
        u = dut.GetOutputPort("actuation").Eval(context)
        assert not dut.GetOutputPort("saturated").Eval(context).any()
        spring = u - gravity_actuation(plant, plant_context, hand, DLR)

        q_ind = np.linalg.lstsq(C, state[:16], rcond=None)[0]
        gradient = np.empty(q_ind.size)
        for j in range(q_ind.size):
            step = np.zeros(q_ind.size)
            step[j] = h
            V_plus, V_minus = (
                potential_through_plant(
                    plant, fd_context, hand, q_ind + s, X_des, rest_lengths
                )
                for s in (step, -step)
            )
            gradient[j] = (V_plus - V_minus) / (2.0 * h)
        expected = -gradient[order]
        error = np.linalg.norm(spring - expected) / np.linalg.norm(expected)
        assert error < 1e-6, (spring, expected)


def test_damping_is_the_double_diagonalisation_design_and_spd():
    plant, hand = bare_plant("dlr_hand_ii")
    plant_context = plant.CreateDefaultContext()
    params = SipcParams(K_t=[500.0, 300.0, 800.0], K_r=[0.3, 0.5, 0.2], xi=0.8)
    dut = SipcController(DLR, params)
    context = dut.CreateDefaultContext()
    C = kinematics.coupling_matrix(DLR)
    rng = np.random.default_rng(4)
    state = random_hand_state(plant, hand, DLR, rng, speed=0.5)
    plant.SetPositionsAndVelocities(plant_context, hand, state)
    X_WO, distances = dut.CalcVirtualObject(state)
    X_des = offset_pose(X_WO, rng)
    dut.GetInputPort("hand_state").FixValue(context, state)
    fix_references(dut, context, X_des, distances)
    dut.ExecuteInitializationEvents(context)
    D = dut.GetDampingMatrix(context)

    tips = kinematics.fingertip_positions(plant, plant_context, DLR, hand)
    J_ind = kinematics.fingertip_jacobian(plant, plant_context, DLR, hand) @ C
    columns = kinematics.hand_velocity_columns(plant, DLR, hand)
    M = plant.CalcMassMatrix(plant_context)[np.ix_(columns, columns)]
    J_tot = task_jacobian_from_tips(object_frame(tips), tips) @ J_ind
    K_x = stiffness_block(
        params.K_t_matrix(),
        params.K_r_matrix(),
        params.K_hc_vector(4),
        X_des.rotation().matrix(),
    )
    expected = joint_damping_matrix(J_tot, C.T @ M @ C, K_x, 0.8, params.joint_damping)
    np.testing.assert_allclose(D, expected, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(D, D.T, rtol=0.0, atol=1e-15)
    assert np.linalg.eigvalsh(D).min() >= params.joint_damping * (1.0 - 1e-9)

    # The damping term of the law: u(v) - u(0) = -D theta_dot (actuator order).
    order = [DLR.independent_joint_names.index(n) for n in dut.actuator_joint_names]
    u_moving = dut.GetOutputPort("actuation").Eval(context).copy()
    resting = state.copy()
    resting[16:] = 0.0
    dut.GetInputPort("hand_state").FixValue(context, resting)
    u_resting = dut.GetOutputPort("actuation").Eval(context)
    v_ind = np.linalg.lstsq(C, state[16:], rcond=None)[0]
    np.testing.assert_allclose(
        u_moving - u_resting, -(D @ v_ind)[order], rtol=1e-9, atol=1e-12
    )


def test_damping_is_held_between_refreshes():
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(time_step=1e-3))
    ApplyMultibodyPlantConfig(PLANT_CONFIG, plant)
    hand = models.add_hand(plant, "dlr_hand_ii")
    plant.Finalize()
    params = SipcParams(damping_period=0.005)
    dut = SipcController.AddToBuilder(
        builder=builder, plant=plant, hand_instance=hand, hand=DLR, params=params
    )
    state = random_hand_state(plant, hand, DLR, np.random.default_rng(5), speed=1.0)
    X_WO, distances = dut.CalcVirtualObject(state)
    connect_references(builder, dut, X_WO, distances)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    plant.SetPositionsAndVelocities(plant.GetMyContextFromRoot(root), hand, state)
    dut_context = dut.GetMyContextFromRoot(root)

    def fresh_damping(hand_state):
        # The design at a given state, by a controller refreshed every call.
        fresh = SipcController(DLR, SipcParams(damping_period=0.0))
        fresh_context = fresh.CreateDefaultContext()
        fresh.GetInputPort("hand_state").FixValue(fresh_context, hand_state)
        fix_references(fresh, fresh_context, X_WO, distances)
        return fresh.GetDampingMatrix(fresh_context)

    simulator.Initialize()
    np.testing.assert_allclose(
        dut.GetDampingMatrix(dut_context), fresh_damping(state), rtol=1e-12
    )
    # One sample per plant step over two refresh periods.
    states, dampings = [], []
    for step in range(1, 12):
        simulator.AdvanceTo(step * 1e-3)
        states.append(
            plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(root), hand)
        )
        dampings.append(dut.GetDampingMatrix(dut_context))
    changes = [
        k for k in range(1, len(dampings)) if np.any(dampings[k] != dampings[k - 1])
    ]
    # D changes once per period and is held in between.
    assert len(changes) == 2 and changes[1] - changes[0] == 5, changes
    for k in changes:
        # The held D is the design at a state sampled at its refresh.
        errors = [
            np.abs(dampings[k] - fresh_damping(x)).max() for x in states[k - 1 : k + 1]
        ]
        assert min(errors) < 1e-12 * np.abs(dampings[k]).max(), errors
    # ... and not the design at the states in between.
    held = changes[1] - 1
    assert not np.allclose(dampings[held], fresh_damping(states[held]), rtol=1e-6)


# ------------------------------------------------------------- passivity

# Per-step tolerance on the rise of E = 1/2 v^T M v + V_d. The plant samples
# the actuation at the start of each 1 ms step (zero-order hold), so the
# spring's work over a step misses -Delta V_d by about
# 1/2 h^2 theta_dot^T K_theta theta_dot, K_theta = J_tot^T K_x J_tot; at
# these states (|K_theta| <= ~45 N·m/rad, theta_dot ~ N(0, 0.5) rad/s) that
# is <= 5e-6 J, while the damping removes h theta_dot^T D theta_dot, larger
# by an order. 1e-6 J is 5e-5 of E(0); a controller that injected energy
# (wrong gradient sign, indefinite D) would add h |tau| |theta_dot| ~ 1e-4 J
# per step.
ENERGY_TOLERANCE = 1e-6


def test_closed_loop_energy_never_increases_and_decays():
    plant, hand = bare_plant("dlr_hand_ii")
    energy_context = plant.CreateDefaultContext()
    worst_rise = -np.inf
    for seed in range(10):
        rng = np.random.default_rng(100 + seed)
        builder = DiagramBuilder()
        sim_plant = builder.AddSystem(MultibodyPlant(time_step=1e-3))
        ApplyMultibodyPlantConfig(PLANT_CONFIG, sim_plant)
        sim_hand = models.add_hand(sim_plant, "dlr_hand_ii")
        sim_plant.Finalize()
        dut = SipcController.AddToBuilder(
            builder=builder, plant=sim_plant, hand_instance=sim_hand, hand=DLR
        )
        state = random_hand_state(plant, hand, DLR, rng, speed=0.5)
        X_WO, distances = dut.CalcVirtualObject(state)
        connect_references(
            builder,
            dut,
            offset_pose(X_WO, rng),
            distances + rng.uniform(-0.005, 0.005, 4),
        )
        V_log = LogVectorOutput(dut.GetOutputPort("potential_energy"), builder)
        x_log = LogVectorOutput(sim_plant.get_state_output_port(sim_hand), builder)
        diagram = builder.Build()
        simulator = Simulator(diagram)
        root = simulator.get_mutable_context()
        sim_plant.SetPositionsAndVelocities(
            sim_plant.GetMyContextFromRoot(root), sim_hand, state
        )
        simulator.AdvanceTo(1.0)
        V = V_log.FindLog(simulator.get_context()).data()[0]
        x = x_log.FindLog(simulator.get_context()).data()
        assert x.shape[1] == 1001  # one sample per step
        kinetic = np.empty(x.shape[1])
        for k in range(x.shape[1]):
            plant.SetPositionsAndVelocities(energy_context, hand, x[:, k])
            v = x[16:, k]
            kinetic[k] = 0.5 * v @ plant.CalcMassMatrix(energy_context) @ v
        E = kinetic + V
        rises = np.diff(E)
        worst_rise = max(worst_rise, rises.max())
        assert rises.max() <= ENERGY_TOLERANCE, (seed, rises.max())
        # It decays: the motion dies out and E settles at most at half its
        # start (V_d need not reach 0, the references are not all reachable).
        assert E[-1] < 0.5 * E[0], (seed, E[0], E[-1])
        assert kinetic[-1] < 1e-2 * E[0], (seed, kinetic[-1], E[0])
    # The sampled energy in fact falls at every step.
    assert worst_rise < 0.0


# ----------------------------------------------------------------- grasps


class BallSupport(LeafSystem):
    """Cancels the ball's weight until `release_time`, then nothing."""

    def __init__(self, plant, body, release_time):
        super().__init__()
        self._index = body.index()
        self._weight = -body.default_mass() * plant.gravity_field().gravity_vector()
        self._release_time = release_time
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc,
            {self.time_ticket()},
        )

    def _calc(self, context, output):
        force = ExternallyAppliedSpatialForce()
        force.body_index = self._index
        supported = context.get_time() < self._release_time
        force.F_Bq_W = SpatialForce(
            np.zeros(3), self._weight if supported else np.zeros(3)
        )
        output.set_value([force])


def simulate_grasp(*, params, cut_finger=None, cut_time=1.0, duration=2.5):
    """The ball grasp with references = the initial frame, preloaded rest
    lengths and the support released at SUPPORT_RELEASE; returns the logs."""
    builder = DiagramBuilder()
    plant, hand = add_dlr_plant(builder, with_ball=True)
    kinematics.set_default_hand_positions(plant, DLR, hand, GRASP_Q)
    dut = builder.AddSystem(SipcController(DLR, params))
    builder.Connect(plant.get_state_output_port(hand), dut.GetInputPort("hand_state"))
    actuation = dut.GetOutputPort("actuation")
    if cut_finger is not None:
        cut = builder.AddSystem(
            ActuationCut(
                hand=DLR,
                finger=cut_finger,
                cut_time=cut_time,
                actuator_joint_names=dut.actuator_joint_names,
            )
        )
        builder.Connect(actuation, cut.GetInputPort("actuation_in"))
        actuation = cut.GetOutputPort("actuation")
    builder.Connect(actuation, plant.get_actuation_input_port(hand))
    ball = plant.GetBodyByName("ball")
    support = builder.AddSystem(BallSupport(plant, ball, SUPPORT_RELEASE))
    builder.Connect(
        support.get_output_port(), plant.get_applied_spatial_force_input_port()
    )
    initial = plant.GetPositions(plant.CreateDefaultContext(), hand)
    X_WO, distances = dut.CalcVirtualObject(initial)
    connect_references(builder, dut, X_WO, distances - PRELOAD)
    ball_log = LogVectorOutput(
        plant.get_state_output_port(plant.GetModelInstanceByName("ball")), builder
    )
    u_log = LogVectorOutput(actuation, builder)
    diagram = builder.Build()

    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(root)
    query = plant.get_geometry_query_input_port().Eval(plant_context)
    pairs = query.ComputeSignedDistancePairwiseClosestPoints(0.01)
    assert min(pair.distance for pair in pairs) > 0.0  # nothing touches at t = 0
    simulator.AdvanceTo(SUPPORT_RELEASE)
    p_release = plant.EvalBodyPoseInWorld(plant_context, ball).translation().copy()
    simulator.AdvanceTo(duration)

    contact = plant.get_contact_results_output_port().Eval(plant_context)
    normal_forces = {}
    for i in range(contact.num_point_pair_contacts()):
        info = contact.point_pair_contact_info(i)
        bodies = {
            plant.get_body(info.bodyA_index()).name(),
            plant.get_body(info.bodyB_index()).name(),
        }
        if "ball" not in bodies:
            continue
        (other,) = bodies - {"ball"}
        normal = info.point_pair().nhat_BA_W
        finger = other.split("_")[0]  # "<finger>_<link>" or "palm"
        normal_forces[finger] = normal_forces.get(finger, 0.0) + abs(
            info.contact_force() @ normal
        )
    context = simulator.get_context()
    ball_log = ball_log.FindLog(context)
    after = ball_log.sample_times() >= SUPPORT_RELEASE
    ball_positions = ball_log.data()[4:7]
    displacement = np.linalg.norm(ball_positions[:, after] - p_release[:, None], axis=0)
    return {
        "displacement": displacement,
        "normal_forces": normal_forces,
        "times": u_log.FindLog(context).sample_times(),
        "actuation": u_log.FindLog(context).data(),
        "effort_limits": dut.effort_limits,
        "ball": ball_positions,
    }


@pytest.mark.parametrize(
    "params", [SipcParams(), GRASP_PARAMS], ids=["default_gains", "grasp_gains"]
)
def test_ball_is_held_after_the_support_is_released(params):
    result = simulate_grasp(params=params)
    displacement = result["displacement"]
    assert displacement.max() < 5e-3, displacement.max()
    forces = result["normal_forces"]
    in_contact = [f for f in DLR.fingers if forces.get(f, 0.0) > 0.1]
    assert len(in_contact) >= 3, forces
    assert set(forces) <= set(DLR.fingers), forces  # no palm contact
    assert np.all(np.abs(result["actuation"]).max(axis=1) <= result["effort_limits"])


@pytest.mark.parametrize("finger", ["index", "ring"])
def test_remaining_fingers_keep_the_ball_when_one_loses_actuation(finger):
    result = simulate_grasp(params=GRASP_PARAMS, cut_finger=finger, cut_time=1.0)
    assert np.all(np.isfinite(result["ball"]))
    assert np.all(np.isfinite(result["actuation"]))
    displacement = result["displacement"]
    assert displacement.max() < 10e-3, displacement.max()
    forces = result["normal_forces"]
    others = [f for f in DLR.fingers if f != finger]
    assert all(forces.get(f, 0.0) > 0.1 for f in others), forces
    limits = result["effort_limits"]
    assert np.all(np.abs(result["actuation"]) <= limits[:, None] * (1.0 + 1e-12))
    cut = ActuationCut(hand=DLR, finger=finger, cut_time=1.0).cut_mask
    late = result["times"] >= 1.0
    assert late.any() and np.all(result["actuation"][cut][:, late] == 0.0)
    assert np.any(result["actuation"][cut][:, ~late] != 0.0)


# ------------------------------------------------------ user-built diagram


def test_controller_wired_by_hand_in_a_rotated_scene_keeps_the_hand_still():
    # The palm lies on its side, so gravity loads the abduction joints.
    X_WP = RigidTransform(RollPitchYaw(np.pi / 2, 0.3, -np.pi / 3), [0.2, 0.1, 0.4])
    builder = DiagramBuilder()
    plant, hand = add_dlr_plant(builder, X_WP, with_ball=False)
    kinematics.set_default_hand_positions(plant, DLR, hand, GRASP_Q + 0.1)
    dut = builder.AddNamedSystem("sipc", SipcController(DLR, SipcParams(), X_WP))
    builder.Connect(plant.get_state_output_port(hand), dut.GetInputPort("hand_state"))
    builder.Connect(
        dut.GetOutputPort("actuation"), plant.get_actuation_input_port(hand)
    )
    initial = plant.GetPositions(plant.CreateDefaultContext(), hand)
    X_WO, distances = dut.CalcVirtualObject(initial)
    connect_references(builder, dut, X_WO, distances)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.3)
    root = simulator.get_context()
    plant_context = plant.GetMyContextFromRoot(root)
    q = plant.GetPositions(plant_context, hand)
    np.testing.assert_allclose(q, initial, atol=1e-5)
    dut_context = dut.GetMyContextFromRoot(root)
    u = dut.GetOutputPort("actuation").Eval(dut_context)
    expected = gravity_actuation(plant, plant_context, hand, DLR)
    # Not zero: the hand is held against a gravity that matters.
    assert np.abs(expected).max() > 0.05
    np.testing.assert_allclose(u, expected, atol=1e-5)
    assert dut.GetOutputPort("potential_energy").Eval(dut_context)[0] < 1e-9


def test_add_to_builder_infers_and_checks_the_palm_pose():
    X_WP = RigidTransform(RollPitchYaw(0.2, 0.0, 0.5), [0.0, 0.0, 0.1])
    builder = DiagramBuilder()
    plant, hand = add_dlr_plant(builder, X_WP, with_ball=True)
    dut = SipcController.AddToBuilder(
        builder=builder, plant=plant, hand_instance=hand, hand=DLR
    )
    plant_context = plant.CreateDefaultContext()
    state = np.concatenate((plant.GetPositions(plant_context, hand), np.zeros(16)))
    X_WO, _ = dut.CalcVirtualObject(state)
    tips = kinematics.fingertip_positions(plant, plant_context, DLR, hand)
    np.testing.assert_allclose(X_WO.translation(), tips.mean(axis=0), atol=1e-12)
    assert dut.actuator_joint_names == DLR.actuated_joint_names

    wrong = RigidTransform([0.0, 0.0, 0.2])
    unfinished = MultibodyPlant(time_step=1e-3)
    for arguments, message in (
        (dict(plant=plant, X_WP=wrong), "X_WP must be the pose of the hand's palm"),
        (dict(plant=unfinished), "plant must be finalized"),
    ):
        with pytest.raises(ValueError, match=message):
            SipcController.AddToBuilder(
                builder=DiagramBuilder(), hand_instance=hand, hand=DLR, **arguments
            )


# ------------------------------------------------------------ validation


@pytest.mark.parametrize(
    "params, message",
    [
        (SipcParams(K_t=[300.0, -1.0, 300.0]), "K_t entries must be finite and > 0"),
        (SipcParams(K_r=[1.0, 1.0, 0.0]), "K_r entries must be finite and > 0"),
        (SipcParams(K_hc=[-300.0]), "K_hc entries must be finite and > 0"),
        (SipcParams(xi=0.0), "xi must be finite and > 0"),
        (SipcParams(xi=-0.7), "xi must be finite and > 0"),
        (SipcParams(K_hc=[300.0] * 3), "K_hc must have 1 or 4 entries"),
        (SipcParams(K_hc=[300.0] * 4), "K_hc must have 1 or 5 entries"),
    ],
)
def test_bad_params_raise_before_building(params, message):
    hand = DLR if "5 entries" not in message else models.hand_spec("schunk_s5fh")
    with pytest.raises(ValueError, match=message):
        SipcController(hand, params)


def test_actuation_cut_zeroes_one_finger_from_the_cut_time():
    dut = ActuationCut(hand=DLR, finger="ring", cut_time=0.25)
    context = dut.CreateDefaultContext()
    u = np.arange(1.0, 13.0)
    dut.GetInputPort("actuation_in").FixValue(context, u)
    for t in (0.0, 0.2499):
        context.SetTime(t)
        np.testing.assert_array_equal(dut.GetOutputPort("actuation").Eval(context), u)
    ring = [DLR.actuated_joint_names.index(f"ring_{j}") for j in ("abd", "prox", "med")]
    for t in (0.25, 3.0):
        context.SetTime(t)
        expected = u.copy()
        expected[ring] = 0.0
        np.testing.assert_array_equal(
            dut.GetOutputPort("actuation").Eval(context), expected
        )
    with pytest.raises(ValueError, match=r"finger must be one of \['thumb'"):
        ActuationCut(hand=DLR, finger="little", cut_time=1.0)
    with pytest.raises(ValueError, match="cut_time must be finite"):
        ActuationCut(hand=DLR, finger="ring", cut_time=np.inf)
