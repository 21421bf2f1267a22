"""A Drake user's first hour, the outputs: the synergies
command's folder and diff, table2's self-explaining table, the replay's
translucent object and s-IPC overlay on top."""

import argparse

import pytest

from drake_synergy import replay
from drake_synergy.apps import main as cli
from drake_synergy.apps import synergies_app, table2_app
from drake_synergy.experiments.salvietti import scenarios
from drake_synergy.hands import models


def test_synergies_writes_to_the_current_folder_by_default(tmp_path):
    parser = cli.make_parser()
    args = parser.parse_args(["synergies", "paradigmatic"])
    assert args.output_dir == "."
    # The diff against the shipped data: identical, then one changed line.
    shipped = synergies_app.package_data_folder()
    name = "paradigmatic_mean.csv"
    copy = tmp_path / name
    copy.write_text((shipped / name).read_text())
    (line,) = synergies_app.describe_differences([copy])
    assert line.startswith(f"{name}: identical to the shipped")
    rows = copy.read_text().splitlines()
    rows[1] = rows[1] + "9"
    copy.write_text("\n".join(rows) + "\n")
    lines = synergies_app.describe_differences([copy])
    assert lines[0].startswith(f"{name}: 1 of {len(rows)} lines differ")
    assert lines[1].startswith("  - ") and lines[2] == f"  + {rows[1]}"
    with pytest.raises(ValueError, match="--output-dir"):
        synergies_app.run(argparse.Namespace(which="s5fh", output_dir=str(copy)))


def _row(**fields):
    """A Table II row of the JSON contract (apps.table2_app.ROW_FIELDS)."""
    row = {
        "scenario": "tripodal",
        "law": "centroid",
        "v_star": 0.191,
        "branch": "feasible",
        "margin_n": 2.4,
        "held": True,
        "fingers_in_contact": ["index", "thumb"],
        "area_mm2": 42.0,
        "line_distance_mm": None,
        "v_star_contacts": 0.2,
        "release_rule": "all_frozen",
    }
    row.update(fields)
    return row


def test_table2_table_explains_itself(capsys):
    table2_app.print_table(
        [
            _row(),
            _row(
                fingers_in_contact=["index", "middle", "thumb"],
                area_mm2=150.0,
                branch="violated",
                margin_n=-0.8,
                v_star=3.2e7,
            ),
            _row(
                scenario="bipodal",
                v_star=None,
                branch=None,
                margin_n=None,
                area_mm2=None,
                line_distance_mm=2.5,
            ),
        ]
    )
    lines = capsys.readouterr().out.splitlines()
    # Every line fits a 100-column terminal, the legend included.
    assert max(map(len, lines)) <= table2_app.LINE_WIDTH == 100
    header = lines[0]
    for column in ("V* 1/N^2", "regime", "margin N", "touching", "shape"):
        assert column in header
    assert "V* Drake" in header and "release" in header
    # A line per grasp, under it a line per law.
    assert lines[2] == "tripodal" and lines[5] == "bipodal"
    tripod_without_middle, tripod, bipodal = lines[3], lines[4], lines[6]
    assert tripod_without_middle.startswith("  centroid ")
    # No middle finger: no triangle, "–" instead of an area; the fingers
    # by initial, in hand order (thumb, index, middle, ring, little).
    assert "feasible" in tripod_without_middle
    assert " TI··· " in tripod_without_middle
    assert " area – " in tripod_without_middle
    assert "violated" in tripod and " TIM·· " in tripod
    assert " area 150.0 mm2 " in tripod
    assert bipodal.split()[1] == "-"  # no V* with < 2 contacts
    assert " line 2.50 mm " in bipodal and "pinch" not in bipodal
    legend = " ".join(lines[8:])
    assert lines[7] == "" and legend.startswith("V*") and "force-closure cost" in legend
    assert "1/N^2" in legend and "–" in legend
    assert "feasible" in legend and "violated" in legend and "Little" in legend


def test_table2_legend_wraps_under_a_hanging_indent():
    lines = table2_app.format_legend((("V*", "word " * 40), ("held", "short")), 30)
    assert lines[0].startswith("V*    word") and lines[1].startswith("      word")
    assert lines[-1] == "held  short" and max(map(len, lines)) <= 30


class _RecordingMeshcat:
    """A Meshcat that records the SetProperty calls made on it."""

    def __init__(self):
        self.meshcat = replay.make_meshcat()
        self.properties = {}

    def __getattr__(self, name):
        return getattr(self.meshcat, name)

    def SetProperty(self, path, name, value, *args):
        self.properties[(path, name)] = value
        return self.meshcat.SetProperty(path, name, value, *args)


def test_replay_draws_the_object_translucent_and_the_overlay_on_top(monkeypatch):
    from drake_synergy.experiments.salvietti.diagram import make_diagram
    from drake_synergy.systems.replay_overlay import ReplayOverlay

    hidden = []
    real_hide = replay.hide_world_axes
    monkeypatch.setattr(
        replay, "hide_world_axes", lambda m: (hidden.append(m), real_hide(m))
    )

    def ball_alpha(opaque):
        scenario = scenarios.load_scenario("sipc_ball_grasp")
        scenario.visualization.opaque_object = opaque
        built = make_diagram(scenario, replay.make_meshcat())
        inspector = built.scene_graph.model_inspector()
        (geometry,) = built.plant.GetVisualGeometriesForBody(built.object_body)
        properties = inspector.GetIllustrationProperties(geometry)
        return properties.GetProperty("phong", "diffuse").a()

    assert ball_alpha(False) == pytest.approx(replay.OBJECT_ALPHA)
    assert ball_alpha(True) == 1.0
    # Every replay hides the world triad (whose axis line cut the hand).
    assert len(hidden) == 2
    recording = _RecordingMeshcat()
    replay.hide_world_axes(recording)
    assert recording.properties[("/Axes", "visible")] is False
    # The s-IPC frames and springs skip the depth test: drawn over the object.
    from pydrake.math import RigidTransform

    ReplayOverlay(
        meshcat=recording,
        X_WH=RigidTransform(),
        hand=models.hand_spec("dlr_hand_ii"),
        X_WP=RigidTransform(),
        period=0.1,
    )
    on_top = {
        path.split("/")[-2] if "spring" in path else path.split("/")[-3]
        for (path, name), value in recording.properties.items()
        if name == "material.depthTest" and value is False
    }
    assert on_top == {"X_WO", "X_WO_desired", "spring0", "spring1", "spring2",
                      "spring3"}  # fmt: skip
