"""Salvietti et al. end to end: the named scenarios, their metrics, plots and the
HTML replay (opened in headless Chromium)."""

import json

import browser  # tests/browser.py
import numpy as np
import pytest

from drake_synergy.apps import main as cli
from drake_synergy.experiments.salvietti import runs, scenarios

NAMES = scenarios.scenario_names()


def test_the_paper_scenarios_exist():
    for name in (
        "sipc_ball_grasp",
        "sipc_ball_manipulation",
        "joint_mapping_ball_grasp",
        "sipc_ball_grasp_contact_loss",
        "joint_mapping_ball_grasp_contact_loss",
    ):
        assert name in NAMES


@pytest.mark.parametrize("name", NAMES)
def test_every_scenario_runs_briefly(name):
    scenario = scenarios.load_scenario(name)
    scenario.duration = 0.3
    result = runs.run_scenario(scenario, name=name)
    assert set(result.metrics) == set(runs.METRIC_FIELDS)
    assert result.metrics["nan_count"] == 0
    # The support holds the ball still while the hand closes on it.
    _, p = runs.object_positions_in_palm(result.built, result.logs)
    assert np.linalg.norm(p[-1] - p[0]) < 0.01


@pytest.fixture(scope="module")
def grasp_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("grasp")
    result = runs.run_scenario(
        scenarios.load_scenario("sipc_ball_grasp"),
        name="sipc_ball_grasp",
        html=folder / "replay.html",
        plots=folder / "plots",
        metrics=folder / "metrics.json",
    )
    return folder, result


def test_sipc_grasp_holds_the_ball(grasp_run):
    _, result = grasp_run
    metrics = result.metrics
    assert metrics["object_held"]
    assert metrics["max_object_displacement_m"] < 0.010
    assert metrics["min_contacts"] >= 3
    assert 0.5 < metrics["max_contact_force_n"] < 30.0
    # Fig. 6: the connection forces are the grasp's internal forces: they
    # pull every fingertip towards the object centre after the grasp closed.
    times, connection = result.logs["connection_forces"]
    assert np.all(connection[times > 1.5] > -1.0)


def test_sipc_manipulation_moves_the_ball_with_the_frame(tmp_path):
    scenario = scenarios.load_scenario("sipc_ball_manipulation")
    result = runs.run_scenario(
        scenario, name="sipc_ball_manipulation", plots=tmp_path / "plots"
    )
    metrics = result.metrics
    assert metrics["object_held"]
    # Relative to the intended motion, over the same window (the bound the
    # ball would meet by never moving is 1.0).
    assert metrics["tracking_rms_run_m"] <= 0.3 * metrics["desired_motion_rms_m"]
    # The ball really moved: synergy 2 swings the desired frame by cm.
    times, p = runs.object_positions_in_palm(result.built, result.logs)
    after = times > scenario.support_release_time
    assert np.ptp(p[after], axis=0).max() > 0.005
    # A manipulation writes the paper's Fig. 7 (a-d), d the desired vs the
    # actual object trajectory in the palm frame; no Fig. 6.
    assert [f.name for f in (tmp_path / "plots").iterdir()] == ["fig7.png"]
    info = _png_text(tmp_path / "plots" / "fig7.png")
    assert info["Title"].startswith("Fig. 7: sipc_ball_manipulation")
    panels = info["Description"].split("; ")
    assert [panel[:3] for panel in panels] == ["(a)", "(b)", "(c)", "(d)"]
    assert "contact forces" in panels[2]
    assert "desired" in panels[3] and "palm frame" in panels[3]


def _png_text(path):
    from PIL import Image

    with Image.open(path) as image:
        return dict(image.info)


def test_contact_loss_both_controllers_reported():
    # The default variant of both, with the continuous figures; the verdict
    # is the paired comparison's (test_salvietti_criteria).
    table = {}
    for name in (
        "sipc_ball_grasp_contact_loss",
        "joint_mapping_ball_grasp_contact_loss",
    ):
        table[name] = runs.run_scenario(
            scenarios.load_scenario(name), name=name
        ).metrics
    report = ", ".join(
        f"{name}: held={m['object_held']} "
        f"deviation={1e3 * m['max_deviation_m']:.1f} mm "
        f"grip={m['grip_force_n']:.2f} N fingers={m['fingers_in_contact']}"
        for name, m in table.items()
    )
    for m in table.values():
        assert m["nan_count"] == 0, report
        assert m["grip_force_n"] >= 0 and m["max_deviation_m"] >= 0, report


def test_metrics_json_has_the_documented_fields(grasp_run):
    folder, result = grasp_run
    data = json.loads((folder / "metrics.json").read_text())
    assert set(data) == set(runs.METRIC_FIELDS)
    assert isinstance(data["object_held"], bool)
    for field in (
        "max_object_displacement_m",
        "max_contact_force_n",
        "real_time_factor",
        "grip_force_n",
        "desired_motion_rms_m",
        "sphere_scale",
    ):
        assert isinstance(data[field], float) and data[field] >= 0
    for field in (
        "desired_displacement_palm_m",
        "object_displacement_palm_m",
        "human_sphere_displacement_m",
    ):
        assert len(data[field]) == 3
    assert isinstance(data["min_contacts"], int)
    assert data["sim_time_s"] == pytest.approx(3.0)


def test_plots_are_written(grasp_run):
    folder, _ = grasp_run
    from PIL import Image

    # A grasp writes the paper's Fig. 6 (a-d), titled with the scenario.
    assert [p.name for p in (folder / "plots").iterdir()] == ["fig6.png"]
    image = np.asarray(Image.open(folder / "plots" / "fig6.png").convert("L"))
    assert image.shape[0] > 300 and image.shape[1] > 300
    assert image.std() > 10  # not blank
    info = _png_text(folder / "plots" / "fig6.png")
    assert info["Title"] == "Fig. 6: sipc_ball_grasp — grasp, s-IPC"
    panels = info["Description"].split("; ")
    assert [panel[:3] for panel in panels] == ["(a)", "(b)", "(c)", "(d)"]
    assert "synergy" in panels[0] and "s-IPC object" in panels[1]
    assert "connection" in panels[2] and "contact forces" in panels[3]


@pytest.mark.skipif(browser.CHROMIUM is None, reason="chromium is not installed")
def test_replay_opens_in_chromium(grasp_run, tmp_path):
    folder, result = grasp_run
    page = folder / "replay.html"
    text = page.read_text()
    assert "http://" not in text.split("<body", 1)[1][:2000]  # no remote assets
    info = browser.probe(page, tmp_path)
    assert info["errors"] == []
    assert info["duration"] == pytest.approx(result.scenario.duration, abs=0.1)
    # The hands are in view: against an empty Meshcat scene with the same
    # camera, at least 2 % of the pixels differ.
    assert browser.changed_against_empty_scene(info, result, tmp_path) > 0.02


def test_cli_lists_scenarios_and_rejects_unknown_names(capsys):
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    assert "sipc_ball_manipulation  (default)" in out
    assert cli.main(["run", "no_such_scenario"]) == 2
    err = capsys.readouterr().err
    assert "unknown scenario" in err and "sipc_ball_grasp" in err
    assert cli.main(["run", "sipc_ball_grasp", "--set", "controller.stiffness=3"]) == 2
    err = capsys.readouterr().err
    assert "unknown key" in err and "preload" in err


def test_cli_run_writes_outputs_atomically(tmp_path, capsys):
    metrics = tmp_path / "m.json"
    code = cli.main(
        [
            "run",
            "sipc_ball_grasp",
            "--duration",
            "0.2",
            "--quiet",
            "--metrics",
            str(metrics),
        ]
    )
    assert code == 0
    assert json.loads(metrics.read_text())["sim_time_s"] == pytest.approx(0.2)
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]
    bad = tmp_path / "missing" / "m.json"
    assert cli.main(["run", "sipc_ball_grasp", "--metrics", str(bad)]) == 2
    assert "--metrics" in capsys.readouterr().err and not bad.parent.exists()
