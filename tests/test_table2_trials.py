"""`drake-synergy table2 --trials/--seed/--json/--plots`: the perturbations,
their statistics, the JSON contract of the rows and the figure files."""

import json

import numpy as np
import pytest

from drake_synergy.apps import main as cli
from drake_synergy.apps import table2_app
from drake_synergy.experiments.ficuciello import plots, trials
from drake_synergy.replay_render import chromium_path

# The JSON contract of table2: every row has these keys.
CONTRACT = {
    "grasp": str,
    "law": str,
    "trial": int,
    "v_star": float,
    "v_star_weight": float,
    "v_star_contacts": (float, type(None)),
    "margin_n": float,
    "branch": str,
    "held": bool,
    "fingers_in_contact": list,
    "employed": list,
    "area_mm2": (float, type(None)),
    "line_distance_mm": (float, type(None)),
}


def test_perturbations_are_seeded_and_in_range():
    assert trials.draw_perturbation(1, 0) == trials.Perturbation(0)
    drawn = [trials.draw_perturbation(1, t) for t in range(1, 200)]
    assert drawn == [trials.draw_perturbation(1, t) for t in range(1, 200)]
    assert drawn != [trials.draw_perturbation(2, t) for t in range(1, 200)]
    offsets = np.array([p.offset for p in drawn])
    assert np.abs(offsets).max() <= 0.002 and np.abs(offsets).max() > 0.0019
    scales = [p.scale for p in drawn]
    assert 0.95 <= min(scales) and max(scales) <= 1.05
    friction = [p.friction for p in drawn]
    assert 0.7 <= min(friction) and max(friction) <= 1.0
    # Both laws run the same perturbed scenario.
    a = trials.perturbed_scenario("bipodal", "centroid", drawn[0])
    b = trials.perturbed_scenario("bipodal", "centroid_quality", drawn[0])
    assert a.object == b.object and a.law != b.law


def _row(grasp, law, trial, v, held=True, **extra):
    row = {
        "scenario": grasp,
        "grasp": grasp,
        "law": law,
        "trial": trial,
        "v_star": v,
        "held": held,
        "branch": "feasible",
        "employed": ["thumb", "index"],
        "employed_in_contact": ["thumb", "index"] if held else ["thumb"],
        "release_rule": "all_frozen",
        "closing_displacement_mm": 0.5,
        "area_mm2": None,
        "line_distance_mm": None,
    }
    row.update(extra)
    return row


def test_summary_medians_quartiles_ratios_and_win_rates():
    rows = []
    for trial, (a, b) in enumerate([(4.0, 1.0), (6.0, 2.0), (8.0, 8.0)]):
        rows.append(_row("bipodal", "centroid", trial, a, line_distance_mm=2.0))
        rows.append(
            _row(
                "bipodal",
                "centroid_quality",
                trial,
                b,
                held=trial != 2,
                line_distance_mm=1.0 if trial else 3.0,
            )
        )
    (entry,) = trials.summarize(rows)
    gradient = entry["laws"]["centroid_quality"]
    assert gradient["v_star"] == {"median": 2.0, "q25": 1.5, "q75": 5.0}
    assert gradient["held"] == 2 and gradient["all_employed_in_contact"] == 2
    # Ratios 4, 3, 1: median 3, quartiles 2 and 3.5.
    assert entry["ratio"] == {"median": 3.0, "q25": 2.0, "q75": 3.5}
    assert entry["line_distance_mm_gradient_wins"] == 2 and entry["pairs"] == 3
    # Rows without a measure (older files) count no wins for it.
    assert "pinch_offset_mm_gradient_wins" not in entry


def test_summary_counts_the_grasps_complete_at_the_release(capsys):
    rows = [
        _row(
            "tripodal",
            "centroid",
            trial,
            1.0,
            employed=["thumb", "index", "middle"],
            employed_in_contact=["thumb", "index"],
            employed_in_contact_at_release=at_release,
        )
        for trial, at_release in enumerate(
            [["thumb", "index", "middle"], ["middle", "index", "thumb"], ["thumb"]]
        )
    ]
    summary = trials.summarize(rows)
    (entry,) = summary
    counts = entry["laws"]["centroid"]
    # Every finger pressed at the release in two trials, at the end in none.
    assert counts["all_employed_in_contact_at_release"] == 2
    assert counts["all_employed_in_contact"] == 0
    table2_app.print_summary(summary)
    lines = capsys.readouterr().out.splitlines()
    header, grasp, line = lines[:3]
    assert grasp == "tripodal" and line.startswith("  centroid ")
    assert "allC@rel" in header and " 0/3 " in line and " 2/3 " in line
    assert line.endswith(" frozen 3")
    assert any(
        row.startswith("allC@rel") and "the same just before the stand's release" in row
        for row in lines
    )
    assert max(map(len, lines)) <= table2_app.LINE_WIDTH


def test_summary_fits_100_columns_with_wide_numbers_and_both_release_rules(capsys):
    rows = [
        _row(
            "cylinder_five_finger",
            law,
            trial,
            v_star * (1 + trial),
            release_rule=("all_frozen", "timeout")[trial % 2],
            pinch_offset_mm=1.0 + trial,
        )
        for trial in range(40)
        for law, v_star in (("centroid", 1.3e7), ("centroid_quality", 2.2e-5))
    ]
    table2_app.print_summary(trials.summarize(rows))
    lines = capsys.readouterr().out.splitlines()
    assert "frozen 20, timeout 20" in lines[2]
    assert "e+08" in lines[2] and "0.000" in lines[3]
    assert max(map(len, lines)) <= table2_app.LINE_WIDTH


def test_summary_counts_smaller_lateral_pinch_offsets_as_gradient_wins():
    rows = []
    for trial, (a, b) in enumerate([(15.1, 14.4), (17.4, 16.5), (12.5, 12.5)]):
        rows.append(_row("lateral", "centroid", trial, 1.0, pinch_offset_mm=a))
        rows.append(_row("lateral", "centroid_quality", trial, 1.0, pinch_offset_mm=b))
    (entry,) = trials.summarize(rows)
    # A tie is no win.
    assert entry["pinch_offset_mm_gradient_wins"] == 2 and entry["pairs"] == 3
    assert entry["laws"]["centroid"]["release_rules"] == {"all_frozen": 3}


def test_trials_json_rows_follow_the_contract(tmp_path, capsys):
    path = tmp_path / "rows.json"
    argv = ["table2", "--grasps", "bipodal", "--trials", "2", "--seed", "3"]
    assert cli.main([*argv, "--workers", "1", "--json", str(path)]) == 0
    out = capsys.readouterr()
    assert "ratio V*(centroid)/V*(gradient)" in out.out
    assert "table2" not in out.err  # no progress bar off a terminal
    document = json.loads(path.read_text())
    rows = document["rows"]
    assert len(rows) == 4
    assert {(r["law"], r["trial"]) for r in rows} == {
        (law, t) for law in ("centroid", "centroid_quality") for t in (0, 1)
    }
    for row in rows:
        for key, kind in CONTRACT.items():
            assert isinstance(row[key], kind), (key, row[key])
        assert row["branch"] in ("feasible", "violated")
        assert row["employed"] == ["thumb", "index"]
        assert row["area_mm2"] is None and row["line_distance_mm"] >= 0.0
        assert set(row["employed_in_contact"]) <= set(row["fingers_in_contact"])
    perturbed = [r["perturbation"] for r in rows if r["trial"] == 1]
    assert perturbed[0] == perturbed[1] != trials.draw_perturbation(3, 0).__dict__
    (summary,) = document["summary"]
    assert summary["pairs"] == 2


def test_fig7_freeze_labels_merge_simultaneous_freezes_and_never_overlap():
    # Motors 2 and 4 freeze 0.1 % of the axis apart: one label; motor 6
    # 2 % after them would overlap it, so it goes a row lower.
    labels = plots.freeze_labels([(1.002, 3), (1.0, 1), (1.04, 5), (1.5, 0)], 2.0)
    assert labels == [(1.0, "m2,4", 0), (1.04, "m6", 1), (1.5, "m1", 0)]
    assert plots.freeze_labels([], 2.0) == []


def test_figure_writers(tmp_path):
    t = np.linspace(0.0, 1.0, 101)
    sigma = np.column_stack([np.sin(t), np.cos(t), t])
    frozen = np.zeros((101, 9))
    frozen[40:, 1] = 1.0
    runs = {
        law: {"sigma": (t, sigma), "frozen": (t, frozen)} for law in plots.LAW_LABELS
    }
    figure = plots.write_sigma_plot(tmp_path / "fig7.png", runs)
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # With V(t) beside σ(t): a V panel under each law's σ panel (the
    # centroid law's controller computes no V: NaN, left out).
    v = 1e8 * np.exp(-5 * t) + 0.2
    for law, run in runs.items():
        controller = v if law == "centroid_quality" else np.full_like(t, np.nan)
        run["v"] = {
            "measured": (t, v),
            "pads": (t, 2 * v),
            "controller": (t, controller),
        }
    from drake_synergy import figures

    shown = {}
    real_new_figure = figures.new_figure

    def recording_new_figure(rows):
        shown["figure"] = real_new_figure(rows)
        return shown["figure"]

    plots.new_figure = recording_new_figure
    try:
        figure = plots.write_sigma_plot(tmp_path / "fig7_v.png", runs)
    finally:
        plots.new_figure = real_new_figure
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    _, _, axes = shown["figure"]
    assert len(axes) == 4
    assert [axis.get_yscale() for axis in axes] == ["linear", "log"] * 2
    assert len(axes[1].get_lines()) == 2 and len(axes[3].get_lines()) == 3
    rows = [
        {"object": name, "law": law, "v_star": 1.0 + k, "held": k % 2 == 0}
        for k, name in enumerate(("a", "b", "c", "d"))
        for law in plots.LAW_LABELS
    ]
    figure = plots.write_one_preshape_plot(tmp_path / "fig12.png", rows)
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.skipif(chromium_path() is None, reason="no headless Chromium")
def test_plots_write_the_grasp_pictures(tmp_path, capsys):
    from PIL import Image

    folder = tmp_path / "figures"
    argv = ["table2", "--grasps", "lateral", "--workers", "1", "--plots"]
    assert cli.main([*argv, str(folder)]) == 0
    capsys.readouterr()
    assert sorted(p.name for p in folder.glob("*.png")) == [
        "fig7_sigma_lateral.png",
        "fig9_11_lateral.png",
    ]
    picture = folder / "fig9_11_lateral.png"
    image = np.asarray(Image.open(picture).convert("RGB"))
    # Two renders side by side under a caption strip, neither blank, above
    # the legend strip of the contact forces' green.
    assert image.shape[1] == 2 * 640 and image.shape[0] == 24 + 480 + 20
    for half in (image[24:504, :640], image[24:504, 640:]):
        assert half.std() > 10.0
    legend = image[504:]
    assert (legend == (0, 255, 0)).all(axis=2).sum() > 100  # the swatch
