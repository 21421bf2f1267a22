"""The proprioceptive "pads" quality model (s5fh.pad_quality): the pads on
the tip spheres' palmar side (against the tip velocity, the hand's closing
and Drake's MultibodyPlant), their Jacobian, V* against an independent
evaluation of eq. (4), its gradient, and the free mask's non-effect."""

import types

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from drake_synergy.grasp import grasp_matrix, quality_index
from drake_synergy.hands import models
from drake_synergy.hands.dh_chains import TIP_RADII
from drake_synergy.s5fh import grasp_library, pad_quality
from drake_synergy.s5fh.grasp_quality import (
    GraspQualityModel,
    synergy_internal_force_basis,
)
from drake_synergy.s5fh.object_quality import GradientDeadband
from drake_synergy.s5fh.synergy_clik import S5fhKinematics

ALL = np.arange(5)
TRIPOD = np.array([True, True, True, False, False])
# The flexion motors of each finger (thumb, index, middle, ring, little).
FLEXION_MOTORS = ([1], [2, 3], [4, 5], [6], [7])
# Synergy coordinates of a tripod in the feasible branch of the pads' V
# (every sigma_ij < 0; found by sampling the synergy box). At the library
# pre-shapes the thumb, flexed near its limit, turns its pad away from the
# other fingers and V* is in the violated branch.
FEASIBLE_TRIPOD_SIGMA = (-0.619, -1.787, 2.627)


@pytest.fixture(scope="module")
def kinematics():
    return S5fhKinematics()


@pytest.fixture(scope="module")
def pads(kinematics):
    return pad_quality.PadContactModel(kinematics)


@pytest.fixture(scope="module")
def synergies():
    S_s, m_bar, _ = grasp_library.load_s5fh_synergies()
    return np.asarray(S_s), np.asarray(m_bar)


def _random_motors(kinematics, n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(kinematics.lower, kinematics.upper, (n, 9))


def _preshape(kinematics, synergies, grasp_type):
    """(motors, employed) of the library's first entry of grasp_type, or of
    FEASIBLE_TRIPOD_SIGMA for "tripodal_feasible"."""
    S_s, m_bar = synergies
    if grasp_type == "tripodal_feasible":
        sigma, employed = FEASIBLE_TRIPOD_SIGMA, TRIPOD
    else:
        library = grasp_library.load_library()
        entry = next(e for e in library if e.grasp_type == grasp_type)
        sigma = entry.sigma
        employed = np.array([f in entry.fingers for f in kinematics.spec.fingers])
    m = np.clip(S_s @ sigma + m_bar, kinematics.lower, kinematics.upper)
    return m, employed


def test_pads_are_on_the_palmar_side_of_the_tip_spheres(kinematics, pads):
    """Each pad is r from its tip sphere's centre, along the direction the
    tip moves when the distal joint flexes (q_dip increases)."""
    spec = kinematics.spec
    dips = [spec.joint_names.index(f"{f}_dip") for f in spec.fingers]
    for m in _random_motors(kinematics, 8, seed=1):
        points, normals, _ = (a.copy() for a in pads.contact_arrays(m, ALL))
        kinematics.set_motors(m)
        tips, J_q = kinematics.tips(), kinematics.joint_jacobian()
        np.testing.assert_allclose(
            np.linalg.norm(points - tips, axis=1), TIP_RADII["schunk_s5fh"], atol=1e-12
        )
        np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-12)
        np.testing.assert_allclose(points - tips, 0.009 * normals, atol=1e-12)
        for f, dip in enumerate(dips):
            velocity = J_q[3 * f : 3 * f + 3, dip]
            # Not only positive: the tip's velocity is along the normal.
            assert normals[f] @ velocity == pytest.approx(np.linalg.norm(velocity))


def test_pads_face_where_the_hand_closes(kinematics, pads, synergies):
    """At the open hand every pad faces along its tip's velocity under its
    finger's flexion motors; closing the flexion motors brings the thumb's
    tip towards every finger's, and the fingertips up to the palm side
    (+z) where the pads face."""
    lower, upper = kinematics.lower, kinematics.upper
    _, normals, _ = pads.contact_arrays(lower, ALL)
    kinematics.set_motors(lower)
    J_hm = kinematics.motor_jacobian()
    for f, motors in enumerate(FLEXION_MOTORS):
        velocity = J_hm[3 * f : 3 * f + 3, motors].sum(axis=1)
        np.testing.assert_allclose(
            normals[f], velocity / np.linalg.norm(velocity), atol=1e-12
        )
    assert np.all(normals[1:, 2] > 0.99)  # the fingers' pads face +z
    flexion = grasp_library.flexion_weights(kinematics.spec) * (upper - lower)
    distances, heights = [], []
    for s in np.linspace(0.0, 1.0, 6):
        kinematics.set_motors(lower + s * flexion)
        tips = kinematics.tips()
        distances.append(np.linalg.norm(tips[1:] - tips[0], axis=1))
        heights.append(tips[1:, 2].copy())
    assert np.all(np.diff(distances, axis=0) < 0)
    assert np.all(np.asarray(heights)[1:] > np.asarray(heights)[0] + 0.02)


def test_pads_equal_the_plants(kinematics, pads):
    """Pad points and normals from Drake's MultibodyPlant: the tip frame's
    origin plus r times the unit velocity of that origin under the distal
    joint's positive rate (CalcJacobianTranslationalVelocity), and that
    direction is +y of the distal link."""
    spec = kinematics.spec
    plant = MultibodyPlant(0.0)
    models.add_hand(plant, spec.name)  # palm welded at the world origin
    plant.Finalize()
    context = plant.CreateDefaultContext()
    joints = [plant.GetJointByName(n) for n in spec.joint_names]
    world = plant.world_frame()
    for m in _random_motors(kinematics, 6, seed=2):
        for joint, value in zip(joints, spec.S_m @ m, strict=True):
            joint.set_angle(context, value)
        points, normals, _ = pads.contact_arrays(m, ALL)
        for f, finger in enumerate(spec.fingers):
            tip = plant.GetFrameByName(f"{finger}_tip")
            p_tip = tip.CalcPoseInWorld(context).translation()
            J = plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kV, tip, np.zeros(3), world, world
            )
            velocity = J[:, plant.GetJointByName(f"{finger}_dip").velocity_start()]
            palmar = velocity / np.linalg.norm(velocity)
            R = plant.EvalBodyPoseInWorld(
                context, plant.GetBodyByName(f"{finger}_dip_link")
            ).rotation()
            np.testing.assert_allclose(palmar, R.matrix()[:, 1], atol=1e-12)
            np.testing.assert_allclose(normals[f], palmar, atol=1e-9)
            np.testing.assert_allclose(points[f], p_tip + 0.009 * palmar, atol=1e-9)


def test_pad_jacobian_equals_finite_differences(kinematics):
    """d(pad)/dq against central differences in each of the 20 joints (the
    contact model on S_m = I, so that m is q)."""
    identity = types.SimpleNamespace(spec=kinematics.spec, S_m=np.eye(20))
    model = pad_quality.PadContactModel(identity)
    rng = np.random.default_rng(3)
    h = 1e-6
    for m in _random_motors(kinematics, 4, seed=4):
        q = kinematics.S_m @ m + rng.normal(scale=0.05, size=20)
        _, _, J = (a.copy() for a in model.contact_arrays(q, ALL))
        fd = np.empty_like(J)
        for j in range(20):
            step = np.zeros(20)
            step[j] = h
            plus = model.contact_arrays(q + step, ALL)[0].reshape(-1).copy()
            minus = model.contact_arrays(q - step, ALL)[0].reshape(-1)
            fd[:, j] = (plus - minus) / (2 * h)
        np.testing.assert_allclose(J, fd, rtol=0, atol=1e-6 * np.abs(J).max())
        # Each pad moves with its own finger's chain joints only.
        c = model.chains
        for f in range(5):
            own = set(c.joints[c.finger_start[f] : c.finger_start[f + 1]].tolist())
            moving = np.flatnonzero(np.abs(J[3 * f : 3 * f + 3]).sum(axis=0))
            assert set(moving.tolist()) <= own


def _independent_v_star(points, normals, J, S, model, wrench, center=None):
    """V* of eq. (4) by the package's reference (Python) path: the grasp
    matrix, the soft-synergy internal-force basis and the index."""
    center = points.mean(axis=0) if center is None else center
    G = grasp_matrix.grasp_matrix(points, center)
    E = synergy_internal_force_basis(
        G, J, S, model.contact_stiffness, model.joint_stiffness
    )
    return quality_index.force_closure_quality(
        G, E, normals, wrench, mu=model.mu, f_min=model.f_min,
        f_max=model.f_max, k=model.margin, tol=model.tol, max_iter=200,
    ).v_star  # fmt: skip


@pytest.mark.parametrize(
    "grasp_type",
    [
        "bipodal",
        "tripodal",
        "tripodal_feasible",
        "sphere_five_finger",
        "cylinder_five_finger",
        "lateral",
    ],
)
def test_v_star_equals_an_independent_evaluation(kinematics, synergies, grasp_type):
    """V* (w = 0 by default, whatever the model's object weight; G about
    the pads' centroid) equals the reference path's on the same pads and
    S = S_m S_s, also with an explicit wrench; with w = 0 another centre of
    G gives the same V*."""
    S_s, _ = synergies
    m, employed = _preshape(kinematics, synergies, grasp_type)
    model = GraspQualityModel()  # object_weight 0.1 kg: not used by default
    dut = pad_quality.PadQualityModel(kinematics, S_s, employed, model)
    np.testing.assert_array_equal(dut.wrench, 0.0)
    result = dut.quality(m, np.ones(9, dtype=bool), max_iter=200)
    points = np.array([c.object_point for c in result.contacts])
    normals = np.array([c.normal for c in result.contacts])
    J = np.vstack([c.jacobian for c in result.contacts])
    S = kinematics.S_m @ S_s
    expected = _independent_v_star(points, normals, J, S, model, np.zeros(6))
    assert result.v_star == pytest.approx(expected, rel=1e-8)
    assert result.feasible == (result.terms.max() < 0)
    assert result.feasible == (grasp_type == "tripodal_feasible")
    shifted = _independent_v_star(
        points, normals, J, S, model, np.zeros(6), points[0] + [0.03, -0.02, 0.01]
    )
    assert shifted == pytest.approx(expected, rel=1e-8)
    wrench = model.wrench()
    weighted = pad_quality.PadQualityModel(
        kinematics, S_s, employed, model, wrench=wrench
    )
    v, _ = weighted.value(m, np.ones(9, dtype=bool), max_iter=200)
    assert v == pytest.approx(
        _independent_v_star(points, normals, J, S, model, wrench), rel=1e-8
    )


@pytest.mark.parametrize("posture", ["tripodal", "tripodal_feasible"])
def test_gradient_equals_solved_differences(kinematics, synergies, posture):
    """gradient(perturbed_newton_steps=None) on a tripod (the pre-shape, a
    feasible posture) equals central differences of V* solved from scratch
    at m ± h diag(free) S_s e_i (a frozen motor does not move); the
    envelope-theorem gradient (steps = 0, the CLIK's) agrees to 1e-2
    (measured: 1.7e-3 on the feasible posture, 5e-5 on the pre-shape)."""
    S_s, _ = synergies
    m, employed = _preshape(kinematics, synergies, posture)
    dut = pad_quality.PadQualityModel(
        kinematics, S_s, employed, deadband=GradientDeadband(0.0, 0.0)
    )
    h = 1e-3
    for free in (np.ones(9, dtype=bool), np.arange(9) != 2):
        gradient, raw, center = dut.gradient(m, free, h, perturbed_newton_steps=None)
        np.testing.assert_array_equal(gradient, raw)
        expected = np.empty(3)
        for i in range(3):
            step = h * free * S_s[:, i]
            plus = np.clip(m + step, kinematics.lower, kinematics.upper)
            minus = np.clip(m - step, kinematics.lower, kinematics.upper)
            v_plus, _ = dut.value(plus, free, max_iter=200)
            v_minus, _ = dut.value(minus, free, max_iter=200)
            expected[i] = (v_plus - v_minus) / (2 * h)
        np.testing.assert_allclose(raw, expected, rtol=1e-6)
        assert center.v_star == dut.value(m, free, max_iter=200)[0]
        envelope = dut.gradient(m, free, h, perturbed_newton_steps=0)[1]
        np.testing.assert_allclose(envelope, expected, rtol=1e-2)
    # Nothing free: no gradient.
    np.testing.assert_array_equal(dut.gradient(m, np.zeros(9, dtype=bool))[1], 0.0)


def test_free_mask_does_not_change_v_star(kinematics, synergies):
    """E_s = E S_m S_s whatever is frozen: V* and the internal forces at the
    same m are identical for two free masks."""
    S_s, _ = synergies
    m, employed = _preshape(kinematics, synergies, "tripodal")
    dut = pad_quality.PadQualityModel(kinematics, S_s, employed)
    frozen = np.ones(9, dtype=bool)
    frozen[[1, 3, 5]] = False
    a = dut.quality(m, np.ones(9, dtype=bool))
    b = dut.quality(m, frozen)
    assert a.v_star == b.v_star
    np.testing.assert_array_equal(a.internal_forces, b.internal_forces)


@pytest.mark.parametrize("employed", [[1, 0, 0, 0, 0], [0, 0, 0, 0, 0]])
def test_fewer_than_two_fingers_raise(kinematics, synergies, employed):
    with pytest.raises(ValueError, match="at least two employed fingers"):
        pad_quality.PadQualityModel(
            kinematics, synergies[0], np.array(employed, dtype=bool)
        )


def test_contacts_are_copies_with_the_distal_links(kinematics, pads):
    m = np.full(9, 0.3)
    first = pads.contacts(m, [0, 2])
    pads.contact_arrays(np.zeros(9), [1, 4])  # overwrites the buffers
    again = pads.contacts(m, [0, 2])
    assert [c.body for c in first] == ["thumb_dip_link", "middle_dip_link"]
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.hand_point, b.hand_point)
        np.testing.assert_array_equal(a.jacobian, b.jacobian)
        assert a.jacobian.shape == (3, 20) and np.isnan(a.distance)
    with pytest.raises(ValueError):
        pads.contact_arrays(m, [5])
