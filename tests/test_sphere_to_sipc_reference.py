"""SphereToSipcReference: integration of the scaled sphere twist into the
s-IPC references, against closed forms."""

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

from drake_synergy.hands import kinematics, models
from drake_synergy.object_mapping import sipc_frame
from drake_synergy.object_mapping import virtual_sphere as mapping
from drake_synergy.systems.sphere_to_sipc_reference import (
    SphereToSipcReference,
    quaternion_step,
)


def test_quaternion_step_integrates_constant_rates_exactly():
    omega = np.array([0.3, -0.7, 1.1])
    q = RotationMatrix(RollPitchYaw(0.2, 0.4, -0.1)).ToQuaternion().wxyz()
    R0 = RotationMatrix(RollPitchYaw(0.2, 0.4, -0.1)).matrix()
    for _ in range(1000):
        q = quaternion_step(q, omega, 1e-3)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)
    angle = np.linalg.norm(omega) * 1.0
    expected = AngleAxis(angle, omega / np.linalg.norm(omega)).rotation() @ R0
    from pydrake.common.eigen_geometry import Quaternion

    np.testing.assert_allclose(
        RotationMatrix(Quaternion(q)).matrix(), expected, atol=1e-12
    )


def _dlr_state(X_WP, q_ind):
    spec = models.hand_spec("dlr_hand_ii")
    plant = MultibodyPlant(0.0)
    instance = models.add_hand(plant, "dlr_hand_ii", X_WP)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    kinematics.set_hand_positions(plant, context, spec, instance, q_ind)
    tips = kinematics.fingertip_positions(plant, context, spec, instance)
    return spec, plant.GetPositionsAndVelocities(context), tips


def test_references_start_at_the_robot_frame_and_follow_the_twist():
    X_WP = RigidTransform(RollPitchYaw(0.3, -0.2, 0.5), [0.1, 0.0, 0.2])
    D = np.pi / 180
    spec, state, tips = _dlr_state(X_WP, np.array([0, 10 * D, 30 * D] * 4))
    R_rh = RotationMatrix.MakeZRotation(0.4)
    dut = SphereToSipcReference(
        hand=spec, X_WP=X_WP, alpha=0.2, preload=0.01, period=1e-3, R_robot_human=R_rh
    )
    context = dut.CreateDefaultContext()
    r_h = 0.06
    twist = np.array([0.02, -0.01, 0.03, 0.2, 0.1, -0.3, -0.5])
    dut.GetInputPort("sphere").FixValue(context, [0.0, 0.05, -0.04, r_h])
    dut.GetInputPort("sphere_twist").FixValue(context, twist)
    dut.GetInputPort("hand_state").FixValue(context, state)
    simulator = Simulator(dut, context)
    simulator.Initialize()
    # t0: the robot's own virtual object frame (eqs. (6)-(7)) and distances.
    frame = sipc_frame.object_frame(tips)
    X0 = dut.GetOutputPort("X_WO_desired").Eval(context)
    np.testing.assert_allclose(X0.translation(), frame.x, atol=1e-14)
    np.testing.assert_allclose(X0.rotation().matrix(), frame.R, atol=1e-14)
    l_off = np.linalg.norm(tips - frame.x, axis=1)
    np.testing.assert_allclose(
        dut.GetOutputPort("rest_lengths").Eval(context), l_off - 0.01, atol=1e-14
    )
    _, r_r = mapping.minimum_enclosing_sphere(tips)
    k = r_r / r_h
    assert dut.scale(context) == pytest.approx(k, rel=1e-12)
    # After 0.5 s of a constant twist: the closed forms.
    simulator.AdvanceTo(0.5)
    t = 0.5  # 500 updates: t = 0, 1 ms, ..., 499 ms
    R_WH = X_WP.rotation().matrix() @ R_rh.matrix()
    X = dut.GetOutputPort("X_WO_desired").Eval(context)
    np.testing.assert_allclose(
        X.translation(), frame.x + t * k * R_WH @ twist[:3], atol=1e-12
    )
    omega_W = R_WH @ twist[3:6]
    R_expected = (
        AngleAxis(
            np.linalg.norm(omega_W) * t, omega_W / np.linalg.norm(omega_W)
        ).rotation()
        @ frame.R
    )
    np.testing.assert_allclose(X.rotation().matrix(), R_expected, atol=1e-10)
    np.testing.assert_allclose(
        dut.GetOutputPort("rest_lengths").Eval(context),
        l_off - 0.01 + t * 0.2 * twist[6] * l_off,
        atol=1e-12,
    )
    # What was mapped so far: the integrals of o_h dot and r_h dot / r_h, k.
    np.testing.assert_allclose(
        dut.GetOutputPort("sphere_integrals").Eval(context),
        np.concatenate([t * twist[:3], [t * twist[6], k]]),
        atol=1e-12,
    )


def test_a_preload_per_finger():
    spec, state, tips = _dlr_state(RigidTransform(), np.full(12, 0.2))
    preload = np.array([0.001, 0.002, 0.003, 0.004])
    dut = SphereToSipcReference(hand=spec, preload=preload)
    context = dut.CreateDefaultContext()
    dut.GetInputPort("sphere").FixValue(context, [0, 0, 0, 0.05])
    dut.GetInputPort("sphere_twist").FixValue(context, np.zeros(7))
    dut.GetInputPort("hand_state").FixValue(context, state)
    Simulator(dut, context).Initialize()
    frame = sipc_frame.object_frame(tips)
    np.testing.assert_allclose(
        dut.GetOutputPort("rest_lengths").Eval(context),
        np.linalg.norm(tips - frame.x, axis=1) - preload,
        atol=1e-14,
    )


def test_still_hand_keeps_references():
    spec, state, tips = _dlr_state(RigidTransform(), np.full(12, 0.2))
    dut = SphereToSipcReference(hand=spec)
    context = dut.CreateDefaultContext()
    dut.GetInputPort("sphere").FixValue(context, [0, 0, 0, 0.05])
    dut.GetInputPort("sphere_twist").FixValue(context, np.zeros(7))
    dut.GetInputPort("hand_state").FixValue(context, state)
    simulator = Simulator(dut, context)
    simulator.AdvanceTo(0.2)
    frame = sipc_frame.object_frame(tips)
    X = dut.GetOutputPort("X_WO_desired").Eval(context)
    np.testing.assert_allclose(X.translation(), frame.x, atol=1e-14)
    np.testing.assert_allclose(
        dut.GetOutputPort("rest_lengths").Eval(context),
        np.linalg.norm(tips - frame.x, axis=1),
        atol=1e-14,
    )


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"alpha": -0.1}, "alpha must be finite and >= 0"),
        ({"preload": -0.01}, "preload must be finite and >= 0"),
        ({"preload": [0.01, -0.01, 0.0, 0.0]}, "preload must be finite and >= 0"),
        ({"preload": [0.01, np.nan, 0.0, 0.0]}, "preload must be finite and >= 0"),
        ({"preload": [0.01, 0.01]}, "preload must be a scalar or 4 values"),
        ({"period": 0.0}, "period must be finite and > 0"),
    ],
)
def test_bad_parameters_are_rejected(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SphereToSipcReference(hand=models.hand_spec("dlr_hand_ii"), **kwargs)
