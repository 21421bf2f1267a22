"""Table II on the simulated S5FH: the grasp experiment (s5fh_experiment)
and the `drake-synergy table2` command."""

import json

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_synergy.apps import main as cli
from drake_synergy.apps import table2_app
from drake_synergy.experiments.ficuciello import (
    grasp_plant,
    grasp_run,
    measurement,
    placement,
    scenarios,
)
from drake_synergy.experiments.ficuciello.grasp_setup import grasp_object, grasp_setup
from drake_synergy.hands import models
from drake_synergy.hands.object_definitions import object_def
from drake_synergy.s5fh import grasp_library, grasp_quality, motor_model, synergy_clik
from drake_synergy.synergies.grasp_tasks import GRASP_TYPES
from drake_synergy.systems.object_support import ObjectSupport
from drake_synergy.systems.object_support_config import (
    Disturbance,
    ObjectSupportConfig,
)
from drake_synergy.systems.reference_ramp import ReferenceRamp

SPEC = models.hand_spec("schunk_s5fh")
# Release at 1.5 s, then 0.5 s of holding.
SHORT_DURATION = 2.0
# Log samples (1 ms) between a logged current over its threshold and the
# logged freeze.
_FREEZE_LAG_TICKS = 5
_RUNS = {}


def _run(name, law="centroid_quality", log_period=0.01):
    """One short run per grasp (cached: several tests read the same run)."""
    key = (name, law, log_period)
    if key not in _RUNS:
        scenario = scenarios.load_grasp_scenario(name, law)
        scenario.duration = SHORT_DURATION
        _RUNS[key] = grasp_run.run_grasp(scenario, log_period=log_period)
    return _RUNS[key]


def test_scenarios_cover_every_grasp_type_with_the_same_gains():
    names = scenarios.scenario_names()
    loaded = [scenarios.load_grasp_scenario(name) for name in names]
    assert sorted(s.grasp_type for s in loaded) == sorted(GRASP_TYPES)
    gains = {tuple(vars(s.clik).values()) for s in loaded}
    assert len(gains) == 1
    assert not any(name.startswith("_") for name in names)


def test_object_signed_distance_closed_forms():
    sphere = scenarios.S5fhObject(name="small_sphere", scale=2.0)  # R = 25 mm
    p = np.array([0.01, 0.02, 0.03])
    points = p + np.array([[0.04, 0, 0], [0, 0.01, 0]])
    np.testing.assert_allclose(
        placement.object_signed_distance(grasp_object(sphere), p, points),
        [0.015, -0.015],
        atol=1e-15,
    )
    # Cylinder R = 30 mm, L = 120 mm, axis along palm x (rotated about y).
    cylinder = scenarios.S5fhObject(name="cylinder", rpy_deg=[0.0, 90.0, 0.0])
    points = np.array(
        [
            [0.0, 0.05, 0.0],  # 20 mm off the side
            [0.07, 0.0, 0.0],  # 10 mm beyond the end face
            [0.07, 0.0, 0.04],  # off the rim: (10, 10) mm
            [0.05, 0.0, 0.0],  # inside, 10 mm from the end face
        ]
    )
    np.testing.assert_allclose(
        placement.object_signed_distance(grasp_object(cylinder), np.zeros(3), points),
        [0.02, 0.01, np.hypot(0.01, 0.01), -0.01],
        atol=1e-12,
    )
    # Plate 60 x 80 x 4 mm: 1 mm above the face, 2 mm inside the thickness.
    plate = scenarios.S5fhObject(name="plate")
    points = np.array([[0.0, 0.0, 0.003], [0.0, 0.0, 0.0], [0.031, 0.041, 0.0]])
    np.testing.assert_allclose(
        placement.object_signed_distance(grasp_object(plate), np.zeros(3), points),
        [0.001, -0.002, np.hypot(0.001, 0.001)],
        atol=1e-12,
    )


def test_reference_ramp_rate_and_freeze():
    builder = DiagramBuilder()
    ramp = builder.AddSystem(ReferenceRamp(np.zeros(3), rate=2.0, period=1e-3))
    target = builder.AddSystem(ConstantVectorSource([1.0, -1.0, 1e-3]))
    frozen = builder.AddSystem(ConstantVectorSource([0.0, 0.0, 0.0]))
    builder.Connect(target.get_output_port(), ramp.GetInputPort("motor_references"))
    builder.Connect(frozen.get_output_port(), ramp.GetInputPort("frozen"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.1)  # 100 ticks of at most 2 mrad
    context = ramp.GetMyContextFromRoot(simulator.get_context())
    np.testing.assert_allclose(
        ramp.get_output_port().Eval(context), [0.2, -0.2, 1e-3], atol=1e-12
    )
    # A frozen motor keeps its set point.
    frozen_context = frozen.GetMyContextFromRoot(simulator.get_context())
    frozen.get_mutable_source_value(frozen_context).SetFromVector([1.0, 0.0, 0.0])
    simulator.AdvanceTo(0.2)
    np.testing.assert_allclose(
        ramp.get_output_port().Eval(context), [0.2, -0.4, 1e-3], atol=1e-12
    )


def test_set_point_step_kernel_equals_the_clipped_step():
    from drake_synergy.s5fh.clik_kernels import set_point_step_kernel

    rng = np.random.default_rng(4)
    m, references = rng.normal(size=9), rng.normal(size=9)
    references[2] = np.nan  # propagates, as np.clip does
    m[5] = -0.0
    frozen = (rng.uniform(size=9) > 0.6).astype(float)
    frozen[5] = 1.0
    max_step = rng.uniform(0.01, 0.5, size=9)
    out = np.empty(9)
    set_point_step_kernel(m, references, frozen, max_step, out)
    step = np.clip(references - m, -max_step, max_step)
    step[frozen > 0.5] = 0.0
    expected = m + step
    np.testing.assert_array_equal(out, expected)  # bit for bit, NaN too
    assert np.signbit(out[5]) == np.signbit(expected[5])


def test_reference_ramp_rejects_a_rate_of_the_wrong_size():
    with pytest.raises(ValueError, match=r"rate must be a scalar or one per motor"):
        ReferenceRamp(np.zeros(3), rate=[1.0, 2.0], period=1e-3)


def test_release_rule_needs_a_frozen_motor_in_every_group_or_the_time_out():
    from drake_synergy.systems.object_support import ReleaseRule

    rule = ReleaseRule([(0, 1), (2, 3), (6,)], 9, release_time=1.5)
    frozen = np.zeros(9)
    assert not rule.due(0.5, frozen)
    frozen[[1, 3]] = 1.0  # thumb and index, not the ring
    assert not rule.due(0.5, frozen)
    frozen[6] = 1.0
    assert rule.due(0.5, frozen)
    frozen[:] = 0.0
    frozen[[4, 5, 7, 8]] = 1.0  # only motors of no group
    assert not rule.due(1.4999, frozen) and rule.due(1.5, frozen)


def test_object_support_stand_holds_until_the_release():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3), builder)
    instance = models.add_object(plant, "small_sphere")
    plant.Finalize()
    body = plant.GetBodyByName("small_sphere")
    p_WO = np.array([0.0, 0.0, 0.1])
    stand = builder.AddSystem(
        ObjectSupport(
            ObjectSupportConfig(
                release_time=1.0, hold_stiffness=300.0, rotation_time_constant=0.02
            ),
            plant=plant,
            body_index=body.index(),
            p_WO=p_WO,
        )
    )
    builder.Connect(plant.get_state_output_port(instance), stand.get_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    # 1 mm below its place, falling at 0.1 m/s and spinning at 2 rad/s.
    plant.SetFreeBodyPose(plant_context, body, RigidTransform(p_WO - [0, 0, 1e-3]))
    plant.SetFreeBodySpatialVelocity(
        plant_context, body, SpatialVelocity([0.0, 2.0, 0.0], [0.0, 0.0, -0.1])
    )
    stand_context = stand.GetMyContextFromRoot(context)
    (applied,) = stand.get_output_port().Eval(stand_context)
    mass = body.default_mass()
    damping = 2.0 * np.sqrt(300.0 * mass)  # critical
    np.testing.assert_allclose(
        applied.F_Bq_W.translational(),
        [0.0, 0.0, mass * 9.81 + 300.0 * 1e-3 + damping * 0.1],
        rtol=1e-12,
    )
    inertia = 0.4 * mass * object_def("small_sphere").size[0] ** 2  # solid sphere
    np.testing.assert_allclose(
        applied.F_Bq_W.rotational(),
        [0.0, -inertia * 2.0 / 0.02, 0.0],
        rtol=1e-9,
    )
    context.SetTime(1.0)
    assert stand.get_output_port().Eval(stand_context) == []  # released


def test_object_support_config_loads_from_yaml_and_names_a_bad_field():
    from pydrake.common.yaml import yaml_load_typed

    config = yaml_load_typed(
        schema=ObjectSupportConfig,
        data="release_time: 0.5\nhold_stiffness: 300.0\n"
        "disturbances: [{force: [0.0, 1.0, 0.0], start: 0.1, end: 0.2}]\n",
    )
    assert (config.release_time, config.hold_stiffness) == (0.5, 300.0)
    assert config.disturbances[0].force == [0.0, 1.0, 0.0]
    plant = MultibodyPlant(1e-3)
    instance = models.add_object(plant, "small_sphere")
    plant.Finalize()
    body = plant.GetBodyByName("small_sphere", instance)
    stand = ObjectSupport(config, plant=plant, body_index=body.index())
    mass = body.default_mass()
    np.testing.assert_allclose(stand.force_at(0.15), [0.0, 1.0, 9.81 * mass])
    np.testing.assert_allclose(stand.force_at(0.3), [0.0, 0.0, 9.81 * mass])
    np.testing.assert_allclose(stand.force_at(0.6), [0.0, 0.0, 0.0])
    # The system keeps a copy: the caller's config changes no built system.
    config.release_time = 0.0
    assert stand.config.release_time == 0.5
    for field, value, words in [
        ("hold_stiffness", -1.0, r"hold_stiffness must be >= 0 \(N/m\), got -1.0"),
        ("rotation_time_constant", 0.0, "rotation_time_constant must be > 0"),
        ("release_period", float("nan"), "release_period must be > 0"),
        ("release_time", float("nan"), "release_time must be a time"),
    ]:
        bad = ObjectSupportConfig(**{field: value})
        with pytest.raises(ValueError, match=words):
            ObjectSupport(bad, plant=plant, body_index=body.index())
    with pytest.raises(ValueError, match=r"disturbances\[0\].force"):
        ObjectSupport(
            ObjectSupportConfig(disturbances=[Disturbance(force=[1.0, 2.0])]),
            plant=plant,
            body_index=body.index(),
        )
    with pytest.raises(TypeError, match="config must be an ObjectSupportConfig"):
        ObjectSupport(plant=plant, body_index=body.index(), config=None)


# The lateral plate is not held at the placement rule's stand: there no
# posture of the hand, with 3 synergies or 9 motors, puts the thumb's and
# the index's contacts within mu t of each other across the plate (6.32 mm
# at best against 1.61-2.29 mm: benchmarks/investigations/ficuciello_lateral_pinch.py,
# benchmarks/ficuciello_table2_results.md).
HELD_GRASPS = [n for n in scenarios.scenario_names() if n != "lateral"]


@pytest.mark.parametrize("name", HELD_GRASPS)
def test_each_grasp_type_is_held(name):
    """Closed with the quality gradient, each grasp but the lateral holds its
    object for 0.5 s (the short run's end) after the stand is removed (once
    every employed finger froze, or at support_release_time)."""
    result = _run(name)
    scenario = result.scenario
    t, state = result.logs["object_state"]
    released = result.metrics["release_time_s"]
    assert result.metrics["release_rule"] in ("all_frozen", "timeout")
    assert released <= scenario.support_release_time + 1e-9
    # The lock goes at the end of the plant step that latched the release
    # (a time-out too), and the run stops once the hold is over, or at its
    # end.
    dt = scenario.plant_config.time_step
    off = result.metrics["weld_off_time_s"]
    assert off == pytest.approx(released + dt, abs=1e-9)
    assert result.metrics["simulated_s"] == pytest.approx(
        min(released + scenario.hold_duration, scenario.duration), abs=dt + 1e-9
    )
    release = np.searchsorted(t, released)
    assert t[-1] >= released + 0.5 - 1e-9
    motion = np.linalg.norm(state[release:, 4:7] - state[release, 4:7], axis=1)
    assert motion.max() < 0.01
    _, forces = result.logs["finger_forces"]
    assert np.count_nonzero(forces[-1] > 0.05) >= 2
    metrics = result.metrics
    assert metrics["held"]
    # The thumb opposes at least one finger (the precision and lateral
    # grasps: the index).
    fingers = set(metrics["fingers_in_contact"])
    assert "thumb" in fingers and len(fingers) >= 2
    if scenario.grasp_type in ("bipodal", "tripodal", "lateral"):
        assert "index" in fingers
    assert metrics["v_star"] is not None and metrics["v_star"] > 0
    # The hand closed: some motor reached its current threshold.
    assert any(f is not None for f in metrics["freeze_times_s"])


def test_cylinder_references_stop_once_currents_exceed_thresholds():
    result = _run("cylinder_five_finger", log_period=1e-3)
    t, frozen = result.logs["frozen"]
    _, references = result.logs["motor_references"]
    _, set_points = result.logs["motor_set_points"]
    _, currents = result.logs["motor_currents"]
    thresholds = (
        result.scenario.clik.threshold_fraction * motor_model.S5FH_CURRENT_LIMITS
    )
    frozen_motors = np.flatnonzero(frozen[-1] > 0.5)
    # Thumb flexion (m2) and at least two more motors freeze on the can.
    assert 1 in frozen_motors and len(frozen_motors) >= 3
    for k in range(9):
        if k not in frozen_motors:
            assert np.all(frozen[:, k] == 0)
            continue
        first = int(np.argmax(frozen[:, k] > 0.5))
        assert t[first] < result.scenario.support_release_time
        # The current crosses its threshold within the last few ticks before
        # the freeze (the logged current and the CLIK's reading of it are
        # sampled a step apart, and the contact current chatters by ~10%
        # from tick to tick), and not earlier.
        before = max(first - _FREEZE_LAG_TICKS, 0)
        assert np.any(np.abs(currents[before : first + 1, k]) > thresholds[k])
        assert np.all(np.abs(currents[:before, k]) <= thresholds[k])
        # The reference moved before, and stops from then on: the CLIK's
        # and, one tick later, the set point applied to the servo.
        assert np.ptp(references[:first, k]) > 0
        assert np.ptp(references[first:, k]) == 0
        assert np.ptp(set_points[first + 1 :, k]) == 0


def test_final_contacts_are_one_per_patch():
    for contact_list in (_run("cylinder_five_finger", log_period=1e-3).contacts,):
        assert contact_list
        for i, a in enumerate(contact_list):
            assert np.linalg.norm(a.normal) == pytest.approx(1.0)
            assert a.jacobian.shape == (3, len(SPEC.joint_names))
            for b in contact_list[i + 1 :]:
                if a.body == b.body:
                    gap = np.linalg.norm(a.point - b.point)
                    assert gap >= measurement.CONTACT_MERGE_DISTANCE


def test_contact_quality_agrees_with_the_controllers_model():
    """Fingertip contacts with normals towards their centroid give the
    controller's V* (grasp_quality.synergy_quality), computed independently."""
    S_s, m_bar, _ = grasp_library.load_s5fh_synergies()
    entry = placement.preshape_for(
        grasp_setup(scenarios.load_grasp_scenario("tripodal"))
    )
    employed = np.array([f in entry.fingers for f in SPEC.fingers])
    sigma = np.asarray(entry.sigma) + [0.05, -0.02, 0.03]
    weight = np.array([0.0, 0.0, 0.3])
    kinematics = synergy_clik.S5fhKinematics(SPEC)
    expected = grasp_quality.synergy_quality(
        sigma,
        kinematics=kinematics,
        S_s=S_s,
        motor_mean=m_bar,
        employed=employed,
        model=grasp_quality.GraspQualityModel(object_weight=tuple(weight)),
    ).v_star
    m = S_s @ sigma + m_bar
    kinematics.set_motors(m)
    tips = kinematics.tips()[employed].copy()
    J = kinematics.joint_jacobian().reshape(5, 3, -1)[employed]
    center = tips.mean(axis=0)
    contacts = [
        measurement.GraspContact(
            body="tip",
            finger=f,
            point=tips[i],
            normal=(center - tips[i]) / np.linalg.norm(center - tips[i]),
            force=np.zeros(3),
            jacobian=J[i],
        )
        for i, f in enumerate(np.flatnonzero(employed))
    ]
    quality = measurement.contact_quality(contacts, center, weight, SPEC.S_m @ S_s)
    assert quality.v_star == pytest.approx(expected, rel=1e-6)
    model = measurement.fingertip_model_quality(m, employed, S_s, weight)
    assert model.v_star == pytest.approx(expected, rel=1e-6)
    assert (
        measurement.contact_quality(contacts[:1], center, weight, SPEC.S_m @ S_s)
        is None
    )


def test_table2_json_rows_have_the_documented_fields(tmp_path, capsys):
    path = tmp_path / "t2.json"
    argv = ["table2", "--grasps", "bipodal", "--laws", "centroid_quality"]
    assert cli.main([*argv, "--json", str(path)]) == 0
    out = capsys.readouterr().out
    assert "bipodal" in out and "centroid_quality" in out and "V*" in out
    rows = json.loads(path.read_text())["rows"]
    assert len(rows) == 1
    row = rows[0]
    assert set(table2_app.ROW_FIELDS) <= set(row)
    assert row["scenario"] == "bipodal" and row["trial"] == 0
    assert row["grasp"] == "bipodal" and row["law"] == "centroid_quality"
    assert isinstance(row["held"], bool) and row["held"]
    assert isinstance(row["v_star"], float) and row["v_star"] > 0
    assert row["area_mm2"] is None and row["contact_polygon_area_m2"] is None
    # The centre lies within the sphere's radius of the thumb-index line.
    scenario = scenarios.load_grasp_scenario("bipodal")
    radius = object_def("small_sphere").size[0] * scenario.object.scale
    assert 0 <= row["line_distance_mm"] < 1e3 * radius
    assert 0 <= row["center_to_thumb_index_line_m"] < radius


def test_bad_inputs_fail_before_any_simulation(monkeypatch, capsys):
    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated despite a bad input")

    monkeypatch.setattr(grasp_run, "run_grasp", no_simulation)
    assert cli.main(["table2", "--grasps", "bipodal", "no_such_grasp"]) == 2
    error = capsys.readouterr().err
    assert "unknown S5FH grasp scenario 'no_such_grasp'" in error
    assert "bipodal" in error and "lateral" in error
    assert cli.main(["table2", "--grasps", "bipodal", "--laws", "fast"]) == 2
    assert "--laws must name laws of" in capsys.readouterr().err
    with pytest.raises(ValueError, match="law must be one of"):
        scenarios.load_grasp_scenario("bipodal", "fast")
    for field, value, bounds in (
        ("--trials", "0", "[1, 1000]"),
        ("--trials", "2.5", "[1, 1000]"),
        ("--seed", "-1", "[0, 4294967295]"),
        ("--seed", "x", "[0, 4294967295]"),
        ("--workers", "0", "[1, 64]"),
    ):
        argv = ["table2", "--grasps", "bipodal", field, value]
        assert cli.main(argv) == 2
        error = capsys.readouterr().err.strip().splitlines()
        assert error == [
            f"drake-synergy table2: error: {field} must be an integer in "
            f"{bounds}, got {value!r}"
        ]


@pytest.mark.parametrize(
    "field, value, words",
    [
        ("clik.alpha_q", 0.01, "clik.alpha_q must be <= 0"),
        ("object.name", "teapot", "object.name must be one of"),
        ("support_release_time", "duration", "support_release_time must be in"),
        ("clik.quality_contacts", "model", "clik.quality_contacts must be one of"),
        ("hold", "posture", "hold must be one of"),
    ],
)
def test_invalid_scenario_fields_are_named(field, value, words):
    scenario = scenarios.load_grasp_scenario("bipodal")
    *parents, name = field.split(".")
    owner = scenario
    for parent in parents:
        owner = getattr(owner, parent)
    setattr(owner, name, scenario.duration if value == "duration" else value)
    with pytest.raises(ValueError, match=words):
        scenarios.validate(scenario)


def test_object_inside_the_start_posture_is_rejected():
    scenario = scenarios.load_grasp_scenario("bipodal")
    scenario.object.position_in_palm = [0.025, 0.199, 0.006]  # the open index tip
    with pytest.raises(ValueError, match="inside the hand's index_dip_link"):
        grasp_run.run_grasp(scenario)


def test_recorded_actuation_replays_the_closed_loop():
    from drake_synergy.benchmarks import bench_s5fh_closed_loop as bench

    scenario = scenarios.load_grasp_scenario("tripodal", "centroid")
    scenario.duration, scenario.support_release_time = 0.2, 0.1
    plain = grasp_run.run_grasp(scenario)
    run = grasp_run.run_grasp(scenario, record_actuation=True)
    assert plain.metrics["v_star"] == run.metrics["v_star"]
    times, u = run.logs["actuation"]
    np.testing.assert_allclose(times, 1e-3 * np.arange(201), atol=1e-12)
    _, x_replay = bench.replay(scenario, times, u.T, run.metrics)
    np.testing.assert_array_equal(x_replay, run.logs["object_state"][1][-1])


def test_lateral_pinch_offset_at_the_stand_and_without_the_plate():
    from drake_synergy.experiments.ficuciello import syngrasp_measure
    from drake_synergy.grasp import shape_measures
    from drake_synergy.s5fh import object_quality

    scenario = scenarios.load_grasp_scenario("lateral", "centroid_quality")
    start = grasp_plant.grasp_start(scenario)
    obj = placement.object_model(grasp_setup(scenario).object, start.p_PO)
    m = placement.preshape_motors(start.entry, start.S_s, start.m_bar)
    kinematics = synergy_clik.S5fhKinematics()
    row = syngrasp_measure.syngrasp_measure(
        m, obj, start.employed, start.S_s, "lateral", kinematics=kinematics
    )
    thumb, index = object_quality.ObjectContactModel(kinematics).contacts(
        m, obj, [0, 1]
    )
    # Thumb pad and index side on the plate's two faces (normals opposed),
    # offset along the faces: the measure is that distance.
    assert thumb.normal @ index.normal < -0.99
    line = index.object_point - thumb.object_point
    along = line - (line @ thumb.normal) * thumb.normal
    assert row["pinch_offset_mm"] == pytest.approx(1e3 * np.linalg.norm(along))
    assert row["pinch_offset_mm"] == pytest.approx(
        1e3
        * shape_measures.pinch_offset(
            thumb.object_point, -index.normal, index.object_point
        )
    )
    # The pre-shape at the stand: wider than any friction cone allows
    # (mu t <= 2.3 mm for the 2.29 mm plate).
    assert row["pinch_offset_mm"] > 1e3 * obj.size[2]
    assert row["area_mm2"] is None and row["line_distance_mm"] is None
    # A plate out of the hand has no pinch.
    away = placement.object_model(
        grasp_setup(scenario).object, start.p_PO + [0.0, 0.0, 0.1]
    )
    row = syngrasp_measure.syngrasp_measure(
        m, away, start.employed, start.S_s, "lateral", kinematics=kinematics
    )
    assert row["pinch_offset_mm"] is None


def test_a_weld_stand_latches_its_own_release():
    """With a weld (the stand applies the support force until its latch),
    ObjectSupport applies the release rule itself; the weld goes one plant
    step after the latch, as the lock does."""
    scenario = scenarios.load_grasp_scenario("bipodal", "centroid")
    scenario.support_kind = "weld"
    scenario.duration = SHORT_DURATION
    result = grasp_run.run_grasp(scenario)
    released = result.metrics["release_time_s"]
    assert result.metrics["release_rule"] in ("all_frozen", "timeout")
    assert released <= scenario.support_release_time + 1e-9
    dt = scenario.plant_config.time_step
    assert result.metrics["weld_off_time_s"] == pytest.approx(released + dt, abs=1e-9)
    # The rule it applied: every employed finger had a frozen motor, or the
    # time-out.
    t, frozen = result.logs["frozen"]
    k = int(np.searchsorted(t, released - 1e-9))
    groups = [(0, 1), (2, 3)]  # thumb, index
    assert result.metrics["release_rule"] == "timeout" or all(
        frozen[k][list(g)].max() > 0.5 for g in groups
    )
