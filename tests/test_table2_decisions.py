"""Table II's stated rules: the stand placed by the depth rule, the controller
descending the V that is measured, the measure's contact sets, the paired
comparison under each measure and the reachable bounds."""

import json

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_synergy.apps import table2_app
from drake_synergy.experiments.ficuciello import (
    grasp_plant,
    placement,
    scenarios,
    trials,
)
from drake_synergy.experiments.ficuciello.grasp_setup import grasp_object, grasp_setup
from drake_synergy.experiments.ficuciello.syngrasp_measure import (
    TOUCH_GAP,
    syngrasp_measure,
)
from drake_synergy.hands import models
from drake_synergy.hands.object_definitions import object_def
from drake_synergy.s5fh import motor_model, object_quality, pad_quality
from drake_synergy.s5fh.grasp_quality import GraspQualityModel
from drake_synergy.s5fh.synergy_clik import S5fhKinematics
from drake_synergy.systems.s5fh_clik_config import S5fhClikConfig
from drake_synergy.systems.s5fh_synergy_clik import S5fhSynergyClik

SPEC = models.hand_spec("schunk_s5fh")


# --- the placement rule --------------------------------------------------------


@pytest.mark.parametrize("name", scenarios.scenario_names())
def test_every_shipped_grasp_meets_the_placement_rule(name):
    """Every employed fingertip sphere of the pre-shape x_d lies inside the
    object by a depth in the stated range, recomputed here from the tips and
    the object's closed-form distance; the open hand is clear of the object;
    a translation was enough (the object keeps its scenario orientation)."""
    scenario = scenarios.load_grasp_scenario(name)
    start = grasp_plant.grasp_start(scenario)
    low, high = scenario.object.preshape_depth_range
    tips = np.asarray(start.entry.x_d).reshape(5, 3)
    rows = [SPEC.finger_index(f) for f in start.entry.fingers]
    obj = placement.object_model(grasp_setup(scenario).object, start.p_PO, start.R_PO)
    from drake_synergy.s5fh.object_geometry import object_signed_distances

    depths = placement.TIP_RADIUS - object_signed_distances(obj, tips[rows])
    assert list(start.preshape_depths) == list(start.entry.fingers)
    np.testing.assert_allclose(list(start.preshape_depths.values()), depths, atol=1e-9)
    assert np.all(depths >= low - placement.RULE_TOLERANCE), depths
    assert np.all(depths <= high + placement.RULE_TOLERANCE), depths
    gaps = placement.HandObjectGeometry(grasp_object(scenario.object)).distances(
        start.m_start, start.p_PO, R_PO=start.R_PO
    )
    assert min(gaps.values()) >= placement.START_CLEARANCE - placement.RULE_TOLERANCE
    np.testing.assert_allclose(start.R_PO, grasp_object(scenario.object).R0, atol=1e-12)


def test_bipodal_placement_by_hand():
    """Two fingertips on a sphere farther apart than two middle depths allow:
    the least squares puts the centre at their midpoint (up to the weak pull
    towards their centroid, which is the same point), both tips at the depth
    R + r - D/2 (closed form)."""
    scenario = scenarios.load_grasp_scenario("bipodal")
    entry = placement.preshape_for(grasp_setup(scenario))
    tips = np.asarray(entry.x_d).reshape(5, 3)
    thumb, index = tips[0], tips[1]
    R = object_def("small_sphere").size[0] * scenario.object.scale
    D = np.linalg.norm(index - thumb)
    low, high = scenario.object.preshape_depth_range
    depth = R + scenarios.TIP_RADIUS - D / 2
    assert low <= depth < (low + high) / 2  # the case this test is about
    pose = placement.stand_pose(grasp_setup(scenario), entry)
    np.testing.assert_allclose(pose.p_PO, (thumb + index) / 2, atol=1e-7)
    for value in pose.depths.values():
        assert value == pytest.approx(depth, abs=1e-7)


def test_an_unmeetable_depth_range_is_refused_with_the_depths():
    scenario = scenarios.load_grasp_scenario("sphere_five_finger")
    scenario.object.preshape_depth_range = [0.0058, 0.006]
    with pytest.raises(ValueError, match=r"object.preshape_depth_range: no stand"):
        placement.stand_pose(grasp_setup(scenario))
    scenario.object.preshape_depth_range = [0.006, 0.002]
    with pytest.raises(ValueError, match="object.preshape_depth_range must be"):
        scenarios.validate(scenario)


def test_perturbed_trials_keep_the_nominal_stand_and_pre_shape():
    """§V: the objects stand "always ... in the same position": a trial
    moves and resizes the object from the nominal stand pose."""
    nominal = scenarios.load_grasp_scenario("tripodal")
    pose = placement.stand_pose(grasp_setup(nominal))
    perturbation = trials.draw_perturbation(1, 3)
    scenario = trials.perturbed_scenario("tripodal", "centroid", perturbation)
    assert scenario.preshape_task == placement.preshape_for(grasp_setup(nominal)).task
    np.testing.assert_allclose(scenario.object.position_in_palm, pose.p_PO)
    start = grasp_plant.grasp_start(scenario)
    np.testing.assert_allclose(start.p_PO, pose.p_PO + perturbation.offset, atol=1e-12)
    np.testing.assert_allclose(start.R_PO, pose.R_PO, atol=1e-9)
    assert scenario.object.scale == pytest.approx(
        nominal.object.scale * perturbation.scale
    )


# --- the controller descends the V that is measured ----------------------------


def _clik_quality(start, obj, m, currents, contacts):
    """The CLIK's ``quality`` output after its first gradient refresh, the
    motors held at m and the currents at ``currents``."""
    builder = DiagramBuilder()
    clik = builder.AddSystem(
        S5fhSynergyClik(
            S5fhClikConfig(
                k=3000.0,
                alpha_c=0.01,
                alpha_q=-0.02,
                quality_period=0.02,
                quality_contacts=contacts,
            ),
            synergies_S_s=start.S_s,
            motor_mean=start.m_bar,
            x_d=np.asarray(start.entry.x_d),
            employed=start.employed,
            object_weight=np.zeros(3),
            object_model=obj,
        )
    )
    for port, value in (("motor_positions", m), ("motor_currents", currents)):
        source = builder.AddSystem(ConstantVectorSource(value))
        builder.Connect(source.get_output_port(), clik.GetInputPort(port))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.010)  # 7 evaluations: the first refresh is done
    context = clik.GetMyContextFromRoot(simulator.get_context())
    frozen = clik.GetOutputPort("frozen").Eval(context)
    return float(clik.GetOutputPort("quality").Eval(context)[0]), frozen


@pytest.mark.parametrize("frozen_motor", [None, 1])
def test_the_object_controllers_v_is_table_iis_measure(frozen_motor):
    """At the same motors and object pose the CLIK's V ("object" contacts)
    equals Table II's V* (syngrasp_measure: E_s = E S_m S_s, w = 0), also
    with a motor frozen (the freeze enters J_hms, not E_s)."""
    scenario = scenarios.load_grasp_scenario("tripodal", "centroid_quality")
    start = grasp_plant.grasp_start(scenario)
    obj = placement.object_model(grasp_setup(scenario).object, start.p_PO, start.R_PO)
    m = placement.preshape_motors(start.entry, start.S_s, start.m_bar)
    currents = np.zeros(9)
    if frozen_motor is not None:
        currents[frozen_motor] = motor_model.S5FH_CURRENT_LIMITS[frozen_motor]
    v, frozen = _clik_quality(start, obj, m, currents, "object")
    assert bool(frozen[1]) == (frozen_motor == 1)
    measured = syngrasp_measure(m, obj, start.employed, start.S_s, "tripodal")
    assert v == pytest.approx(measured["v_star"], rel=1e-6)


def test_the_pads_controllers_v_is_the_pads_model_at_the_measured_motors():
    scenario = scenarios.load_grasp_scenario("sphere_five_finger", "centroid_quality")
    start = grasp_plant.grasp_start(scenario)
    m = placement.preshape_motors(start.entry, start.S_s, start.m_bar)
    currents = np.zeros(9)
    currents[4] = motor_model.S5FH_CURRENT_LIMITS[4]
    v, frozen = _clik_quality(start, None, m, currents, "pads")
    assert frozen[4] == 1.0
    model = pad_quality.PadQualityModel(S5fhKinematics(), start.S_s, start.employed)
    assert v == pytest.approx(model.quality(m, np.ones(9, bool)).v_star, rel=1e-6)


# --- the measure's contact sets --------------------------------------------------


def test_v_star_touching_keeps_the_fingers_within_half_a_millimetre():
    """V* over the employed fingers whose closest points lie within
    TOUCH_GAP of the object model, recomputed from the contacts; a finger
    farther off is left out, and it changes V*."""
    scenario = scenarios.load_grasp_scenario("tripodal")
    start = grasp_plant.grasp_start(scenario)
    m = placement.preshape_motors(start.entry, start.S_s, start.m_bar)
    kinematics = S5fhKinematics()
    fingers = np.flatnonzero(start.employed)
    S = kinematics.S_m @ start.S_s
    model = GraspQualityModel()
    found = None
    # Move the ball until some, not all, of the three fingers touch it.
    for step in np.linspace(0.0, 0.008, 33):
        for axis in np.eye(3):
            obj = placement.object_model(
                grasp_setup(scenario).object, start.p_PO + step * axis, start.R_PO
            )
            contacts = object_quality.ObjectContactModel(kinematics).contacts(
                m, obj, fingers
            )
            touching = [c for c in contacts if c.distance <= TOUCH_GAP]
            if len(touching) == 2:
                found = obj, contacts, touching
                break
        if found:
            break
    assert found is not None
    obj, contacts, touching = found
    measured = syngrasp_measure(m, obj, start.employed, start.S_s, "tripodal")
    expected = object_quality.grasp_quality(touching, obj.p_PO, S, np.zeros(6), model)
    assert measured["v_star_touching"] == pytest.approx(expected.v_star, rel=1e-9)
    assert measured["fingers_touching_model"] == [int(c.finger) for c in touching]
    everyone = object_quality.grasp_quality(contacts, obj.p_PO, S, np.zeros(6), model)
    assert measured["v_star"] == pytest.approx(everyone.v_star, rel=1e-9)
    assert measured["v_star_touching"] != pytest.approx(measured["v_star"], rel=1e-3)
    # Fewer than two touching: no V*.
    far = placement.object_model(
        grasp_setup(scenario).object, start.p_PO + [0.1, 0.1, 0.1], start.R_PO
    )
    assert (
        syngrasp_measure(m, far, start.employed, start.S_s, "tripodal")[
            "v_star_touching"
        ]
        is None
    )


# --- the paired comparison under each measure --------------------------------------


def _row(law, trial, v, touching, contacts, held, n_touching=2):
    return {
        "scenario": "bipodal",
        "grasp": "bipodal",
        "law": law,
        "trial": trial,
        "v_star": v,
        "v_star_touching": touching,
        "v_star_contacts": contacts,
        "held": held,
        "branch": "feasible",
        "employed": ["thumb", "index"],
        "employed_in_contact": ["thumb", "index"],
        "employed_in_contact_at_release": ["thumb", "index"],
        "fingers_touching_employed": n_touching,
        "release_rule": "all_frozen",
        "closing_displacement_mm": 0.0,
        "v_star_bound_subspace": 0.05,
    }


def test_summary_pairs_every_measure_and_the_held_counts(capsys):
    rows = [
        _row("centroid", 0, 4.0, 1.0, None, True),
        _row("centroid_quality", 0, 2.0, 2.0, 3.0, True),
        _row("centroid", 1, 3.0, 6.0, 5.0, False, n_touching=1),
        _row("centroid_quality", 1, 1.0, 3.0, 1.0, True),
        _row("centroid", 2, 1.0, None, 2.0, True),
        _row("centroid_quality", 2, 2.0, None, 4.0, False),
    ]
    (entry,) = trials.summarize(rows)
    measures = entry["measures"]
    # V*: ratios 2, 3, 0.5 -> two wins of three.
    assert measures["v_star"]["gradient_wins"] == 2
    assert measures["v_star"]["ratio"]["median"] == 2.0
    # Touching: ratios 0.5, 2 (trial 2 has none) -> one win of two.
    assert measures["v_star_touching"] == {
        "ratio": {"median": 1.25, "q25": 0.875, "q75": 1.625},
        "gradient_wins": 1,
        "pairs": 2,
    }
    # Drake's contacts: ratios 5, 0.5 (trial 0 has none under the centroid).
    assert measures["v_star_contacts"]["pairs"] == 2
    assert measures["v_star_contacts"]["gradient_wins"] == 1
    assert entry["held_pairs"] == {"gradient_only": 1, "centroid_only": 1, "both": 1}
    assert entry["laws"]["centroid"]["all_employed_touching"] == 2
    assert entry["laws"]["centroid_quality"]["all_employed_touching"] == 3
    assert entry["v_star_bound_subspace"] == 0.05
    table2_app.print_summary([entry])
    lines = capsys.readouterr().out.splitlines()
    assert any(
        "V* touching: gradient lower" in line and " 1/2" in line for line in lines
    )
    assert any("held: by the gradient only 1" in line for line in lines)
    assert any(line.startswith("  reachable V* (3 synergies) 0.05") for line in lines)
    assert max(map(len, lines)) <= table2_app.LINE_WIDTH


def test_bounds_file_is_read_or_refused_in_one_line(tmp_path):
    path = tmp_path / "bounds.json"
    path.write_text(
        json.dumps(
            {
                "settings": {},
                "grasps": {
                    "bipodal": {"v_star_bound_subspace": 0.05},
                    "lateral": {"v_star_bound_subspace": None},
                },
            }
        )
    )
    assert table2_app.read_bounds(path) == {"bipodal": 0.05, "lateral": None}
    path.write_text("{}")
    with pytest.raises(ValueError, match="--bounds: .* is no bound file"):
        table2_app.read_bounds(path)
