"""The hand and object models: files, kinematics against the papers' tables,
coupling under SAP, and a menagerie-style load-and-step test."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import LoadModelDirectives, ProcessModelDirectives
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

import drake_synergy
from drake_synergy.hands import hand_definitions, kinematics, models, object_definitions

MM = 1e-3
DEG = np.pi / 180


def _dh(a, alpha, d, theta):
    """Standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha), written out in full."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
    )


def _plant(name, time_step=0.0):
    plant = MultibodyPlant(time_step)
    instance = models.add_hand(plant, name)
    plant.Finalize()
    return plant, instance, plant.CreateDefaultContext()


def test_package_data_is_installed():
    root = models.data_folder("urdf")
    package_dir = Path(drake_synergy.__file__).parent
    if "site-packages" in package_dir.parts:  # a non-editable install
        assert root == package_dir / "urdf"
    assert Path(models.package_xml()) == root / "package.xml"
    assert "<name>drake_synergy</name>" in (root / "package.xml").read_text()
    for name in models.HAND_NAMES + models.OBJECT_NAMES:
        assert models.model_path(name).is_file(), name
    for folder in (*models.HAND_NAMES, "objects"):
        readme = root / folder / "README.md"
        assert readme.is_file() and len(readme.read_text()) > 500, folder
    diagrams = models.data_folder("diagrams")
    assert len(list(diagrams.glob("*.dmd.yaml"))) == 3


@pytest.mark.parametrize("name", models.HAND_NAMES)
def test_shipped_urdf_equals_generator(name):
    generated = hand_definitions.GENERATORS[name]()
    assert models.model_path(name).read_text() == generated


@pytest.mark.parametrize("name", models.OBJECT_NAMES)
def test_shipped_object_equals_generator(name):
    assert models.model_path(name).read_text() == object_definitions.object_sdf(name)


def test_bad_names_are_rejected():
    with pytest.raises(ValueError, match="hand name must be one of"):
        models.hand_spec("shadow_hand")
    with pytest.raises(ValueError, match="model name must be one of"):
        models.add_object(MultibodyPlant(0.0), "teapot")
    with pytest.raises(ValueError, match="finger must be one of"):
        models.hand_spec("dlr_hand_ii").finger_index("little")


def test_hand_specs():
    dlr = models.hand_spec("dlr_hand_ii")
    assert dlr.fingers == ("thumb", "index", "middle", "ring")
    assert dlr.tip_frames == tuple(f"{f}_tip" for f in dlr.fingers)
    assert len(dlr.joint_names) == 16 and len(dlr.actuated_joint_names) == 12
    assert {m.follower: m.leader for m in dlr.mimics} == {
        f"{f}_dist": f"{f}_med" for f in dlr.fingers
    }
    s5fh = models.hand_spec("schunk_s5fh")
    assert s5fh.joint_names[11] == "palm" and len(s5fh.joint_names) == 20
    assert s5fh.S_m.shape == (20, 9) and len(s5fh.motor_names) == 9
    assert sorted(s5fh.actuated_joint_names) == sorted(s5fh.motor_joint_names)
    human = models.hand_spec("paradigmatic_hand")
    assert human.joint_names[:5] == (
        "thumb_1",
        "thumb_2",
        "thumb_3",
        "thumb_4",
        "index_abd",
    )
    assert len(human.joint_names) == 20 and not human.mimics


# Ficuciello et al., Table I: (a [mm], alpha [deg], d [mm], theta offset [deg]) per
# link, and the base transforms T_t, T_i, T_m, T_r = T_l, typed from the paper.
S5FH_TABLE_I = {
    "thumb": [(0, 90, 0, 0), (48.50, 0, 0, 0), (30, 0, 0, 0), (20, 0, 0, 0)],
    "index": [(0, 90, 0, 0), (48.04, 0, 0, 0), (26, 0, 0, 0), (15, 0, 0, 0)],
    "middle": [(50.04, 0, 0, 0), (32, 0, 0, 0), (15, 0, 0, 0)],
    "ring": [
        (0, 90, -103 + 44.394, 0),
        (0, -90, 6, -90),
        (50.04, 0, 0, 0),
        (32, 0, 0, 0),
        (15, 0, 0, 0),
    ],
    "little": [
        (-21.5, 90, -103 + 44.394 + 9.5, 0),
        (0, -90, 0, -90),
        (44.54, 0, 0, 0),
        (22, 0, 0, 0),
        (15, 0, 0, 0),
    ],
}
# Joint indices (paper's row order of S_m) moving each link of Table I.
S5FH_CHAIN_JOINTS = {
    "thumb": [0, 1, 2, 3],
    "index": [4, 5, 6, 7],
    "middle": [8, 9, 10],
    "ring": [11, 12, 13, 14, 15],
    "little": [11, 16, 17, 18, 19],
}
_c15, _s15 = np.cos(15 * DEG), np.sin(15 * DEG)
S5FH_BASES_MM = {
    "thumb": [
        [1, 0, 0, 16.90],
        [0, _s15, _c15, 45.96 * _c15],
        [0, -_c15, _s15, 20.26 + 45.96 * _s15],
        [0, 0, 0, 1],
    ],
    "index": [[0, -1, 0, 25], [1, 0, 0, 110], [0, 0, 1, 6], [0, 0, 0, 1]],
    "middle": [[0, 0, 1, 0], [1, 0, 0, 110], [0, 1, 0, -6], [0, 0, 0, 1]],
    "ring": [[1, 0, 0, -18.40], [0, 0, -1, 44.394], [0, 1, 0, 0], [0, 0, 0, 1]],
}
S5FH_BASES_MM["little"] = S5FH_BASES_MM["ring"]
# Ficuciello et al., eq. (1): the nonzero entries of S_m (row, motor column, value).
S5FH_S_M_ENTRIES = [
    (0, 0, 0.5), (1, 1, 0.29), (2, 1, 0.29), (3, 1, 0.42), (4, 8, 0.25),
    (5, 2, 1.0), (6, 3, 0.49), (7, 3, 0.51), (8, 4, 1.0), (9, 5, 0.49),
    (10, 5, 0.51), (11, 0, 0.5), (12, 8, 0.25), (13, 6, 0.26), (14, 6, 0.36),
    (15, 6, 0.38), (16, 8, 0.5), (17, 7, 0.26), (18, 7, 0.36), (19, 7, 0.38),
]  # fmt: skip


def _s5fh_tips_reference(q):
    tips = []
    for finger, rows in S5FH_TABLE_I.items():
        X = np.array(S5FH_BASES_MM[finger], dtype=float)
        X[:3, 3] *= MM
        for (a, alpha, d, theta), j in zip(
            rows, S5FH_CHAIN_JOINTS[finger], strict=True
        ):
            X = X @ _dh(a * MM, alpha * DEG, d * MM, theta * DEG + q[j])
        tips.append(X[:3, 3])
    return np.array(tips)


def test_s5fh_s_m_is_the_papers():
    S_m = np.zeros((20, 9))
    for row, col, value in S5FH_S_M_ENTRIES:
        S_m[row, col] = value
    np.testing.assert_array_equal(models.hand_spec("schunk_s5fh").S_m, S_m)


def test_s5fh_fingertips_match_table_i():
    spec = models.hand_spec("schunk_s5fh")
    plant, instance, context = _plant("schunk_s5fh")
    rng = np.random.default_rng(0)
    # Motor vectors inside the joint limits: m_k <= upper(leader_k) / S_m.
    leaders = [spec.joint_names.index(j) for j in spec.motor_joint_names]
    upper = np.array(
        [plant.GetJointByName(j, instance).position_upper_limits()[0] for j in
         spec.motor_joint_names]
    ) / spec.S_m[leaders, range(9)]  # fmt: skip
    motor_vectors = [np.zeros(9)] + [rng.uniform(0, upper) for _ in range(6)]
    for m in motor_vectors:
        q = spec.S_m @ m
        for name, value in zip(spec.joint_names, q, strict=True):
            plant.GetJointByName(name, instance).set_angle(context, value)
        tips = kinematics.fingertip_positions(plant, context, spec, instance)
        np.testing.assert_allclose(tips, _s5fh_tips_reference(q), atol=1e-9, rtol=0)


def _paradigmatic_tips_reference(q):
    a_mm = {
        "thumb": (0, 25, 15, 10),
        "index": (0, 37, 30, 15),
        "middle": (0, 40, 35, 17),
        "ring": (0, 37, 30, 15),
        "little": (0, 27, 25, 10),
    }
    base_mm = [(-37, 45, 0), (-24, 73, 0), (-8, 73, 0), (8, 73, 0), (24, 73, 0)]
    tips = []
    for f, (finger, lengths) in enumerate(a_mm.items()):
        alphas = (-90, 0, 90, 0) if finger == "thumb" else (-90, 0, 0, 0)
        X = np.eye(4)
        X[:3, 3] = np.array(base_mm[f]) * MM
        X = X @ _dh(0, 0, 0, 90 * DEG)  # Rz(+90 deg)
        for k in range(4):
            X = X @ _dh(lengths[k] * MM, alphas[k] * DEG, 0, q[4 * f + k])
        tips.append(X[:3, 3])
    return np.array(tips)


def test_paradigmatic_fingertips():
    spec = models.hand_spec("paradigmatic_hand")
    plant, instance, context = _plant("paradigmatic_hand")
    tips = kinematics.fingertip_positions(plant, context, spec, instance)
    expected_mm = [(-37, 95, 0), (-24, 155, 0), (-8, 165, 0), (8, 155, 0), (24, 135, 0)]
    np.testing.assert_allclose(tips, np.array(expected_mm) * MM, atol=1e-12)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(-1.0, 1.0, 20)
        plant.SetPositions(context, instance, q)
        tips = kinematics.fingertip_positions(plant, context, spec, instance)
        np.testing.assert_allclose(tips, _paradigmatic_tips_reference(q), atol=1e-12)


def test_fingertip_jacobian_matches_finite_differences():
    for name in models.HAND_NAMES:
        spec = models.hand_spec(name)
        plant, instance, context = _plant(name)
        rng = np.random.default_rng(2)
        q = rng.uniform(0.0, 0.5, plant.num_positions())
        plant.SetPositions(context, instance, q)
        J = kinematics.fingertip_jacobian(plant, context, spec, instance)
        columns = kinematics.hand_velocity_columns(plant, spec, instance)
        J_fd = np.zeros_like(J)
        h = 1e-6
        for k, column in enumerate(columns):
            for sign in (1, -1):
                q_h = q.copy()
                q_h[column] += sign * h
                plant.SetPositions(context, instance, q_h)
                tips = kinematics.fingertip_positions(plant, context, spec, instance)
                J_fd[:, k] += sign * tips.ravel() / (2 * h)
        np.testing.assert_allclose(J, J_fd, atol=1e-8)


def test_coupling_matrix_has_the_structure_of_s_m():
    spec = models.hand_spec("schunk_s5fh")
    C = kinematics.coupling_matrix(spec)
    independent = spec.independent_joint_names
    assert sorted(independent) == sorted(spec.motor_joint_names)
    # Column of motor k: S_m[:, k] / S_m[leader_k, k].
    for k, leader in enumerate(spec.motor_joint_names):
        j = spec.joint_names.index(leader)
        np.testing.assert_allclose(
            C[:, independent.index(leader)], spec.S_m[:, k] / spec.S_m[j, k]
        )
    dlr = models.hand_spec("dlr_hand_ii")
    C = kinematics.coupling_matrix(dlr)
    assert C.shape == (16, 12)
    for f in dlr.fingers:
        med = dlr.independent_joint_names.index(f"{f}_med")
        assert C[dlr.joint_names.index(f"{f}_dist"), med] == 1.0


def _simulate_constant_actuation(name, u, duration=0.5):
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap")
    plant, _ = AddMultibodyPlant(config, builder)
    instance = models.add_hand(plant, name)
    plant.Finalize()
    source = builder.AddSystem(ConstantVectorSource(u))
    builder.Connect(source.get_output_port(), plant.get_actuation_input_port())
    logger = builder.AddSystem(VectorLogSink(plant.num_multibody_states()))
    builder.Connect(plant.get_state_output_port(), logger.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration)
    log = logger.FindLog(simulator.get_context())
    return plant, instance, log.data()[: plant.num_positions()].T


def test_s5fh_mimic_followers_track_leaders_under_sap():
    spec = models.hand_spec("schunk_s5fh")
    plant = MultibodyPlant(1e-3)
    models.add_hand(plant, "schunk_s5fh")
    plant.Finalize()
    for leader in spec.motor_joint_names:
        u = np.zeros(plant.num_actuators())
        actuator = plant.GetJointActuatorByName(f"{leader}_motor")
        u[int(actuator.index())] = 0.3 * actuator.effort_limit()
        sim_plant, instance, q_log = _simulate_constant_actuation("schunk_s5fh", u)
        q_leader = q_log[:, spec.joint_names.index(leader)]
        assert np.ptp(q_leader) > 0.05, leader  # the motor really moved
        # Every joint of every motor keeps q_j = S_m[j,k'] / S_m[leader,k'] q_leader
        # (the unactuated motors move too, pushed by the dynamics).
        for k2, leader2 in enumerate(spec.motor_joint_names):
            j_leader = spec.joint_names.index(leader2)
            for j in np.flatnonzero(spec.S_m[:, k2]):
                ratio = spec.S_m[j, k2] / spec.S_m[j_leader, k2]
                np.testing.assert_allclose(
                    q_log[:, j], ratio * q_log[:, j_leader], atol=1e-5
                )


def test_dlr_distal_tracks_medial_under_sap():
    plant = MultibodyPlant(1e-3)
    models.add_hand(plant, "dlr_hand_ii")
    plant.Finalize()
    u = np.zeros(plant.num_actuators())
    for f in ("thumb", "index", "middle", "ring"):
        actuator = plant.GetJointActuatorByName(f"{f}_med_motor")
        u[int(actuator.index())] = 0.2 * actuator.effort_limit()
    _, _, q_log = _simulate_constant_actuation("dlr_hand_ii", u)
    spec = models.hand_spec("dlr_hand_ii")
    for f in spec.fingers:
        med = q_log[:, spec.joint_names.index(f"{f}_med")]
        dist = q_log[:, spec.joint_names.index(f"{f}_dist")]
        assert np.ptp(med) > 0.05
        np.testing.assert_allclose(dist, med, atol=1e-5)


def test_dlr_fingertip_force_budget():
    # 30 N at the stretched fingertip needs proximal torque 30 N x 155 mm.
    plant, instance, _ = _plant("dlr_hand_ii")
    prox = plant.GetJointActuatorByName("index_prox_motor").effort_limit()
    assert prox == pytest.approx(30 * (0.075 + 0.040 + 0.040), rel=0.01)
    spec = models.hand_spec("dlr_hand_ii")
    finger_mass = sum(
        plant.GetBodyByName(f"index_{k}_link", instance).default_mass()
        for k in ("abd", "prox", "med", "dist")
    )
    assert finger_mass == pytest.approx(0.375, rel=0.05)
    assert spec.num_fingers == 4


def _step_with_random_actuation(plant, diagram_builder, duration, seed):
    rng = np.random.default_rng(seed)
    limits = np.array(
        [
            plant.get_joint_actuator(i).effort_limit()
            for i in plant.GetJointActuatorIndices()
        ]
    )
    u = rng.uniform(-0.5, 0.5, len(limits)) * limits
    source = diagram_builder.AddSystem(ConstantVectorSource(u))
    diagram_builder.Connect(source.get_output_port(), plant.get_actuation_input_port())
    diagram = diagram_builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration)
    context = plant.GetMyContextFromRoot(simulator.get_context())
    return plant.GetPositions(context), plant.GetVelocities(context)


@pytest.mark.parametrize("name", models.HAND_NAMES)
def test_every_hand_loads_and_steps(name):
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap")
    plant, _ = AddMultibodyPlant(config, builder)
    parser = models.make_parser(plant)
    parser.SetStrictParsing()  # any parser warning is an error
    (instance,) = parser.AddModels(url=models.hand_spec(name).url)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("palm", instance))
    plant.Finalize()
    q, v = _step_with_random_actuation(plant, builder, 0.3, seed=3)
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(v))
    assert np.linalg.norm(v) < 100.0


def _scene_paths():
    return sorted(models.data_folder("diagrams").glob("*.dmd.yaml"))


@pytest.mark.parametrize("path", _scene_paths(), ids=lambda p: p.name)
def test_every_scene_loads_and_steps(path):
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap")
    plant, scene_graph = AddMultibodyPlant(config, builder)
    parser = models.make_parser(plant)
    parser.SetStrictParsing()
    ProcessModelDirectives(LoadModelDirectives(str(path)), plant, parser)
    plant.Finalize()
    assert plant.num_bodies() > 10
    q, v = _step_with_random_actuation(plant, builder, 0.3, seed=4)
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(v))


def test_scene_object_starts_clear_of_the_hand():
    for path in _scene_paths():
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(), builder)
        ProcessModelDirectives(
            LoadModelDirectives(str(path)), plant, models.make_parser(plant)
        )
        plant.Finalize()
        diagram = builder.Build()
        context = diagram.CreateDefaultContext()
        query = scene_graph.get_query_output_port().Eval(
            scene_graph.GetMyContextFromRoot(context)
        )
        assert query.ComputePointPairPenetration() == [], path.name


@pytest.mark.parametrize("name", models.OBJECT_NAMES)
def test_objects_have_consistent_inertia(name):
    plant = MultibodyPlant(0.0)
    instance = models.add_object(plant, name, RigidTransform([0, 0, 1]))
    big = models.add_object(plant, name, scale=1.2, model_name=f"{name}_big")
    plant.Finalize()
    body = plant.GetBodyByName(name, instance)
    spec = object_definitions.object_def(name)
    assert body.default_mass() == pytest.approx(spec.mass)
    big_body = plant.GetBodyByName(name, big)
    assert big_body.default_mass() == pytest.approx(spec.mass * 1.2**3)
    inertia = body.default_spatial_inertia().CalcRotationalInertia()
    assert inertia.CouldBePhysicallyValid()
    ratio = (
        big_body.default_spatial_inertia().CalcRotationalInertia().get_moments()
        / inertia.get_moments()
    )
    np.testing.assert_allclose(ratio, 1.2**5, rtol=1e-9)  # m L^2 scaling
    context = plant.CreateDefaultContext()
    np.testing.assert_allclose(
        plant.EvalBodyPoseInWorld(context, body).translation(), [0, 0, 1]
    )


def test_ball_matches_the_paper():
    assert object_definitions.object_def("ball").size == (0.035,)
    assert object_definitions.object_def("ball").mass == pytest.approx(0.06)


def test_add_hand_welds_palm_at_pose():
    plant = MultibodyPlant(0.0)
    X_WP = RigidTransform([0.1, -0.2, 0.3])
    a = models.add_hand(plant, "dlr_hand_ii", X_WP)
    b = models.add_hand(plant, "dlr_hand_ii", model_name="second_hand")
    plant.Finalize()
    context = plant.CreateDefaultContext()
    palm = plant.GetBodyByName("palm", a)
    np.testing.assert_allclose(
        plant.EvalBodyPoseInWorld(context, palm).translation(), [0.1, -0.2, 0.3]
    )
    assert plant.GetModelInstanceName(b) == "second_hand"
    assert plant.num_positions() == 32
