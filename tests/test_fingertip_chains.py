"""Closed-form fingertip kinematics against the MultibodyPlant of the same
models (positions, Jacobians, the DLR's <mimic> and the S5FH's S_m; every
link's pose and the Jacobians of points fixed on the links)."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from drake_synergy.hands import kinematics, models
from drake_synergy.hands.fingertip_chains import (
    ClosedFormFingertips,
    fingertip_chains,
    link_frames_kernel,
    point_jacobian_kernel,
)

HANDS = ["paradigmatic_hand", "dlr_hand_ii", "schunk_s5fh"]
X_WP = RigidTransform(RollPitchYaw(0.3, -0.5, 1.1), [0.1, -0.2, 0.3])


@pytest.mark.parametrize("name", HANDS)
def test_closed_form_kinematics_equal_the_plants(name):
    spec = models.hand_spec(name)
    plant = MultibodyPlant(0.0)
    instance = models.add_hand(plant, name, X_WP)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    tips = kinematics.FingertipKinematics(plant, spec, instance)
    dut = ClosedFormFingertips(spec, X_WP)
    C = kinematics.coupling_matrix(spec)
    rng = np.random.default_rng(1)
    for _ in range(20):
        # Any q (the kinematics do not need the coupling), and a coupled one.
        for q in (
            rng.uniform(-1.5, 1.5, C.shape[0]),
            C @ rng.uniform(0, 1, C.shape[1]),
        ):
            for joint_name, value in zip(spec.joint_names, q, strict=True):
                plant.GetJointByName(joint_name, instance).set_angle(context, value)
            positions, J_q, J_theta = dut.update(q)
            np.testing.assert_allclose(positions, tips.positions(context), atol=1e-12)
            J_plant = tips.jacobian(context)
            np.testing.assert_allclose(J_q, J_plant, atol=1e-12)
            np.testing.assert_allclose(J_theta, J_plant @ C, atol=1e-12)


def test_s5fh_motor_jacobian_through_S_m():
    from drake_synergy.hands.schunk_s5fh_definition import S5FH_S_M

    spec = models.hand_spec("schunk_s5fh")
    plant = MultibodyPlant(0.0)
    instance = models.add_hand(plant, "schunk_s5fh")
    plant.Finalize()
    context = plant.CreateDefaultContext()
    tips = kinematics.FingertipKinematics(plant, spec, instance)
    dut = ClosedFormFingertips(spec, C=S5FH_S_M)
    rng = np.random.default_rng(2)
    m = rng.uniform(0.0, 0.8, 9)
    q = S5FH_S_M @ m
    for joint_name, value in zip(spec.joint_names, q, strict=True):
        plant.GetJointByName(joint_name, instance).set_angle(context, value)
    positions, _, J_m = (array.copy() for array in dut.update(q))
    np.testing.assert_allclose(positions, tips.positions(context), atol=1e-12)
    np.testing.assert_allclose(J_m, tips.jacobian(context) @ S5FH_S_M, atol=1e-12)
    # The motor Jacobian is the derivative of the tips along the motors.
    h = 1e-6
    for k in range(9):
        dm = np.zeros(9)
        dm[k] = h
        plus = dut.update(S5FH_S_M @ (m + dm))[0].copy()
        minus = dut.update(S5FH_S_M @ (m - dm))[0].copy()
        np.testing.assert_allclose(
            (plus - minus).reshape(-1) / (2 * h), J_m[:, k], atol=1e-9
        )


def test_only_shipped_hands_and_checked_shapes():
    spec = models.hand_spec("dlr_hand_ii")
    dut = ClosedFormFingertips(spec)
    with pytest.raises(ValueError, match="q must have shape"):
        dut.update(np.zeros(3))
    with pytest.raises(ValueError, match="X_WP must be 4 x 4"):
        ClosedFormFingertips(spec, np.eye(3))


@pytest.mark.parametrize("name", HANDS)
def test_closed_form_gravity_is_the_plants(name):
    from drake_synergy.systems.hand_control_plant import HandControlPlant

    X_WP = RigidTransform(RollPitchYaw(0.3, -0.2, 0.5), [0.1, -0.05, 0.2])
    control = HandControlPlant(models.hand_spec(name), X_WP)
    assert control.closed_form_gravity
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = rng.uniform(-1.0, 1.0, control.n_q)
        control.set_positions(q)
        tau_g = control.plant.CalcGravityGeneralizedForces(control.context)
        np.testing.assert_allclose(
            control.gravity_compensation(q), -tau_g @ control.C_v, rtol=0, atol=1e-12
        )


@pytest.mark.parametrize("name", HANDS)
def test_link_frames_and_point_jacobians_equal_the_plants(name):
    """The pose of every link of the fingertip chains and the translational
    Jacobian of random points fixed on them, w.r.t. the joints in spec
    order: at random q, and for the S5FH at q = S_m m for random motor
    vectors m."""
    spec = models.hand_spec(name)
    plant = MultibodyPlant(0.0)
    instance = models.add_hand(plant, name, X_WP)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    joints = [plant.GetJointByName(n, instance) for n in spec.joint_names]
    columns = [joint.velocity_start() for joint in joints]
    chains = fingertip_chains(spec)
    k = len(chains.joints)
    assert len(chains.links) == k
    # Every link a finger joint moves is on a chain.
    assert {joint.child_body().name() for joint in joints} == set(chains.links)
    frames, origins, world_axes = (
        np.empty((k, 4, 4)),
        np.empty((k, 3)),
        np.empty((k, 3)),
    )
    starts = np.repeat(chains.finger_start[:-1], np.diff(chains.finger_start))
    world = plant.world_frame()
    rng = np.random.default_rng(3)
    postures = [rng.uniform(-1.5, 1.5, len(joints)) for _ in range(10)]
    if name == "schunk_s5fh":
        from drake_synergy.s5fh.motor_model import motor_range

        lower, upper = motor_range(spec)
        postures += [spec.S_m @ rng.uniform(lower, upper) for _ in range(10)]
    for q in postures:
        for joint, value in zip(joints, q, strict=True):
            joint.set_angle(context, value)
        link_frames_kernel(
            q, X_WP.GetAsMatrix4(), chains.X_PJ, chains.axes, chains.joints,
            chains.finger_start, chains.X_LT,
            np.ones(len(chains.X_LT), dtype=np.int64), frames, origins, world_axes,
        )  # fmt: skip
        for i, link in enumerate(chains.links):
            body = plant.GetBodyByName(link, instance)
            X_plant = plant.EvalBodyPoseInWorld(context, body).GetAsMatrix4()
            np.testing.assert_allclose(frames[i], X_plant, rtol=0, atol=1e-12)
            p_L = rng.normal(scale=0.03, size=3)
            p_W = frames[i, :3, :3] @ p_L + frames[i, :3, 3]
            J = np.zeros((3, len(joints)))
            point_jacobian_kernel(
                origins, world_axes, chains.joints, starts[i], i + 1, p_W, 0, J
            )
            J_plant = plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kV, body.body_frame(), p_L, world, world
            )[:, columns]
            np.testing.assert_allclose(J, J_plant, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", HANDS)
def test_hand_terms_into_given_buffers_read_only_the_positions(name):
    from drake_synergy.systems.hand_control_plant import HandControlPlant

    control = HandControlPlant(models.hand_spec(name), RigidTransform([0, 0, 0.3]))
    rng = np.random.default_rng(3)
    q = rng.uniform(-1.0, 1.0, control.n_q)
    expected = [term.copy() for term in control.hand_terms(q)]
    out = tuple(np.full_like(term, np.nan) for term in expected)
    # [q; v]: the velocities are not read.
    state = np.concatenate((q, rng.normal(size=control.n_v)))
    returned = control.hand_terms(state, out)
    for buffer, result, value in zip(out, returned, expected, strict=True):
        assert result is buffer
        np.testing.assert_array_equal(buffer, value)


@pytest.mark.parametrize("name", HANDS)
def test_shared_chain_hand_terms_are_the_two_kernels_bit_for_bit(name):
    from drake_synergy.hands.fingertip_chains import hand_terms_kernel
    from drake_synergy.systems.hand_control_plant import HandControlPlant

    X_WP = RigidTransform(RollPitchYaw(0.3, -0.2, 0.5), [0.1, -0.05, 0.2])
    control = HandControlPlant(models.hand_spec(name), X_WP)
    assert control._prefixes is not None  # the shipped hands share their chains
    f, (chains, X_WP4, masses, minus_g, C) = (
        control._closed_form,
        control._closed_form_gravity,
    )
    c = f.chains
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = rng.uniform(-1.5, 1.5, control.n_q)
        shared = [term.copy() for term in control.hand_terms(q)]
        tips, J_q = np.empty_like(f.tips), np.empty_like(f.J_q)
        J_theta, gravity = np.empty_like(f.J_theta), np.empty(control.n_ind)
        hand_terms_kernel(
            q, control._q_of_joint, X_WP4, c.X_PJ, c.axes, c.joints,
            c.finger_start, c.X_LT, C, chains.X_PJ, chains.axes, chains.joints,
            chains.finger_start, chains.X_LT, masses, minus_g,
            np.empty(control.n_q), tips, J_q, J_theta, gravity,
        )  # fmt: skip
        for ours, theirs in zip(shared, (tips, J_theta, gravity), strict=True):
            np.testing.assert_array_equal(ours, theirs)


def test_chain_prefixes_refuse_a_chain_off_the_fingertip_chains():
    import dataclasses

    from drake_synergy.hands.fingertip_chains import chain_prefixes, fingertip_chains

    tips = fingertip_chains(models.hand_spec("dlr_hand_ii"))
    start, end = tips.finger_start[1], tips.finger_start[2]
    # The palm (no joint), the index finger's first two joints, all four.
    rows = [*range(start, start + 2), *range(start, end)]
    index_links = dataclasses.replace(
        tips,
        X_PJ=tips.X_PJ[rows],
        axes=tips.axes[rows],
        joints=tips.joints[rows],
        finger_start=np.array([0, 0, 2, 6]),
        X_LT=tips.X_LT[:3],
    )
    link_joint, link_end = chain_prefixes(tips, index_links)
    np.testing.assert_array_equal(link_joint, [start, start + 1] + [*range(start, end)])
    np.testing.assert_array_equal(link_end, [-1, start + 1, end - 1])
    turned = dataclasses.replace(index_links, axes=-index_links.axes)
    assert chain_prefixes(tips, turned) is None
