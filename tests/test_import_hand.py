"""drake-synergy import-hand: third-party hand models (the Shadow hand's MJCF
of gymnasium-robotics, the Allegro hand's URDF of example-robot-data, read
from their installed wheels) converted into hand descriptions that Drake
loads, and bad input refused in one line before anything is written."""

from __future__ import annotations

import logging
import logging.handlers
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from drake_synergy.apps import main as cli
from drake_synergy.hands.importer import import_hand

sys.path.insert(0, str(Path(__file__).resolve().parent))
import hand_fixtures  # noqa: E402

FIELDS = (
    "name model palm palm_normal finger_direction fingers joints actuated "
    "couplings default_positions open_positions"
).split()


_shadow_model = hand_fixtures.shadow_model
_allegro_model = hand_fixtures.allegro_model


def _imported(tmp_path_factory, model: Path, name: str):
    out = tmp_path_factory.mktemp(name)
    lines: list[str] = []
    return import_hand(model, out, name=name, log=lines.append), lines


@pytest.fixture(scope="module")
def shadow(tmp_path_factory):
    return _imported(tmp_path_factory, _shadow_model(), "shadow_hand")


@pytest.fixture(scope="module")
def allegro(tmp_path_factory):
    return _imported(tmp_path_factory, _allegro_model(), "allegro_hand")


def _load(yaml_path: Path):
    """The converted model as a user loads it: plain Parser, palm welded,
    discrete SAP plant; returns (description, diagram, plant, Drake warnings)."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.framework import DiagramBuilder

    description = yaml.safe_load(yaml_path.read_text())
    handler = logging.handlers.BufferingHandler(capacity=math.inf)  # keeps all
    handler.setLevel(logging.WARNING)
    logging.getLogger("drake").addHandler(handler)
    try:
        builder = DiagramBuilder()
        config = MultibodyPlantConfig(
            time_step=1e-3, discrete_contact_approximation="sap"
        )
        plant, _ = AddMultibodyPlant(config, builder)
        Parser(plant).AddModels(str(yaml_path.parent / description["model"]))
        plant.WeldFrames(
            plant.world_frame(),
            plant.GetFrameByName(description["palm"]),
            RigidTransform(),
        )
        plant.Finalize()
        diagram = builder.Build()
    finally:
        logging.getLogger("drake").removeHandler(handler)
    return description, diagram, plant, [r.getMessage() for r in handler.buffer]


def _load_imported(imported):
    """(import result, its log lines, description, plant) of a hand imported
    by a fixture, loaded as a user does: Drake warns of nothing and the
    description has every field."""
    result, lines = imported
    description, _, plant, warnings = _load(result.yaml_path)
    assert warnings == []
    assert all(field in description for field in FIELDS)
    return result, lines, description, plant


def _efforts(plant) -> dict[str, float]:
    return {
        plant.get_joint_actuator(i).joint().name(): plant.get_joint_actuator(
            i
        ).effort_limit()
        for i in plant.GetJointActuatorIndices()
    }


def test_shadow_hand_imports_with_tendon_couplings(shadow):
    result, lines, description, plant = _load_imported(shadow)
    assert description["palm"] == "robot0:palm"
    fingers = [f["name"] for f in description["fingers"]]
    assert fingers == ["thumb", "index", "middle", "ring", "little"]
    assert description["fingers"][0]["tip_body"] == "robot0:thdistal"
    # The capsule end-cap centre (the site S_thtip sits 1.5 mm past it).
    assert description["fingers"][0]["tip_offset"] == [0.0, 0.0, 0.026]
    # The distal joints follow the middle joints (tendons T_*J1c).
    couplings = {c["follower"]: c for c in description["couplings"]}
    for finger in ("FF", "MF", "RF", "LF"):
        c = couplings[f"robot0:{finger}J0"]
        assert c["leader"] == f"robot0:{finger}J1"
        assert c["multiplier"] == pytest.approx(0.00805 / 0.00705)
    # One actuator per independent joint, its effort limit the force range.
    efforts = _efforts(plant)
    independent = [j for j in description["joints"] if j not in couplings]
    assert sorted(efforts) == sorted(independent) == sorted(description["actuated"])
    assert len(efforts) == 18 and min(efforts.values()) > 0
    assert efforts["robot0:FFJ1"] == pytest.approx(0.7245)
    assert efforts["robot0:THJ4"] == pytest.approx(2.3722)
    # The wrist is cut away, the palm welded: 22 moving joints remain.
    assert len(description["joints"]) == 22 == plant.num_positions()
    assert "robot0:WRJ0" not in description["joints"]
    np.testing.assert_allclose(description["palm_normal"], [0, -1, 0], atol=0.1)
    np.testing.assert_allclose(description["finger_direction"], [0, 0, 1], atol=0.05)
    text = result.yaml_path.read_text()
    assert "Apache-2.0" in text and "# steps:" in text
    assert len(list((result.model_path.parent / "meshes").glob("*.obj"))) == 9
    assert any(line.startswith("guess: palm = robot0:palm") for line in lines)
    assert not [p for p in result.yaml_path.parent.iterdir() if p.name[0] == "."]


def test_shadow_hand_simulates_without_nan(shadow):
    from pydrake.systems.analysis import Simulator

    _, diagram, plant, _ = _load(shadow[0].yaml_path)
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.get_actuation_input_port().FixValue(
        plant_context, np.zeros(plant.num_actuated_dofs())
    )
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(0.2)
    assert np.all(np.isfinite(plant.GetPositionsAndVelocities(plant_context)))


def test_allegro_hand_imports_with_transmissions(allegro):
    result, lines, description, plant = _load_imported(allegro)
    assert description["palm"] == "palm_link"
    assert len(description["fingers"]) == 4
    assert description["fingers"][0]["tip_body"] == "link_15.0_tip"  # the thumb
    assert description["fingers"][0]["contact_radius"] == pytest.approx(0.012)
    efforts = _efforts(plant)
    assert len(efforts) == 16 == len(description["actuated"])
    assert set(efforts.values()) == {15.0}  # the URDF's <limit effort>
    assert description["couplings"] == []
    assert description["open_positions"]["joint_12.0"] == pytest.approx(0.263)
    np.testing.assert_allclose(description["finger_direction"], [0, 0, 1], atol=0.05)
    assert "package://" not in result.model_path.read_text()
    assert any("SimpleTransmission" in line for line in lines)


def test_cli_prints_each_step_and_keeps_mimic_chains(tmp_path, capsys):
    model = hand_fixtures.write_three_finger_urdf(tmp_path)
    out = tmp_path / "out"
    assert cli.main(["import-hand", str(model), "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert any(line.startswith("step: coupling from <mimic>") for line in printed)
    assert any(line.startswith("guess: fingertips = ") for line in printed)
    assert all(line.startswith(("step:", "guess:", "wrote ")) for line in printed)
    description = yaml.safe_load((out / "three_finger_hand.yaml").read_text())
    couplings = {c["follower"]: c for c in description["couplings"]}
    assert couplings["thumb_med"]["offset"] == pytest.approx(0.2)
    assert couplings["thumb_dist"]["leader"] == "thumb_med"  # a chain
    assert [f["name"] for f in description["fingers"]] == ["thumb", "index", "middle"]
    assert description["fingers"][1]["tip_offset"] == pytest.approx([0, 0, 0.025])
    assert description["actuated"] == [
        "thumb_prox",
        "index_prox",
        "index_med",
        "middle_prox",
        "middle_med",
    ]
    # Without --force the outputs are kept; with it they are replaced.
    assert cli.main(["import-hand", str(model), "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert cli.main(["import-hand", str(model), "--out", str(out), "--force"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "three_finger_hand",
        "three_finger_hand.yaml",
    ]


def _bad_inputs(tmp_path: Path) -> list[tuple[list[str], str]]:
    model = hand_fixtures.write_three_finger_urdf(tmp_path)
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'></robot>")
    unknown = tmp_path / "hand.dae"
    unknown.write_text("")
    missing_mesh = tmp_path / "missing_mesh.urdf"
    missing_mesh.write_text(
        model.read_text().replace(
            '<box size="0.08 0.09 0.02"/>', '<mesh filename="no_such_mesh.stl"/>', 1
        )
    )
    return [
        ([str(tmp_path / "no_such.urdf")], "model file not found"),
        ([str(unknown)], "unknown model extension"),
        ([str(broken)], "does not parse"),
        ([str(model), "--palm", "palm"], "candidates"),
        ([str(model), "--fingertips", "index_dist_link,thumb_dist_link"], "3 or more"),
        ([str(model), "--fingertips", "a,b,c"], "candidates"),
        ([str(missing_mesh)], "mesh file not found"),
    ]


def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("untouched")
    for arguments, message in _bad_inputs(tmp_path):
        code = cli.main(["import-hand", *arguments, "--out", str(out)])
        err = capsys.readouterr().err
        assert code == 2, arguments
        assert err.count("\n") == 1 and message in err, (arguments, err)
        assert err.startswith("drake-synergy import-hand: error: ")
        assert [p.name for p in out.iterdir()] == ["keep.txt"], arguments
    fresh = tmp_path / "fresh"
    assert cli.main(["import-hand", str(tmp_path / "broken.urdf"), "--out", str(fresh)])
    assert not fresh.exists()


_MJCF = """<mujoco model="m">
  <compiler angle="radian"/>
  <default><default class="f"><joint range="0 1.5" damping="0.1"/></default></default>
  <worldbody>
    <body name="mount"><geom type="box" size="0.01 0.01 0.01"/>
    <body name="palm" pos="0 0 0.1" childclass="f">
      <joint name="wrist" axis="0 1 0"/>
      <geom type="box" size="0.04 0.01 0.04"/>
      {fingers}
    </body></body>
  </worldbody>
  <equality><joint joint1="f1_dist" joint2="f1_prox" polycoef="0.1 0.5 0 0 0"/>
    <joint joint1="f2_dist" joint2="f2_prox" polycoef="0 1 0.2 0 0"/></equality>
  <actuator><position name="a0" joint="f0_prox" kp="2"/>
    <position name="a1" joint="f1_prox" kp="1" forcerange="-3 3"/></actuator>
</mujoco>"""
_FINGER = """<body name="f{i}_prox" pos="{x} 0 0.04">
  <joint name="f{i}_prox" axis="1 0 0"/>
  <geom type="capsule" size="0.008 0.02" pos="0 0 0.02"/>
  <body name="f{i}_dist" pos="0 0 0.04"><joint name="f{i}_dist" axis="1 0 0"/>
    <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
    <geom type="capsule" size="0.007 0.015" pos="0 0 0.015" mass="0"/>
    <site name="f{i}_tip" pos="0 0 0.03"/></body></body>"""


def test_mjcf_equalities_actuators_and_sites(tmp_path):
    fingers = "".join(_FINGER.format(i=i, x=x) for i, x in enumerate([-0.03, 0, 0.03]))
    model = tmp_path / "small_hand.xml"
    model.write_text(_MJCF.format(fingers=fingers))
    result = import_hand(model, tmp_path / "out", log=lambda line: None)
    description, _, plant, warnings = _load(result.yaml_path)
    assert warnings == [] and description["palm"] == "palm"
    assert description["couplings"] == [
        {"follower": "f1_dist", "leader": "f1_prox", "multiplier": 0.5, "offset": 0.1}
    ]  # the quadratic equality is not converted
    efforts = _efforts(plant)
    assert efforts["f0_prox"] == pytest.approx(3.0)  # kp x range span
    assert efforts["f1_prox"] == pytest.approx(3.0)  # forcerange
    assert efforts["f2_dist"] == pytest.approx(1.0)  # added, stated default
    assert "wrist" not in description["joints"]
    assert description["fingers"][0]["tip_offset"] == [0.0, 0.0, 0.03]
    assert any("mass" in w for w in result.warnings)
    assert any("not linear" in s for s in result.steps)


def test_sdf_model_imports(tmp_path):
    inertia = "<ixx>1e-6</ixx><iyy>1e-6</iyy><izz>1e-6</izz>"
    parts = [
        '<link name="palm"><inertial><mass>0.3</mass><inertia>'
        + inertia
        + '</inertia></inertial><collision name="c"><geometry><box><size>'
        "0.08 0.09 0.02</size></box></geometry></collision></link>"
    ]
    for i, x in enumerate([-0.03, 0.0, 0.03]):
        parts.append(
            f'<link name="f{i}_tip"><pose>{x} 0 0.05 0 0 0</pose><inertial><mass>'
            f"0.02</mass><inertia>{inertia}</inertia></inertial>"
            '<collision name="c"><pose>0 0 0.02 0 0 0</pose><geometry><sphere>'
            "<radius>0.01</radius></sphere></geometry></collision></link>"
            f'<joint name="j{i}" type="revolute"><parent>palm</parent><child>'
            f"f{i}_tip</child><axis><xyz>1 0 0</xyz><limit><lower>0</lower>"
            "<upper>1.5</upper><effort>2</effort></limit></axis></joint>"
        )
    model = tmp_path / "hand.sdf"
    model.write_text(
        f'<sdf version="1.9"><model name="h">{"".join(parts)}</model></sdf>'
    )
    result = import_hand(model, tmp_path / "out", log=lambda line: None)
    description, _, plant, warnings = _load(result.yaml_path)
    assert warnings == [] and set(_efforts(plant).values()) == {2.0}
    assert description["fingers"][0]["tip_offset"] == [0.0, 0.0, 0.02]


def test_a_palm_below_an_arm_and_a_mimic_named_without_its_prefix(tmp_path):
    # The hand hangs on an arm by a fixed joint, and a <mimic> names its
    # leader without the model's prefix (as the Alex humanoid's Ability hands
    # in example-robot-data do): the arm and the palm's joint to it go, the
    # leader is read as the one joint named so.
    text = hand_fixtures.three_finger_urdf()
    text = text.replace('<joint name="index_med"', '<joint name="L_index_med"')
    arm = (
        '<link name="arm"><inertial><mass value="1"/><inertia ixx="1e-3" '
        'iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<joint name="arm_to_hand" type="fixed"><parent link="arm"/>'
        '<child link="base"/></joint>'
    )
    model = tmp_path / "arm_hand.urdf"
    model.write_text(text.replace("</robot>", arm + "</robot>"))
    lines: list[str] = []
    result = import_hand(
        model, tmp_path / "out", name="arm_hand", palm="base", log=lines.append
    )
    description = yaml.safe_load(result.yaml_path.read_text())
    couplings = {c["follower"]: c for c in description["couplings"]}
    assert couplings["index_dist"]["leader"] == "L_index_med"
    assert any("read as L_index_med" in line for line in lines)
    assert "arm_to_hand" not in result.model_path.read_text()
    from drake_synergy.hands import models

    spec = models.load_hand(result.yaml_path)
    assert "L_index_med" in spec.independent_joint_names
