"""A Drake user's first hour: own scenario files, the Python entry
point, scenes by URL, progress and Ctrl-C, the synergies command's output,
table2's printed table, the replay's overlay, list and short durations."""

import json
import textwrap
import warnings
from pathlib import Path

import pytest
from pydrake.multibody.plant import MultibodyPlant

from drake_synergy import progress
from drake_synergy.apps import main as cli
from drake_synergy.experiments.salvietti import runs, scenarios
from drake_synergy.hands import models

REPO = Path(__file__).resolve().parents[1]

# A scenario file of one's own: the shipped grasp's hand posture, with the
# ball where the shipped grasp has it (Scenario's default), for 0.1 s.
OWN_FILE = textwrap.dedent(
    """\
    # My grasp: the DLR Hand II closes on the ball.
    my_grasp: &my_grasp
      hand: dlr_hand_ii
      X_WP:
        translation: [0.0, 0.0, 0.3]
        rotation: !Rpy { deg: [-90.0, 0.0, 0.0] }
      initial_positions: [0.0, 0.061, 0.567, 0.138, 0.231, 1.094, 0.0, -0.048,
                          0.679, -0.138, 0.231, 1.094]
      control_period: 0.004
      duration: 0.1
    # The same, held a little longer.
    my_longer_grasp:
      <<: *my_grasp
      duration: 0.12
    """
)


@pytest.fixture
def own_file(tmp_path):
    path = tmp_path / "my_scenarios.yaml"
    path.write_text(OWN_FILE)
    return path


def test_run_accepts_a_file_and_a_name_inside_it(own_file, tmp_path, capsys):
    metrics = tmp_path / "metrics.json"
    argv = ["run", f"{own_file}:my_longer_grasp", "--quiet", "--metrics"]
    assert cli.main([*argv, str(metrics)]) == 0
    data = json.loads(metrics.read_text())
    assert data["scenario"] == "my_longer_grasp"
    assert data["sim_time_s"] == pytest.approx(0.12)
    # run says where it wrote the metrics.
    assert f"wrote metrics: {metrics}" in capsys.readouterr().out


def test_run_file_without_a_name(tmp_path, capsys):
    # A file of several scenarios needs the name, and lists them.
    several = tmp_path / "several.yaml"
    several.write_text(OWN_FILE)
    assert cli.main(["run", str(several), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "my_grasp, my_longer_grasp" in err and f"{several}:NAME" in err
    # A file that is one bare scenario (its keys are Scenario fields).
    bare = tmp_path / "bare.yaml"
    bare.write_text("duration: 0.1\ncontrol_period: 0.004\n")
    scenario = scenarios.load_scenario(str(bare))
    assert scenario.duration == pytest.approx(0.1)
    assert scenario.hand == "dlr_hand_ii"


@pytest.mark.parametrize(
    "text, words",
    [
        # Bad indentation: the file, line 3, column 12.
        ("my:\n  hand: dlr_hand_ii\n   duration: 1.0\n", [":3:12: YAML syntax"]),
        ("my:\n  durration: 1.0\n", ["scenario 'my'", "durration"]),
        ("my:\n  duration: -1.0\n", ["duration must be > 0"]),
    ],
    ids=["syntax", "unknown field", "out of range"],
)
def test_bad_scenario_files_give_one_line(tmp_path, capsys, text, words):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    metrics = tmp_path / "m.json"
    assert cli.main(["run", f"{path}:my", "--metrics", str(metrics)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for word in words:
        assert word in err, err
    if "syntax" in words[0]:
        assert str(path) in err
    assert not metrics.exists()


def test_run_rejects_a_missing_file_and_an_unknown_name(own_file, capsys):
    assert cli.main(["run", "no/such/file.yaml"]) == 2
    assert "no/such/file.yaml does not exist" in capsys.readouterr().err
    assert cli.main(["run", f"{own_file}:nope"]) == 2
    err = capsys.readouterr().err
    assert "no scenario 'nope'" in err and "my_grasp" in err


def test_python_entry_point_loads_builds_simulates_and_reads_metrics(own_file):
    # From a file ...
    scenario = scenarios.load_scenario_file(own_file, "my_grasp")
    result = runs.run_scenario(scenario, name="my_grasp")
    assert result.metrics["scenario"] == "my_grasp"
    assert result.metrics["nan_count"] == 0
    # The support holds the ball while the hand closes (within 1 cm).
    _, p = runs.object_positions_in_palm(result.built, result.logs)
    assert abs(p[-1] - p[0]).max() < 0.01
    # ... or from text, with a field changed.
    text = OWN_FILE.replace("duration: 0.1\n", "duration: 0.08\n", 1)
    scenario = scenarios.load_scenario("my_grasp", text=text)
    assert scenario.duration == pytest.approx(0.08)
    with pytest.raises(ValueError, match=r"scenario text:2:7: YAML syntax error"):
        scenarios.load_scenario("my", text="my:\n  a: b: c\n")


def test_table2_runs_a_grasp_file_of_ones_own(tmp_path, capsys):
    path = tmp_path / "grasps.yaml"
    path.write_text(
        textwrap.dedent(
            """\
            my_tripod:
              grasp_type: tripodal
              object: { name: small_sphere, scale: 1.264 }
              support_release_time: 0.2
              duration: 0.3
            """
        )
    )
    out = tmp_path / "rows.json"
    argv = ["table2", "--scenarios", str(path), "--laws", "centroid", "--json"]
    assert cli.main([*argv, str(out), "--plots", str(tmp_path / "plots")]) == 0
    (row,) = json.loads(out.read_text())["rows"]
    assert (row["scenario"], row["grasp"]) == ("my_tripod", "tripodal")
    assert "my_tripod" in capsys.readouterr().out
    # Its sigma(t) plot is titled with the paper's figure and the grasp.
    from PIL import Image

    with Image.open(tmp_path / "plots" / "fig7_sigma_my_tripod.png") as image:
        assert (
            image.info["Title"] == "Fig. 7: synergy coordinates σ(t), my_tripod grasp"
        )
    path.write_text("my_tripod:\n  grasp_type: tripodal\n   law: centroid\n")
    assert cli.main(["table2", "--scenarios", str(path)]) == 2
    assert f"{path}:3:" in capsys.readouterr().err


def test_the_shipped_scenes_load_by_url():
    for name in models.scene_names():
        plant = MultibodyPlant(1e-3)
        instances = models.add_scene(plant, name)
        plant.Finalize()
        hand = name.rsplit("_", 1)[0]
        assert [plant.GetModelInstanceName(i) for i in instances][0] == hand
    plant = MultibodyPlant(1e-3)
    url = "package://drake_synergy_diagrams/dlr_hand_ii_ball.dmd.yaml"
    assert models.scene_url("dlr_hand_ii_ball") == url
    instances = models.make_parser(plant).AddModels(url=url)
    assert [plant.GetModelInstanceName(i) for i in instances] == [
        "dlr_hand_ii",
        "ball",
    ]
    with pytest.raises(ValueError, match="scene name must be one of"):
        models.scene_url("kitchen")


def test_progress_bar_is_off_without_a_terminal(capsys):
    assert not progress.wanted(False)  # pytest's stderr is no terminal

    class Terminal:
        def isatty(self):
            return True

    assert progress.wanted(False, Terminal())
    assert not progress.wanted(True, Terminal())


def test_simulation_bar_never_overruns_its_duration(capsys):
    # The contact-loss scenarios last 3.5 s: 100 float steps sum past 3.5,
    # which made tqdm warn "clamping frac" (an error under pytest).
    bar = progress.SimulationBar(3.5, enabled=True, desc="t")
    t = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        while t < 3.5 - 1e-12:
            t = min(t + 3.5 / 100 + 1e-17, 3.5)
            bar.advance_to(t + 1e-12)
        assert bar.n == 3.5
        bar.close()
    assert "3.50/3.50 sim s" in capsys.readouterr().err
    stages = progress.StageBar(2, desc="bench", enabled=True)
    for stage in ("one", "two", "three"):  # one more than announced
        stages(stage)
    stages.close()


def test_trials_show_a_bar_of_finished_trials(capsys, monkeypatch):
    from drake_synergy import progress
    from drake_synergy.experiments.salvietti import trials

    # As on a terminal (pytest's stderr is none).
    monkeypatch.setattr(progress, "wanted", lambda quiet=False, stream=None: not quiet)
    report = trials.run_trials(
        "sipc_ball_grasp", 2, 0, overrides=("duration=0.05",), quiet=False
    )
    assert report["n"] == 2 and len(report["trials"]) == 2
    assert "2/2" in capsys.readouterr().err


def test_contact_loss_run_with_progress_does_not_warn(capsys):
    scenario = scenarios.load_scenario("sipc_ball_grasp_contact_loss")
    scenario.duration = 0.35
    runs.run_scenario(scenario, name="loss", progress=True)
    assert "0.35/0.35 sim s" in capsys.readouterr().err


class _InterruptedSimulator:
    """A Simulator whose AdvanceTo is interrupted (Ctrl-C) past 0.02 s."""

    def __init__(self, diagram):
        from pydrake.systems.analysis import Simulator

        self._simulator = Simulator(diagram)

    def __getattr__(self, name):
        return getattr(self._simulator, name)

    def AdvanceTo(self, t):
        if t > 0.02:
            raise KeyboardInterrupt
        return self._simulator.AdvanceTo(t)


def test_ctrl_c_prints_one_line_writes_nothing_and_exits_130(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.setattr(runs, "Simulator", _InterruptedSimulator)
    out = tmp_path / "out"
    out.mkdir()
    argv = ["run", "sipc_ball_grasp", "--duration", "0.2", "--quiet"]
    argv += ["--metrics", str(out / "m.json"), "--html", str(out / "r.html")]
    assert cli.main([*argv, "--plots", str(out / "plots")]) == 130
    captured = capsys.readouterr()
    assert captured.err == "drake-synergy run: interrupted; nothing written\n"
    assert list(out.iterdir()) == []


def test_ctrl_c_during_table2_writes_no_file(tmp_path, capsys, monkeypatch):
    from drake_synergy.experiments.ficuciello import grasp_run

    real = grasp_run.run_grasp
    calls = []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) > 1:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(grasp_run, "run_grasp", interrupted)
    # In this process (one worker), where the interruption is patched in.
    argv = ["table2", "--grasps", "bipodal", "--workers", "1"]
    argv += ["--json", str(tmp_path / "t.json")]
    assert cli.main([*argv, "--html", str(tmp_path / "html")]) == 130
    assert capsys.readouterr().err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_in_a_subprocess_exits_130(tmp_path):
    """A real SIGINT to a process running drake-synergy's main."""
    import signal
    import subprocess
    import sys

    metrics = tmp_path / "m.json"
    # The program says "ready" once the run has started (the imports and
    # the parsing done): the signal then lands inside the command.
    program = (
        "import sys\n"
        "from drake_synergy.apps import main\n"
        "from drake_synergy.experiments.salvietti import runs\n"
        "real = runs.make_diagram\n"
        "def make_diagram(*args, **kwargs):\n"
        "    print('ready', flush=True)\n"
        "    return real(*args, **kwargs)\n"
        "runs.make_diagram = make_diagram\n"
        "sys.exit(main.main(sys.argv[1:]))\n"
    )
    process = subprocess.Popen(
        [sys.executable, "-c", program, "run", "sipc_ball_manipulation"]
        + ["--metrics", str(metrics)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    # Interrupt the > 20 s run.
    assert process.stdout.readline() == "ready\n"
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1] == (
        "drake-synergy run: interrupted; nothing written"
    )
    assert list(tmp_path.iterdir()) == []


def test_list_prints_descriptions(capsys):
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.split()[0] == "sipc_ball_grasp")
    assert "Fig. 6" in line and "must stay held" in line
    assert "sipc_ball_manipulation  (default)" in out
    line = next(x for x in out.splitlines() if x.split()[:1] == ["tripodal"])
    assert "small sphere" in line


def test_duration_must_cover_a_few_control_periods(capsys):
    assert cli.main(["run", "sipc_ball_grasp", "--duration", "1e-9"]) == 2
    err = capsys.readouterr().err
    assert "duration must be >= 0.02 s (5 control periods of 0.004 s)" in err


def test_repository_hygiene():
    readme, gitignore = REPO / "README.md", REPO / ".gitignore"
    if not readme.exists():
        pytest.skip("not a source checkout")
    assert "metrics.json" in gitignore.read_text().split()
    text = readme.read_text()
    assert 'pip install -e ".[test]"' in text
    assert "run my_scenarios.yaml:my_grasp" in text
    for example in ("sipc_own_diagram", "synergy_chain", "s5fh_clik_own_diagram"):
        assert f"examples/{example}.py" in text
        assert (REPO / "examples" / f"{example}.py").exists()


def _readme_block(section: str, language: str) -> str:
    import re

    readme = REPO / "README.md"
    if not readme.exists():
        pytest.skip("not a source checkout")
    text = readme.read_text()
    text = text[text.index(section) :]
    return re.search(rf"```{language}\n(.*?)```", text, re.DOTALL).group(1)


def test_readme_own_diagram_holds_the_ball():
    import numpy as np

    namespace = {}
    exec(_readme_block("## Your own diagram", "python"), namespace)
    plant, simulator, pose = (namespace[k] for k in ("plant", "simulator", "pose"))
    context = plant.GetMyContextFromRoot(simulator.get_context())
    ball = plant.GetBodyByName("ball")
    p_W = plant.EvalBodyPoseInWorld(context, ball).translation()
    # Under gravity from t = 0 for 1 s, the ball stays within a few mm of
    # its grasp position (it would have fallen 4.9 m).
    start = pose.X_WO(namespace["X_WP"]).translation()
    assert np.linalg.norm(p_W - start) < 0.006
    assert simulator.get_context().get_time() == pytest.approx(1.0)


def test_readme_scenario_file_example_loads(tmp_path, capsys):
    path = tmp_path / "my_scenarios.yaml"
    path.write_text(_readme_block("### Your own scenario file", "yaml"))
    scenario = scenarios.load_scenario_file(path, "my_grasp")
    assert scenario.object.mass == pytest.approx(0.08)
    assert scenario.support_release_time == pytest.approx(2.0)
    readme = (REPO / "README.md").read_text()
    assert "\ndrake-synergy run my_scenarios.yaml:my_grasp " in readme
    metrics = tmp_path / "metrics.json"
    argv = ["run", f"{path}:my_grasp", "--duration", "0.05", "--quiet"]
    assert cli.main([*argv, "--metrics", str(metrics)]) == 0
    assert json.loads(metrics.read_text())["scenario"] == "my_grasp"
