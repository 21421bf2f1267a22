"""S5FH low level and synergy CLIK (Ficuciello et al. §II, §IV): the math against hand
computations, the plant, brute force and finite differences; the systems in
closed loop with the SAP plant of the hand (free space and a cylinder grasp)."""

import dataclasses
import itertools

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    ExternallyAppliedSpatialForce,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from drake_synergy.grasp import grasp_matrix, quality_index
from drake_synergy.hands import kinematics, models
from drake_synergy.s5fh import grasp_quality, motor_model, synergy_clik
from drake_synergy.systems.s5fh_clik_config import S5fhClikConfig
from drake_synergy.systems.s5fh_motor_servo import (
    S5fhLinearMotorServo,
    S5fhMotorServo,
)
from drake_synergy.systems.s5fh_servo_config import S5fhServoConfig
from drake_synergy.systems.s5fh_synergy_clik import S5fhSynergyClik

SPEC = models.hand_spec("schunk_s5fh")
LOWER, UPPER = motor_model.motor_range(SPEC)
SAP = MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap")


@pytest.fixture(scope="module")
def calculator():
    return synergy_clik.S5fhKinematics(SPEC)


def _random_synergies(seed=1):
    """A random orthonormal S_s (9 x 3) and the middle of the motor range."""
    rng = np.random.default_rng(seed)
    return np.linalg.qr(rng.normal(size=(9, 3)))[0], 0.5 * (LOWER + UPPER)


def _tips(calculator, m):
    calculator.set_motors(m)
    return calculator.tips().reshape(-1).copy()


def _independent_positions(m):
    """The independent joints' angles (coupling_matrix order) at motors m."""
    q = SPEC.S_m @ m
    return np.array(
        [q[SPEC.joint_names.index(n)] for n in SPEC.independent_joint_names]
    )


# --- motor model -------------------------------------------------------------


def test_motor_positions_invert_the_coupling():
    m = LOWER + np.random.default_rng(0).random(9) * (UPPER - LOWER)
    np.testing.assert_allclose(
        motor_model.motor_positions_from_joints(SPEC.S_m @ m, SPEC), m, rtol=1e-14
    )
    # The leader joint limits are the motor box: q_leader = upper at m = upper.
    q = SPEC.S_m @ UPPER
    leaders = motor_model.leader_indices(SPEC)
    assert [SPEC.joint_names[i] for i in leaders] == list(SPEC.motor_joint_names)
    np.testing.assert_allclose(q[SPEC.joint_names.index("index_mcp")], 0.80)
    np.testing.assert_allclose(UPPER[0], 0.99 / 0.5)  # thumb opposition
    with pytest.raises(ValueError, match="q must have shape"):
        motor_model.motor_positions_from_joints(np.zeros(9), SPEC)


def test_motor_torques_are_the_duals_of_the_coupling():
    """tau_m = S_m^T tau with tau = B u the plant's generalized actuation force,
    and the power balance u . q̇ = tau_m . ṁ."""
    plant = MultibodyPlant(0.0)
    instance = models.add_hand(plant, "schunk_s5fh")
    plant.Finalize()
    B = plant.MakeActuationMatrix()
    actuator_joints = [
        plant.get_joint_actuator(i).joint().name()
        for i in plant.GetJointActuatorIndices(instance)
    ]
    velocity_index = [
        plant.GetJointByName(n).velocity_start() for n in SPEC.joint_names
    ]
    rng = np.random.default_rng(2)
    u = rng.normal(size=9)  # leader torques, motor order
    u_plant = np.zeros(9)
    for k, name in enumerate(SPEC.motor_joint_names):
        u_plant[actuator_joints.index(name)] = u[k]
    tau = (B @ u_plant)[velocity_index]  # joint order of S_m's rows
    tau_m = motor_model.motor_torques(u, SPEC)
    np.testing.assert_allclose(tau_m, SPEC.S_m.T @ tau, rtol=1e-14)
    m_dot = rng.normal(size=9)
    q_dot = SPEC.S_m @ m_dot
    np.testing.assert_allclose(tau @ q_dot, tau_m @ m_dot, rtol=1e-12)
    np.testing.assert_allclose(motor_model.leader_torques(tau_m, SPEC), u, rtol=1e-14)


def test_torque_constants_map_the_current_limits_to_the_effort_limits():
    k_t = motor_model.torque_constants(SPEC)
    # Thumb opposition: effort 1.0 N m, S_m = 0.5, c_max = 0.605 A.
    assert k_t[0] == pytest.approx(1.0 * 0.5 / 0.605)
    # Spread: index spread leader, effort 0.5 N m, S_m = 0.25, 0.5 A.
    assert k_t[8] == pytest.approx(0.5 * 0.25 / 0.5)
    tau_max = k_t * motor_model.S5FH_CURRENT_LIMITS
    u_max = motor_model.leader_torques(tau_max, SPEC)
    np.testing.assert_allclose(u_max, motor_model.leader_effort_limits(SPEC))
    np.testing.assert_allclose(
        motor_model.motor_currents(tau_max, k_t), motor_model.S5FH_CURRENT_LIMITS
    )
    with pytest.raises(ValueError, match="current_limits"):
        motor_model.torque_constants(SPEC, current_limits=np.zeros(9))


# --- CLIK math ---------------------------------------------------------------


def test_centroid_correction_by_hand():
    tips = np.array(
        [
            [0.0, 0.0, 0.0],
            [0.03, 0.0, 0.0],
            [0.0, 0.03, 0.0],
            [1.0, 1.0, 1.0],
            [0, 0, 0],
        ]
    )
    employed = np.array([True, True, True, False, False])
    dx = synergy_clik.centroid_correction(tips, employed, 0.002).reshape(5, 3)
    centroid = np.array([0.01, 0.01, 0.0])
    for f in range(3):
        d = centroid - tips[f]
        np.testing.assert_allclose(dx[f], 0.002 * d / np.linalg.norm(d), rtol=1e-14)
    np.testing.assert_array_equal(dx[3:], 0.0)
    # Thumb: from the origin towards (0.01, 0.01, 0): 0.002 / sqrt(2) each.
    np.testing.assert_allclose(dx[0], [0.002 / np.sqrt(2), 0.002 / np.sqrt(2), 0.0])
    # A single employed finger sits on its own centroid: no direction.
    single = synergy_clik.centroid_correction(
        tips, [True, False, False, False, False], 1.0
    )
    np.testing.assert_array_equal(single, 0.0)
    with pytest.raises(ValueError, match="tips must have shape"):
        synergy_clik.centroid_correction(np.zeros((5, 2)), employed, 0.002)


def test_quality_correction_is_a_descent_step_of_length_beta():
    rng = np.random.default_rng(3)
    J = rng.normal(size=(15, 3))
    gradient = rng.normal(size=3)
    for alpha_q in (-0.004, 0.004):
        dx_q = synergy_clik.quality_correction(J, gradient, alpha_q)
        assert np.linalg.norm(dx_q) == pytest.approx(0.004)
        assert dx_q @ (J @ gradient) < 0
        # It moves sigma downhill: (J^T dx_q) . grad < 0.
        assert (J.T @ dx_q) @ gradient < 0
    np.testing.assert_array_equal(
        synergy_clik.quality_correction(J, np.zeros(3), -1), 0.0
    )


def test_quality_correction_decreases_the_quality_index(calculator):
    """A small sigma step J_hms^T dx_q (the CLIK's response to dx_q) lowers
    V* of the synergy posture."""
    S_s, _ = _random_synergies()
    m_bar = np.array([1.3, 2.4, 0.7, 2.2, 0.8, 2.1, 0.0, 0.0, 0.0])
    arguments = dict(
        kinematics=calculator,
        S_s=S_s,
        motor_mean=m_bar,
        employed=[True, True, True, False, False],
    )
    sigma = np.zeros(3)
    gradient, center = grasp_quality.quality_gradient(sigma, 1e-3, **arguments)
    calculator.set_motors(S_s @ sigma + m_bar)
    J_hms = calculator.motor_jacobian() @ S_s
    dx_q = synergy_clik.quality_correction(J_hms, gradient, -0.005)
    step = 0.5 * J_hms.T @ dx_q  # k T = 0.5 (m/rad)^-2
    moved = grasp_quality.synergy_quality(sigma + step, **arguments)
    assert center.feasible
    assert moved.v_star < center.v_star


def test_clik_sigma_rate_and_the_stability_bound():
    """sigma_dot = k J^T (x_r - x), and on a linear map x = J sigma the
    discrete CLIK converges for every k below 1 / (T |J|^2) (the bound is
    half the true limit 2 / (T |J|^2))."""
    rng = np.random.default_rng(4)
    J = 0.05 * rng.normal(size=(15, 3))
    x_r = rng.normal(size=15) * 0.01
    x = rng.normal(size=15) * 0.01
    np.testing.assert_allclose(
        synergy_clik.clik_sigma_rate(J, 7.0, x_r, x), 7.0 * J.T @ (x_r - x), rtol=1e-14
    )
    T = 1e-3
    delta = np.linalg.norm(J, 2)
    k_max = synergy_clik.stability_bound(delta, T)
    assert k_max == pytest.approx(1.0 / (T * delta**2))
    target = J @ rng.normal(size=3)

    def final_error(k):
        sigma = np.zeros(3)
        for _ in range(3000):
            sigma = sigma + T * synergy_clik.clik_sigma_rate(J, k, target, J @ sigma)
        return np.linalg.norm(J @ sigma - target)

    assert final_error(0.999 * k_max) < 1e-9
    assert final_error(2.05 * k_max) > 1.0  # beyond 2 / (T delta^2): diverges
    assert synergy_clik.check_clik_gain(0.5 * k_max, T, delta) == pytest.approx(k_max)
    for k in (k_max, 2 * k_max, 0.0, -1.0):
        with pytest.raises(
            ValueError, match=r"k must satisfy 0 < k < 1 / \(T delta\^2\)"
        ):
            synergy_clik.check_clik_gain(k, T, delta)


def test_jacobian_norm_bound_dominates_brute_force(calculator):
    S_s, _ = _random_synergies()
    delta = synergy_clik.synergy_jacobian_norm_bound(calculator, S_s)
    samples = synergy_clik.motor_box_samples(LOWER, UPPER, 256)
    assert samples.shape == (2**9 + 1 + 256, 9)
    corners = {
        tuple(LOWER + np.array(bits) * (UPPER - LOWER))
        for bits in itertools.product((0, 1), repeat=9)
    }
    assert {tuple(r) for r in samples[:512]} == corners
    rng = np.random.default_rng(5)
    norms = []
    for m in LOWER + rng.random((400, 9)) * (UPPER - LOWER):
        calculator.set_motors(m)
        norms.append(np.linalg.norm(calculator.motor_jacobian() @ S_s, 2))
    assert max(norms) <= delta
    # Sampling alone only bounds from below: delta / 1.1 is a sampled value.
    assert delta / synergy_clik.DEFAULT_SAFETY_FACTOR >= 0.95 * max(norms)


# --- grasp quality model -----------------------------------------------------


def _reference_quality(calculator, sigma, S_s, m_bar, employed, model):
    """V* built step by step from drake_synergy.grasp.analysis (the general solves)."""
    calculator.set_motors(S_s @ sigma + m_bar)
    points = calculator.tips()[employed]
    J = calculator.joint_jacobian()[np.repeat(employed, 3)]
    center = points.mean(axis=0)
    G = grasp_matrix.grasp_matrix(points, center)
    P = grasp_matrix.synergy_internal_forces(
        G, J, SPEC.S_m @ S_s, model.contact_stiffness, model.joint_stiffness, 3.0
    )
    E = grasp_matrix.internal_force_basis(P)
    normals = grasp_matrix.default_normals(points, center)
    return (
        quality_index.force_closure_quality(G, E, normals, model.wrench()).v_star,
        G,
        J,
    )


def test_synergy_quality_equals_the_general_soft_synergy_model(calculator):
    S_s, _ = _random_synergies()
    m_bar = np.array([1.3, 2.4, 0.7, 2.2, 0.8, 2.1, 0.0, 0.0, 0.0])
    employed = np.array([True, True, True, False, False])
    model = grasp_quality.GraspQualityModel(object_weight=(0.0, 0.0, 0.5))
    sigma = np.array([0.05, -0.02, 0.01])
    expected, G, J = _reference_quality(calculator, sigma, S_s, m_bar, employed, model)
    arguments = dict(kinematics=calculator, S_s=S_s, motor_mean=m_bar)
    result = grasp_quality.synergy_quality(
        sigma, employed=employed, model=model, **arguments
    )
    assert result.v_star == pytest.approx(expected, rel=1e-9)
    # The basis spans range(P) for any synergy stiffness K_z.
    E = grasp_quality.synergy_internal_force_basis(
        G, J, SPEC.S_m @ S_s, model.contact_stiffness, model.joint_stiffness
    )
    for K_z in (0.3, 30.0):
        P = grasp_matrix.synergy_internal_forces(G, J, SPEC.S_m @ S_s, 3e3, 3.0, K_z)
        E_ref = grasp_matrix.internal_force_basis(P)
        assert E.shape == E_ref.shape
        np.testing.assert_allclose(np.linalg.svd(E.T @ E_ref)[1], 1.0, atol=1e-9)
    with pytest.raises(ValueError, match="at least two fingers"):
        grasp_quality.synergy_quality(
            sigma, employed=[True, False, False, False, False], **arguments
        )


def test_quality_gradient_matches_fully_solved_central_differences(calculator):
    S_s, m_bar = _random_synergies()
    arguments = dict(
        kinematics=calculator, S_s=S_s, motor_mean=m_bar, employed=np.ones(5, bool)
    )
    sigma = np.array([0.1, 0.0, -0.1])
    gradient, center = grasp_quality.quality_gradient(sigma, 1e-3, **arguments)
    h = 1e-4
    solved = np.array(
        [
            (
                grasp_quality.synergy_quality(sigma + h * e, **arguments).v_star
                - grasp_quality.synergy_quality(sigma - h * e, **arguments).v_star
            )
            / (2 * h)
            for e in np.eye(3)
        ]
    )
    np.testing.assert_allclose(gradient, solved, rtol=1e-4)
    assert center.v_star == pytest.approx(
        grasp_quality.synergy_quality(sigma, **arguments).v_star, rel=1e-9
    )


# --- S5fhMotorServo -------------------------------------------------------------


@pytest.mark.parametrize("servo_class", [S5fhMotorServo, S5fhLinearMotorServo])
def test_servo_law_saturation_and_actuation_order(servo_class):
    # A permuted actuation order: every motor must land at its leader's entry.
    order = tuple(reversed(SPEC.actuated_joint_names))
    dut = servo_class(S5fhServoConfig(kp=[2.0], kd=[0.01]), actuation_joint_names=order)
    context = dut.CreateDefaultContext()
    m = 0.3 * UPPER
    m_dot = np.linspace(-1, 1, 9)
    m_d = m + np.array([0.01, -0.02, 0.03, 0.0, 0.05, -0.04, 0.02, 1.0, -1.0])
    dut.GetInputPort("hand_state").FixValue(
        context, np.concatenate([SPEC.S_m @ m, SPEC.S_m @ m_dot])
    )
    dut.GetInputPort("motor_references").FixValue(context, m_d)
    np.testing.assert_allclose(dut.GetOutputPort("motor_positions").Eval(context), m)
    np.testing.assert_allclose(
        dut.GetOutputPort("motor_velocities").Eval(context), m_dot, atol=1e-15
    )
    tau_limit = dut.torque_limits
    tau_m = np.clip(2.0 * (m_d - m) - 0.01 * m_dot, -tau_limit, tau_limit)
    assert np.abs(tau_m[7]) == tau_limit[7] and np.abs(tau_m[8]) == tau_limit[8]
    currents = dut.GetOutputPort("motor_currents").Eval(context)
    np.testing.assert_allclose(currents, tau_m / dut.torque_constants, rtol=1e-12)
    u = dut.GetOutputPort("actuation").Eval(context)
    for k, leader in enumerate(SPEC.motor_joint_names):
        assert u[order.index(leader)] == pytest.approx(
            tau_m[k] / SPEC.S_m[SPEC.joint_names.index(leader), k], rel=1e-12
        )
    with pytest.raises(ValueError, match="actuation_joint_names"):
        servo_class(actuation_joint_names=SPEC.joint_names[:9])


def test_linear_servo_matches_the_python_servo_and_has_no_integral():
    rng = np.random.default_rng(3)
    python, linear = S5fhMotorServo(), S5fhLinearMotorServo()
    contexts = [dut.CreateDefaultContext() for dut in (python, linear)]
    names = ("actuation", "motor_positions", "motor_velocities", "motor_currents")
    for _ in range(20):
        x = np.concatenate([SPEC.S_m @ rng.uniform(0, UPPER), rng.normal(size=20)])
        m_d = rng.uniform(-0.5, 1.5, 9) * UPPER  # some beyond the limits
        outputs = []
        for dut, context in zip((python, linear), contexts, strict=True):
            dut.GetInputPort("hand_state").FixValue(context, x)
            dut.GetInputPort("motor_references").FixValue(context, m_d)
            outputs.append([dut.GetOutputPort(n).Eval(context) for n in names])
        for a, b in zip(*outputs, strict=True):
            np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="no integral term"):
        S5fhLinearMotorServo(S5fhServoConfig(ki=[1.0]))


def test_servo_config_loads_from_yaml_one_value_or_one_per_motor():
    from pydrake.common.yaml import yaml_load_typed

    default = S5fhMotorServo()
    default_kp, default_kd = motor_model.default_servo_gains(SPEC)
    np.testing.assert_array_equal(default.kp, np.asarray(default_kp) * np.ones(9))
    np.testing.assert_array_equal(default.kd, np.asarray(default_kd) * np.ones(9))
    config = yaml_load_typed(
        schema=S5fhServoConfig,
        data="kp: [0.5]\ncurrent_limits: [1, 2, 3, 4, 5, 6, 7, 8, 9]\n",
    )
    dut = S5fhLinearMotorServo(config)
    np.testing.assert_array_equal(dut.kp, np.full(9, 0.5))
    np.testing.assert_array_equal(dut.kd, default.kd)  # empty: the default
    np.testing.assert_allclose(
        dut.torque_limits, dut.torque_constants * np.arange(1.0, 10.0), rtol=1e-15
    )
    # The servo keeps a copy: the caller's config changes no built system.
    config.kp = [9.0]
    assert dut.config.kp == [0.5]
    with pytest.raises(ValueError, match=r"kp must be a scalar or shape \(9,\)"):
        S5fhMotorServo(S5fhServoConfig(kp=[1.0, 2.0]))
    with pytest.raises(ValueError, match="current_limits must be .* > 0"):
        S5fhMotorServo(S5fhServoConfig(current_limits=[0.0]))
    with pytest.raises(ValueError, match="integral_period must be > 0 s, got 0.0"):
        S5fhMotorServo(S5fhServoConfig(ki=[1.0], integral_period=0.0))
    with pytest.raises(TypeError, match="config must be an S5fhServoConfig"):
        S5fhMotorServo({"kp": [1.0]})


def test_servo_integral_term_with_conditional_integration():
    dut = S5fhMotorServo(
        S5fhServoConfig(kp=[1.0], kd=[0.0], ki=[20.0], integral_period=2e-3)
    )
    context = dut.CreateDefaultContext()
    m = 0.3 * UPPER
    error = np.full(9, 0.01)
    error[3] = 5.0  # saturates the index distal motor
    dut.GetInputPort("hand_state").FixValue(
        context, np.concatenate([SPEC.S_m @ m, np.zeros(20)])
    )
    dut.GetInputPort("motor_references").FixValue(context, m + error)
    context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))
    integral = context.get_discrete_state_vector().get_value()
    expected = 2e-3 * error
    expected[3] = 0.0
    np.testing.assert_allclose(integral, expected, rtol=1e-12)
    tau_m = np.minimum(error + 20.0 * integral, dut.torque_limits)
    np.testing.assert_allclose(
        dut.GetOutputPort("motor_currents").Eval(context),
        tau_m / dut.torque_constants,
        rtol=1e-12,
    )


def _hand_diagram(gravity=True):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(SAP, builder)
    instance = models.add_hand(plant, "schunk_s5fh")
    if not gravity:
        plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    plant.Finalize()
    return builder, plant, instance


def _simulate_motors(builder, plant, instance, servo, m0, period, duration):
    """Builds the diagram, starts the hand at motor positions m0 and
    simulates it for ``duration`` (s); returns the simulator and the log of
    the servo's motor positions (a sample every ``period``)."""
    log = LogVectorOutput(servo.GetOutputPort("motor_positions"), builder, period)
    simulator = Simulator(builder.Build())
    plant_context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    kinematics.set_hand_positions(
        plant, plant_context, SPEC, instance, _independent_positions(m0)
    )
    simulator.AdvanceTo(duration)
    return simulator, log.FindLog(simulator.get_context())


def test_servo_tracks_a_step_without_overshoot():
    builder, plant, instance = _hand_diagram(gravity=False)
    servo = S5fhMotorServo.AddToBuilder(builder=builder, plant=plant, instance=instance)
    m0, m1 = 0.3 * UPPER, 0.6 * UPPER
    source = builder.AddSystem(ConstantVectorSource(m1))
    builder.Connect(source.get_output_port(), servo.GetInputPort("motor_references"))
    _, data = _simulate_motors(builder, plant, instance, servo, m0, 1e-3, 0.3)
    progress = (data.data() - m0[:, None]) / (m1 - m0)[:, None]
    after = data.sample_times() >= 0.2
    assert np.all(np.abs(progress[:, after] - 1.0) < 0.02)
    assert progress.max() < 1.03


# --- S5fhSynergyClik ------------------------------------------------------------


def _config(**kwargs):
    """An S5fhClikConfig without the corrections (alpha_c = alpha_q = 0),
    with the fields in ``kwargs``."""
    return S5fhClikConfig(**{"alpha_c": 0.0, "alpha_q": 0.0, **kwargs})


def _split(kwargs):
    """(config, the constructor's other keywords) of S5fhSynergyClik keywords
    given flat."""
    names = {f.name for f in dataclasses.fields(S5fhClikConfig)}
    fields = {key: kwargs.pop(key) for key in list(kwargs) if key in names}
    return _config(**fields), kwargs


def _clik(calculator, **kwargs):
    S_s, m_bar = _random_synergies()
    arguments = dict(
        synergies_S_s=S_s,
        motor_mean=m_bar,
        x_d=_tips(calculator, m_bar),
        k=1000.0,
        sigma0=np.zeros(3),
    )
    arguments.update(kwargs)
    config, arguments = _split(arguments)
    return S5fhSynergyClik(config, **arguments), S_s, m_bar


def _step(dut, context):
    context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))


def test_clik_config_loads_from_yaml_and_names_a_field_out_of_range(calculator):
    from pydrake.common.yaml import yaml_load_typed

    config = yaml_load_typed(
        schema=S5fhClikConfig,
        data="k: 2000.0\nquality_contacts: pads\nset_point_feedback: true\n",
    )
    assert (config.k, config.quality_contacts, config.set_point_feedback) == (
        2000.0,
        "pads",
        True,
    )
    assert config.alpha_c == S5fhClikConfig().alpha_c
    assert S5fhClikConfig().jacobian_safety_factor == synergy_clik.DEFAULT_SAFETY_FACTOR
    for field, value, allowed in (
        ("alpha_c", -0.1, ">= 0"),
        ("alpha_q", float("nan"), "a finite number"),
        ("period", 0.0, "a sample time > 0"),
        ("threshold_fraction", 1.5, r"in \(0, 1\]"),
        ("gradient_step", 0.0, "> 0"),
        ("jacobian_safety_factor", 0.5, ">= 1"),
        ("quality_contacts", "palm", "one of"),
    ):
        with pytest.raises(ValueError, match=rf"^{field} must be {allowed}"):
            _clik(calculator, **{field: value})
    # The system keeps a copy: changing the caller's config changes nothing.
    config = _config(k=1000.0)
    built = S5fhSynergyClik(
        config, synergies_S_s=np.eye(9)[:, :3], motor_mean=np.zeros(9),
        x_d=np.zeros(15),
    )  # fmt: skip
    config.k = 1e9
    assert built.config.k == 1000.0
    with pytest.raises(TypeError, match="S5fhClikConfig"):
        S5fhSynergyClik(
            {"k": 1000.0}, synergies_S_s=np.eye(9)[:, :3], motor_mean=np.zeros(9),
            x_d=np.zeros(15),
        )  # fmt: skip


def test_clik_gain_outside_the_bound_is_rejected(calculator):
    dut, S_s, _ = _clik(calculator, period=2e-3)
    delta = synergy_clik.synergy_jacobian_norm_bound(calculator, S_s)
    assert dut.jacobian_norm_bound == pytest.approx(delta)
    assert dut.gain_bound == pytest.approx(1.0 / (2e-3 * delta**2))
    for k in (1.01 * dut.gain_bound, 0.0):
        with pytest.raises(ValueError, match=r"k must satisfy .* T = 0\.002 s .*delta"):
            _clik(calculator, period=2e-3, k=k)
    with pytest.raises(ValueError, match="quality_period"):
        _clik(calculator, quality_period=3e-3)


def test_clik_update_against_an_independent_jacobian(calculator):
    """One update: sigma + T k J_hms^T (x_d + dx_c - x), with J_hms from the
    kinematics module's Jacobian on a separate plant."""
    S_s, m_bar = _random_synergies()
    x_d = _tips(calculator, m_bar + 0.2 * S_s[:, 0])
    employed = np.array([True, True, True, True, False])
    dut, _, _ = _clik(
        calculator, x_d=x_d, alpha_c=0.003, employed=employed, period=2e-3
    )
    context = dut.CreateDefaultContext()
    m = m_bar + 0.1 * S_s[:, 1]
    dut.GetInputPort("motor_positions").FixValue(context, m)
    currents = np.linspace(-0.1, 0.1, 9)
    dut.GetInputPort("motor_currents").FixValue(context, currents)
    _step(dut, context)

    plant = MultibodyPlant(0.0)
    instance = models.add_hand(plant, "schunk_s5fh")
    plant.Finalize()
    plant_context = plant.CreateDefaultContext()
    kinematics.set_hand_positions(
        plant, plant_context, SPEC, instance, _independent_positions(m)
    )
    x = kinematics.fingertip_positions(plant, plant_context, SPEC, instance)
    J_h = kinematics.fingertip_jacobian(plant, plant_context, SPEC, instance)
    J_hms = J_h @ SPEC.S_m @ S_s
    centroid = x[employed].mean(axis=0)
    dx_c = np.zeros((5, 3))
    for f in np.flatnonzero(employed):
        dx_c[f] = 0.003 * (centroid - x[f]) / np.linalg.norm(centroid - x[f])
    x_r = x_d + dx_c.reshape(-1)
    sigma = 2e-3 * 1000.0 * J_hms.T @ (x_r - x.reshape(-1))
    np.testing.assert_allclose(
        dut.GetOutputPort("fingertip_reference").Eval(context), x_r, atol=1e-12
    )
    np.testing.assert_allclose(
        dut.GetOutputPort("sigma").Eval(context), sigma, rtol=1e-9
    )
    m_d = np.clip(S_s @ sigma + m_bar, LOWER, UPPER)
    np.testing.assert_allclose(
        dut.GetOutputPort("motor_references").Eval(context), m_d, rtol=1e-12
    )
    np.testing.assert_allclose(
        dut.GetOutputPort("force_synergies").Eval(context),
        S_s.T @ (motor_model.torque_constants(SPEC) * currents),
        rtol=1e-12,
    )
    assert np.isnan(dut.GetOutputPort("quality").Eval(context)[0])


def test_default_sigma0_is_the_least_squares_home_posture(calculator):
    S_s, m_bar = _random_synergies()
    dut, _, _ = _clik(calculator, sigma0=None)
    sigma0 = dut.GetOutputPort("sigma").Eval(dut.CreateDefaultContext())
    np.testing.assert_allclose(sigma0, np.linalg.pinv(S_s) @ -m_bar, rtol=1e-10)


def test_current_freeze_latches_one_motor(calculator):
    S_s, m_bar = _random_synergies()
    x_d = _tips(calculator, m_bar + 0.3 * S_s[:, 0] - 0.2 * S_s[:, 2])
    dut, _, _ = _clik(calculator, x_d=x_d, k=5000.0)
    context = dut.CreateDefaultContext()
    dut.GetInputPort("motor_positions").FixValue(context, m_bar)
    thresholds = 0.5 * motor_model.S5FH_CURRENT_LIMITS
    currents = 0.1 * thresholds
    currents[4] = -1.2 * thresholds[4]
    current_value = dut.GetInputPort("motor_currents").FixValue(context, currents)
    references = dut.GetOutputPort("motor_references")
    latched = references.Eval(context)[4]
    history = [references.Eval(context).copy()]
    for i in range(6):
        if i == 2:  # the current drops below the threshold: still frozen
            current_value.GetMutableData().set_value(0.1 * thresholds)
        _step(dut, context)
        history.append(references.Eval(context).copy())
    history = np.array(history)
    np.testing.assert_array_equal(
        dut.GetOutputPort("frozen").Eval(context), np.eye(9)[4]
    )
    np.testing.assert_array_equal(history[:, 4], latched)
    others = np.delete(history, 4, axis=1)
    assert np.all(np.abs(np.diff(others, axis=0)).max(axis=1) > 1e-6)
    # Every motor over its threshold: no reference moves, and sigma is held.
    current_value.GetMutableData().set_value(2.0 * thresholds)
    _step(dut, context)
    sigma = dut.GetOutputPort("sigma").Eval(context).copy()
    frozen_references = references.Eval(context).copy()
    _step(dut, context)
    np.testing.assert_array_equal(dut.GetOutputPort("sigma").Eval(context), sigma)
    np.testing.assert_array_equal(references.Eval(context), frozen_references)


def test_quality_refresh_spreads_the_central_differences(calculator):
    """After 2 n_s + 1 ticks the gradient and V equal quality_gradient at the
    sigma of the refresh's first tick; dx_q then follows eq. (8)."""
    S_s, m_bar = _random_synergies()
    dut, _, _ = _clik(calculator, alpha_q=-0.004, quality_period=10e-3)
    context = dut.CreateDefaultContext()
    dut.GetInputPort("motor_positions").FixValue(context, m_bar)
    dut.GetInputPort("motor_currents").FixValue(context, np.zeros(9))
    arguments = dict(
        kinematics=calculator, S_s=S_s, motor_mean=m_bar, employed=np.ones(5, bool)
    )
    gradient, center = grasp_quality.quality_gradient(np.zeros(3), 1e-3, **arguments)
    x_d = _tips(calculator, m_bar)
    reference = dut.GetOutputPort("fingertip_reference")
    for _ in range(6):
        _step(dut, context)
    # Measured tips at x_d and no gradient yet: the reference is x_d.
    np.testing.assert_allclose(reference.Eval(context), x_d, atol=1e-15)
    assert np.isnan(dut.GetOutputPort("quality").Eval(context)[0])
    _step(dut, context)  # the refresh's last evaluation: dx_q from now on
    assert dut.GetOutputPort("quality").Eval(context)[0] == pytest.approx(
        center.v_star, rel=1e-9
    )
    calculator.set_motors(m_bar)
    J_hms = calculator.motor_jacobian() @ S_s
    dx_q = synergy_clik.quality_correction(J_hms, gradient, 0.004)
    np.testing.assert_allclose(reference.Eval(context) - x_d, dx_q, rtol=1e-6)


def _clik_closed_loop(builder, plant, instance, S_s, m_bar, x_d, **clik_arguments):
    """A servo on the hand and a CLIK towards the tips x_d in the synergy
    subspace (S_s, m_bar); ``clik_arguments``: config fields and the other
    constructor keywords."""
    servo = S5fhMotorServo.AddToBuilder(builder=builder, plant=plant, instance=instance)
    config, arguments = _split(dict(clik_arguments))
    clik = S5fhSynergyClik.AddToBuilder(
        builder=builder,
        servo=servo,
        config=config,
        synergies_S_s=S_s,
        motor_mean=m_bar,
        x_d=x_d,
        **arguments,
    )
    return servo, clik


def test_clik_converges_in_free_space(calculator):
    S_s, m_bar = _random_synergies()
    sigma_star = np.array([-0.17, 0.09, 0.09])
    sigma0 = np.array([-0.6, 0.5, -0.3])
    m_star, m0 = S_s @ sigma_star + m_bar, S_s @ sigma0 + m_bar
    assert np.all((m_star > LOWER) & (m_star < UPPER) & (m0 > LOWER) & (m0 < UPPER))
    x_d = _tips(calculator, m_star)
    builder, plant, instance = _hand_diagram(gravity=True)
    servo, clik = _clik_closed_loop(
        builder, plant, instance, S_s, m_bar, x_d, k=1e4, sigma0=sigma0
    )
    assert 1e4 < clik.gain_bound
    simulator, log = _simulate_motors(builder, plant, instance, servo, m0, 0.05, 1.0)
    m = log.data()

    def rms(m):
        return np.sqrt(
            np.mean(np.sum((_tips(calculator, m) - x_d).reshape(5, 3) ** 2, 1))
        )

    assert rms(m[:, 0]) > 0.01
    assert rms(m[:, -1]) < 0.002
    clik_context = clik.GetMyContextFromRoot(simulator.get_context())
    assert not clik.GetOutputPort("frozen").Eval(clik_context).any()


class _Stand(LeafSystem):
    """An object support: cancels the object's gravity and holds its initial
    position with a soft spring-damper, until it is removed at t_release."""

    def __init__(self, body, mass, p_WO, t_release, stiffness=300.0):
        super().__init__()
        self._body_index = body.index()
        self._weight = mass * 9.81
        self._p_WO = p_WO
        self._t_release = t_release
        self._stiffness = stiffness
        self._damping = 2.0 * np.sqrt(stiffness * mass)
        self._state = self.DeclareVectorInputPort("object_state", 13)
        self.DeclareAbstractOutputPort(
            "forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc,
        )

    def _calc(self, context, output):
        force = ExternallyAppliedSpatialForce()
        force.body_index = self._body_index
        force.p_BoBq_B = np.zeros(3)
        if context.get_time() < self._t_release:
            x = self._state.Eval(context)  # [quaternion, p_WO, w_WO, v_WO]
            f = np.array([0.0, 0.0, self._weight])
            f += self._stiffness * (self._p_WO - x[4:7]) - self._damping * x[10:13]
            force.F_Bq_W = SpatialForce(-0.01 * x[7:10], f)
        else:
            force.F_Bq_W = SpatialForce(np.zeros(3), np.zeros(3))
        output.set_value([force])


def test_clik_grasps_and_holds_a_cylinder(calculator):
    """Palm facing down, a cylinder (scaled to the hand) across the fingers
    on a stand; the CLIK closes thumb, index and middle towards fingertips
    that would pass through it. Currents freeze the references, and the
    cylinder stays in the hand when the stand is removed."""
    # Synergies: index + middle flexion, thumb opposition + flexion, spread.
    S_s = np.zeros((9, 3))
    S_s[2:6, 0] = UPPER[2:6]
    S_s[0, 1], S_s[1, 1], S_s[8, 2] = 0.7 * UPPER[0], UPPER[1], 1.0
    S_s /= np.linalg.norm(S_s, axis=0)
    m_bar = np.zeros(9)  # home m = 0 is sigma = 0
    closed = np.zeros(9)
    closed[:6] = [0.7 * UPPER[0], UPPER[1], *UPPER[2:6]]
    x_d = _tips(calculator, closed)

    X_WP = RigidTransform(RotationMatrix.MakeYRotation(np.pi), [0.0, 0.0, 0.3])
    X_PO = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [0, 0.125, 0.036])
    X_WO = X_WP @ X_PO
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(SAP, builder)
    instance = models.add_hand(plant, "schunk_s5fh", X_WP)
    cylinder = models.add_object(plant, "cylinder", X_WO, scale=0.6)
    plant.Finalize()
    body = plant.GetBodyByName("cylinder")
    stand = builder.AddSystem(
        _Stand(body, body.default_mass(), X_WO.translation(), t_release=1.5)
    )
    builder.Connect(plant.get_state_output_port(cylinder), stand.get_input_port())
    builder.Connect(
        stand.get_output_port(), plant.get_applied_spatial_force_input_port()
    )
    weight_P = X_WP.rotation().inverse() @ np.array([0, 0, -9.81 * body.default_mass()])
    servo, clik = _clik_closed_loop(
        builder,
        plant,
        instance,
        S_s,
        m_bar,
        x_d,
        employed=[True, True, True, False, False],
        k=3000.0,
        alpha_c=0.01,
        alpha_q=-0.005,
        object_weight=weight_P,
    )
    period = 1e-3
    references = LogVectorOutput(
        clik.GetOutputPort("motor_references"), builder, period
    )
    frozen = LogVectorOutput(clik.GetOutputPort("frozen"), builder, period)
    currents = LogVectorOutput(servo.GetOutputPort("motor_currents"), builder, period)
    quality = LogVectorOutput(clik.GetOutputPort("quality"), builder, period)
    pose = LogVectorOutput(plant.get_state_output_port(cylinder), builder, period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(2.0)
    context = simulator.get_context()
    t = references.FindLog(context).sample_times()
    m_d = references.FindLog(context).data()
    mask = frozen.FindLog(context).data()
    c = currents.FindLog(context).data()
    p_WO = pose.FindLog(context).data()[4:7]

    frozen_motors = np.flatnonzero(mask[:, -1])
    # Thumb flexion and the index and middle distal flexions freeze on the
    # cylinder. With the freeze-aware J_hms a frozen motor's error no longer
    # drives sigma, so the proximal flexions and the thumb opposition close
    # on what is left of the error and stay below their thresholds.
    assert {1, 3, 5}.issubset(frozen_motors)
    thresholds = 0.5 * motor_model.S5FH_CURRENT_LIMITS
    for k in frozen_motors:
        first = np.argmax(mask[k] > 0)
        # The freeze follows a current over the threshold (within a tick or
        # two of the log), and the reference stops moving from then on.
        assert np.any(np.abs(c[k, max(first - 2, 0) : first + 1]) > thresholds[k])
        assert np.ptp(m_d[k, first:]) == 0.0
        assert t[first] < 1.5
    assert np.isfinite(quality.FindLog(context).data()[0, -1])
    # Held: after the stand is removed the cylinder moves less than 1 cm.
    release = np.searchsorted(t, 1.5)
    assert np.linalg.norm(p_WO[:, -1] - p_WO[:, release]) < 0.01
    assert np.abs(p_WO[:, release:] - p_WO[:, [release]]).max() < 0.01
