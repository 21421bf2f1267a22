"""The object-aware quality model (closed-form closest points and normals),
the freeze-aware synergies, the gradient deadband, gradient descent on a
fixed object, the subspace pre-shape fit with its size rule, and the
near-rigid stand."""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from scipy.spatial.transform import Rotation

from drake_synergy.experiments.ficuciello import (
    grasp_plant,
    grasp_run,
    placement,
    scenarios,
)
from drake_synergy.experiments.ficuciello.grasp_setup import grasp_setup
from drake_synergy.grasp import grasp_matrix
from drake_synergy.hands import models
from drake_synergy.hands.object_definitions import object_def
from drake_synergy.s5fh import grasp_library, object_geometry, object_quality
from drake_synergy.s5fh import preshape_fit as fit
from drake_synergy.s5fh.grasp_quality import (
    GraspQualityModel,
    synergy_internal_force_basis,
)
from drake_synergy.s5fh.synergy_clik import S5fhKinematics

R0 = Rotation.from_euler("xyz", [0.3, -0.2, 0.5]).as_matrix()
P0 = np.array([0.01, 0.05, 0.04])


def _local(obj, q):
    """Palm-frame point of object-frame point q."""
    return obj.R_PO @ np.asarray(q, dtype=float) + obj.p_PO


def test_sphere_closest_point_and_normal():
    obj = object_geometry.ObjectModel("sphere", (0.02,), R0, P0)
    p = P0 + [0.03, 0.0, 0.04]  # 50 mm from the centre
    c, n, d = object_geometry.object_closest_points(obj, [p])
    np.testing.assert_allclose(c[0], P0 + 0.02 * np.array([0.6, 0, 0.8]), atol=1e-12)
    np.testing.assert_allclose(n[0], [0.6, 0, 0.8], atol=1e-12)
    assert d[0] == pytest.approx(0.03)


# (shape, size, object-frame point q, expected closest point, outward
# normal and signed distance): a can of R 20 mm, L 80 mm and a 40 x 50 x 3
# mm plate.
CAN, PLATE = ("cylinder", (0.02, 0.08)), ("box", (0.04, 0.05, 0.003))


@pytest.mark.parametrize(
    "shape, q, c_expected, n_expected, d_expected",
    [
        (CAN, (0.05, 0.0, 0.01), (0.02, 0.0, 0.01), (1, 0, 0), 0.03),  # side
        (CAN, (0.0, 0.01, 0.07), (0.0, 0.01, 0.04), (0, 0, 1), 0.03),  # end face
        (CAN, (0.05, 0.0, 0.08), (0.02, 0.0, 0.04), (0.6, 0, 0.8), 0.05),  # rim
        (CAN, (0.015, 0.0, 0.0), (0.02, 0.0, 0.0), (1, 0, 0), -0.005),  # inside
        (CAN, (0.0, 0.0, -0.038), (0.0, 0.0, -0.04), (0, 0, -1), -0.002),  # inside
        (PLATE, (0.0, 0.0, 0.01), (0.0, 0.0, 0.0015), (0, 0, 1), 0.0085),  # face
        (PLATE, (0.03, 0.0, 0.0), (0.02, 0.0, 0.0), (1, 0, 0), 0.01),  # rim
        (PLATE, (0.0, 0.01, -0.001), (0.0, 0.01, -0.0015), (0, 0, -1), -0.0005),
    ],
)
def test_cylinder_and_box_closest_point_and_normal(
    shape, q, c_expected, n_expected, d_expected
):
    obj = object_geometry.ObjectModel(*shape, R0, P0)
    c, n, d = object_geometry.object_closest_points(obj, [_local(obj, q)])
    np.testing.assert_allclose(c[0], _local(obj, c_expected), atol=1e-12)
    np.testing.assert_allclose(n[0], obj.R_PO @ np.array(n_expected), atol=1e-12)
    assert d[0] == pytest.approx(d_expected)


@pytest.mark.parametrize(
    "obj",
    [
        object_geometry.ObjectModel("sphere", (0.02,), R0, P0),
        object_geometry.ObjectModel("cylinder", (0.02, 0.06), R0, P0),
        object_geometry.ObjectModel("box", (0.02, 0.04, 0.06), R0, P0),
    ],
)
def test_segment_closest_parameter_matches_brute_force(obj):
    """The closed forms (and their rim fallback) are never worse than a
    4001-point search along the segment."""
    rng = np.random.default_rng(0)
    a = P0 + 0.05 * rng.normal(size=(50, 3))
    b = P0 + 0.05 * rng.normal(size=(50, 3))
    t = object_geometry.segment_closest_parameters(obj, a, b)
    grid = np.linspace(0.0, 1.0, 4001)
    for i in range(len(a)):
        d_grid = object_geometry.object_closest_points(
            obj, a[i] + grid[:, None] * (b[i] - a[i])
        )[2]
        d_t = object_geometry.object_closest_points(obj, [a[i] + t[i] * (b[i] - a[i])])[
            2
        ][0]
        assert d_t <= d_grid.min() + 1e-9


@pytest.mark.parametrize(
    "obj",
    [
        object_geometry.ObjectModel("cylinder", (0.02, 0.06), np.eye(3), P0),
        object_geometry.ObjectModel("box", (0.02, 0.04, 0.06), np.eye(3), P0),
    ],
)
def test_segments_parallel_to_the_object_axes(obj):
    """Segments along the object frame's axes (direction components of 0:
    no crossing of those face planes) and of zero length, against the
    4001-point search."""
    rng = np.random.default_rng(4)
    a = P0 + 0.04 * rng.normal(size=(60, 3))
    b = a.copy()
    b[np.arange(60), np.arange(60) % 3] += 0.05 * rng.normal(size=60)
    b[::10] = a[::10]
    t = object_geometry.segment_closest_parameters(obj, a, b)
    np.testing.assert_array_equal(t[::10], 0.0)
    grid = np.linspace(0.0, 1.0, 4001)
    for i in range(len(a)):
        d_grid = object_geometry.object_signed_distances(
            obj, a[i] + grid[:, None] * (b[i] - a[i])
        )
        d_t = object_geometry.object_signed_distances(
            obj, [a[i] + t[i] * (b[i] - a[i])]
        )
        assert d_t[0] <= d_grid.min() + 1e-9


@pytest.fixture(scope="module")
def kinematics():
    return S5fhKinematics()


def test_finger_contact_is_on_the_link_geometry(kinematics):
    """A ball in front of the index tip: the contact is the tip sphere's
    closest point, the normal the ball's inward normal."""
    model = object_quality.ObjectContactModel(kinematics)
    m = np.zeros(9)
    kinematics.set_motors(m)
    tip = kinematics.tips()[1].copy()
    # The tip frame is at the centre of the fingertip's contact surface; the
    # tip sphere (r = 9 mm) is centred on the dip link's end.
    centre = tip + np.array([0.0, 0.0, -0.03])
    obj = object_geometry.ObjectModel("sphere", (0.01,), np.eye(3), centre)
    (contact,) = model.contacts(m, obj, [1])
    assert contact.body.startswith("index_")
    np.testing.assert_allclose(
        contact.normal, (centre - contact.object_point) / 0.01, atol=1e-9
    )
    assert np.linalg.norm(contact.object_point - centre) == pytest.approx(0.01)
    # The hand point lies on the finger surface, the gap between the two.
    assert contact.distance == pytest.approx(
        np.linalg.norm(contact.hand_point - contact.object_point), abs=1e-9
    )
    assert contact.jacobian.shape == (3, 20)


def _plant_contacts(kinematics, m, obj, fingers):
    """ObjectContactModel.contacts on the MultibodyPlant: the primitives'
    link poses from EvalBodyPoseInWorld, the hand points' Jacobians from
    CalcJacobianTranslationalVelocity (in spec.joint_names order)."""
    spec = kinematics.spec
    plant = MultibodyPlant(0.0)
    models.add_hand(plant, spec.name)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    joints = [plant.GetJointByName(n) for n in spec.joint_names]
    for joint, value in zip(joints, spec.S_m @ m, strict=True):
        joint.set_angle(context, value)
    columns = [joint.velocity_start() for joint in joints]
    world = plant.world_frame()
    primitives = object_quality.finger_primitives(spec)
    result = []
    for f in fingers:
        best = None
        for p in primitives:
            if p.finger != f:
                continue
            X = plant.EvalBodyPoseInWorld(context, plant.GetBodyByName(p.body))
            a, b = X @ p.p0, X @ p.p1
            t = object_geometry.segment_closest_parameters(obj, [a], [b])[0]
            axis = a + t * (b - a)
            c, n_out, d = object_geometry.object_closest_points(obj, [axis])
            gap = d[0] - p.radius
            if best is None or gap < best[0]:
                best = (gap, p, X, c[0], n_out[0], axis - p.radius * n_out[0])
        gap, p, X, c, n_out, hand = best
        J = plant.CalcJacobianTranslationalVelocity(
            context,
            JacobianWrtVariable.kV,
            plant.GetBodyByName(p.body).body_frame(),
            X.inverse() @ hand,
            world,
            world,
        )[:, columns]
        result.append(object_quality.FingerContact(f, p.body, c, hand, -n_out, gap, J))
    return result


@pytest.mark.parametrize(
    "shape, size",
    [("sphere", (0.02,)), ("box", (0.03, 0.05, 0.004)), ("cylinder", (0.02, 0.08))],
)
def test_contacts_equal_the_plants(kinematics, shape, size):
    """The compiled contacts (closed-form link poses and Jacobians) equal
    those on the MultibodyPlant at random motor vectors, for objects in
    front of the fingertips. A segment whose closest point is on a
    cylinder's rim has a flat minimum (the golden-section fallback): its
    parameter, hence the points, are determined to ~1e-8 only, its gap to
    round-off."""
    model = object_quality.ObjectContactModel(kinematics)
    rng = np.random.default_rng(5)
    lower, upper = kinematics.lower, kinematics.upper
    rim = shape == "cylinder"
    for trial in range(12):
        m = rng.uniform(lower, lower + 0.6 * (upper - lower))
        kinematics.set_motors(m)
        centre = kinematics.tips()[:3].mean(axis=0) + rng.normal(scale=0.005, size=3)
        R = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
        obj = object_geometry.ObjectModel(shape, size, R, centre)
        fingers = [0, 1, 2, 3, 4] if trial % 2 else [0, 2]
        expected = _plant_contacts(kinematics, m, obj, fingers)
        for got, want in zip(model.contacts(m, obj, fingers), expected, strict=True):
            assert (got.finger, got.body) == (want.finger, want.body)
            assert got.distance == pytest.approx(want.distance, rel=0, abs=1e-14)
            atol = 1e-7 if rim else 1e-14  # m (the fingers' size ~0.1 m)
            for key in ("object_point", "hand_point"):
                np.testing.assert_allclose(
                    getattr(got, key), getattr(want, key), atol=atol
                )
            np.testing.assert_allclose(got.normal, want.normal, atol=1e3 * atol)
            np.testing.assert_allclose(got.jacobian, want.jacobian, atol=atol)


def test_freeze_aware_synergies_drop_frozen_motor_columns():
    spec = models.hand_spec("schunk_s5fh")
    rng = np.random.default_rng(1)
    S_s = rng.normal(size=(9, 3))
    free = np.ones(9, dtype=bool)
    free[[1, 3]] = False
    S = object_quality.freeze_aware_synergies(spec.S_m, S_s, free)
    np.testing.assert_allclose(S, spec.S_m[:, free] @ S_s[free])
    # The joints moved only by the frozen motors do not move.
    only_frozen = (np.abs(spec.S_m[:, free]).sum(axis=1) == 0) & (
        np.abs(spec.S_m[:, ~free]).sum(axis=1) > 0
    )
    assert only_frozen.any()
    np.testing.assert_array_equal(S[only_frozen], 0.0)


def test_freeze_aware_internal_forces_ignore_frozen_motors(kinematics):
    """E_s of S_m diag(free) S_s does not change with what the frozen
    motors' rows of S_s hold."""
    spec = kinematics.spec
    rng = np.random.default_rng(2)
    kinematics.set_motors(np.full(9, 0.5))
    J = kinematics.joint_jacobian()[:9].copy()
    points = kinematics.tips()[:3].copy()
    G = grasp_matrix.grasp_matrix(points, points.mean(axis=0))
    S_s = rng.normal(size=(9, 3))
    free = np.array([1, 0, 1, 1, 1, 1, 1, 1, 1], dtype=bool)
    other = S_s.copy()
    other[~free] = rng.normal(size=(1, 3))
    E1 = synergy_internal_force_basis(
        G, J, object_quality.freeze_aware_synergies(spec.S_m, S_s, free), 3e3, 3.0
    )
    E2 = synergy_internal_force_basis(
        G, J, object_quality.freeze_aware_synergies(spec.S_m, other, free), 3e3, 3.0
    )
    np.testing.assert_allclose(E1 @ E1.T, E2 @ E2.T, atol=1e-9)


def test_deadband():
    band = object_quality.GradientDeadband(relative=1e-5, absolute=1e-9)
    np.testing.assert_array_equal(band.apply([4e-7, 0.0, 0.0], 0.1), 0.0)
    np.testing.assert_array_equal(band.apply([1e-3, 0.0, 0.0], 0.1), [1e-3, 0, 0])
    np.testing.assert_array_equal(band.apply([1.0, 0.0, 0.0], 1e6), 0.0)


def test_gradient_steps_lower_the_model_quality(kinematics):
    """Steps of sigma against ∇V (free motors only) on a fixed object lower
    the object model's V (tripod grasp of a 15.8 mm ball)."""
    scenario = scenarios.load_grasp_scenario("tripodal", "centroid_quality")
    start = grasp_plant.grasp_start(scenario)
    obj = placement.object_model(grasp_setup(scenario).object, start.p_PO)
    model = object_quality.ObjectQualityModel(
        kinematics, start.S_s, start.employed, obj, GraspQualityModel()
    )
    m = placement.preshape_motors(start.entry, start.S_s, start.m_bar)
    free = np.ones(9, dtype=bool)
    free[1] = False  # thumb flexion frozen
    v = [model.quality(m, free).v_star]
    # value() is quality() without its contacts.
    centre = model.quality(m, free)
    v_star, internal = model.value(m, free)
    assert v_star == centre.v_star
    np.testing.assert_array_equal(internal, centre.internal_forces)
    for _ in range(5):
        gradient, _, _ = model.gradient(m, free, 1e-3)
        assert np.any(gradient)
        step = -0.02 * gradient / np.linalg.norm(gradient)
        m = np.clip(m + free * (start.S_s @ step), kinematics.lower, kinematics.upper)
        v.append(model.quality(m, free).v_star)
    assert all(b < a for a, b in zip(v[:-1], v[1:], strict=True)), v


# The library grasp each scenario's pre-shape comes from (its object size
# is that grasp's, mapped to the S5FH: diagrams/s5fh.scenarios.yaml).
LIBRARY_TASKS = {
    "bipodal": "pinch_r10mm",
    "tripodal": "tripod_r15mm",
    "sphere_five_finger": "sphere_r30mm",
    "cylinder_five_finger": "cylinder_normal_r20mm",
    "lateral": "lateral_h1mm",
}


@pytest.mark.parametrize("name", list(LIBRARY_TASKS))
def test_scenario_object_size_is_its_library_grasp_size(name):
    scenario = scenarios.load_grasp_scenario(name)
    entry = placement.preshape_for(grasp_setup(scenario))
    assert entry.task == LIBRARY_TASKS[name]
    spec = object_def(scenario.object.name)
    size = min(spec.size) / 2 if spec.shape == "box" else spec.size[0]
    library = {e.task: e for e in grasp_library.load_library()}
    assert scenario.object.scale * size == pytest.approx(
        library[entry.task].size, rel=1e-3
    )


@pytest.mark.parametrize("name", list(LIBRARY_TASKS))
def test_preshape_fingertips_reach_the_object(name):
    """Every employed fingertip sphere of the fitted pre-shape x_d lies
    inside the object at the stand pose, by the placement rule's depths
    (preshape_fit.employed_tip_gaps: the spheres' signed gaps)."""
    scenario = scenarios.load_grasp_scenario(name)
    start = grasp_plant.grasp_start(scenario)
    obj = placement.object_model(grasp_setup(scenario).object, start.p_PO, start.R_PO)
    gaps = fit.employed_tip_gaps(start.entry, obj)
    assert set(gaps) == set(start.entry.fingers)
    low, high = scenario.object.preshape_depth_range
    for finger, gap in gaps.items():
        assert -high - 1e-5 <= gap <= -low + 1e-5, (finger, gaps)
        assert gap == pytest.approx(-start.preshape_depths[finger], abs=1e-9)


def test_tripod_preshape_fit_brings_the_middle_finger_to_the_ball():
    """At the same stand pose, the joint projection leaves the tripod's
    middle tip 23 mm off the ball, and the subspace fit puts it inside
    (within the placement rule's depths, the thumb and index as well)."""
    scenario = scenarios.load_grasp_scenario("tripodal")
    start = grasp_plant.grasp_start(scenario)
    obj = placement.object_model(grasp_setup(scenario).object, start.p_PO, start.R_PO)
    fitted = fit.employed_tip_gaps(start.entry, obj)
    scenario.preshape_fit = "projection"
    projected = fit.employed_tip_gaps(
        placement.preshape_for(grasp_setup(scenario)), obj
    )
    assert projected["middle"] > 0.015, projected
    assert -0.006 <= fitted["middle"] <= -0.0015, fitted


def test_closing_moves_the_supported_object_less_than_1mm():
    scenario = scenarios.load_grasp_scenario("tripodal", "centroid")
    scenario.support_release = "fixed"
    scenario.support_release_time = 1.2
    scenario.duration = 1.25
    run = grasp_run.run_grasp(scenario)
    assert run.metrics["closing_displacement_mm"] < 1.0
    assert run.metrics["release_rule"] == "fixed"


def _approach_sigma(feedback):
    scenario = scenarios.load_grasp_scenario("cylinder_five_finger", "centroid")
    scenario.clik.set_point_feedback = feedback == "back_calculation"
    scenario.support_release = "fixed"
    scenario.support_release_time = 0.6
    scenario.duration = 0.65
    run = grasp_run.run_grasp(scenario)
    times, sigma = run.logs["sigma"]
    preshape = placement.preshape_for(grasp_setup(scenario)).sigma
    return sigma[times <= 0.6], np.asarray(preshape)


def test_back_calculation_keeps_the_approach_from_winding_sigma_up():
    """While the ramp's set points crawl from the open hand, the measured
    motors lag the references: read alone, that lag drives sigma_1 far past
    the pre-shape's (the index's mcp and the thumb's opposition end clamped
    at 0); counted as travel still to come, sigma stays short of it."""
    measured, preshape = _approach_sigma("measured")
    back, _ = _approach_sigma("back_calculation")
    assert measured[:, 0].max() > preshape[0] + 1.0
    assert back[:, 0].max() < preshape[0]
    assert np.linalg.norm(back[-1] - preshape) < 0.5 * np.linalg.norm(
        measured[-1] - preshape
    )
