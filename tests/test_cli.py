"""The drake-synergy command as a user runs it."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from drake_synergy.apps import main as cli

REPO = Path(__file__).resolve().parents[1]


def test_help_lists_the_commands(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["--help"])
    assert exit_info.value.code == 0
    assert "models" in capsys.readouterr().out


def test_console_script_is_installed():
    script = Path(sys.executable).parent / "drake-synergy"
    if not script.exists():
        pytest.skip("not an installed environment")
    result = subprocess.run([script, "--help"], capture_output=True, text=True)
    assert result.returncode == 0 and "models" in result.stdout


def test_models_prints_joints_and_writes_a_replay(tmp_path, capsys):
    html = tmp_path / "models.html"
    assert cli.main(["models", "--html", str(html), "--duration", "1"]) == 0
    out = capsys.readouterr().out
    assert "schunk_s5fh" in out and "index_dist = 1 * index_med" in out
    assert "little_dip = 1.46154 * little_mcp" in out  # 0.38 / 0.26
    text = html.read_text()
    assert len(text) > 1_000_000  # the replay carries meshcat's viewer
    # The recording holds an animation of the recorded duration (30 fps).
    assert "animation" in text
    assert not list(tmp_path.glob(".models.html.*"))  # no temporary left


def test_models_rejects_bad_output_before_work(tmp_path, capsys):
    missing = tmp_path / "no_such_dir" / "models.html"
    assert cli.main(["models", "--html", str(missing)]) == 2
    assert "--html" in capsys.readouterr().err
    assert not missing.parent.exists()
    assert cli.main(["models", "--duration", "0"]) == 2
    assert "--duration must be > 0" in capsys.readouterr().err


def test_readme_test_command_is_what_ci_runs():
    readme, ci = REPO / "README.md", REPO / ".ci" / "run"
    if not (readme.exists() and ci.exists()):
        pytest.skip("not a source checkout")
    commands = re.findall(r"^python3\.11 .*$", readme.read_text(), re.MULTILINE)
    assert len(commands) == 2, "README: two set-up commands"
    test_command = commands[1].replace(
        'pip install ".[test]"', 'pip install -q ".[test]"'
    )
    assert test_command in ci.read_text()


def test_bench_quick_writes_the_documented_figures(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert cli.main(["bench", "--quick", "--json", str(out)]) == 0
    import json

    data = json.loads(out.read_text())
    assert set(data) >= {
        "step_cost_us",
        "overhead_ratio",
        "real_time_factor",
        "vstar_solve_ms",
        "machine",
    }
    assert set(data["step_cost_us"]) >= {
        "VirtualSphereMapper",
        "SphereToSipcReference",
        "SipcController",
        "S5fhSynergyClik",
        "S5fhMotorServo",
        "S5fhLinearMotorServo",
    }
    assert all(v > 0 for v in data["step_cost_us"].values())
    assert (
        set(data["overhead_ratio"])
        == set(data["real_time_factor"])
        == set(data["overhead_ratio_min_max"])
        == {
            "sipc_ball_manipulation",
            "sipc_ball_manipulation at 1 kHz",
            "s5fh_tripodal_centroid",
            "s5fh_tripodal_centroid_quality",
        }
    )
    # Timings are reported, never asserted against a bound (the machine's load
    # moves them up to 2x; a 1 kHz loop has measured 0.98x its replay).
    assert all(0 < ratio < float("inf") for ratio in data["overhead_ratio"].values())
    for name, (low, high) in data["overhead_ratio_min_max"].items():
        assert low <= data["overhead_ratio"][name] <= high
    assert len(data["machine"]["load_average"]) == 3
    assert "SipcController" in capsys.readouterr().out


def test_bench_marks_each_target_met_or_missed_and_says_where_they_come_from():
    from drake_synergy.benchmarks import suite

    results = {
        "step_cost_us": {"VirtualSphereMapper": 32.2, "SphereToSipcReference": 36.0},
        "overhead_ratio": {"sipc_ball_manipulation": 1.25},
        "overhead_ratio_min_max": {"sipc_ball_manipulation": [1.2, 1.3]},
        "real_time_factor": {"sipc_ball_manipulation": 2.5},
        "real_time_factor_min_max": {"sipc_ball_manipulation": [2.4, 2.6]},
        "repeats": 5,
        "vstar_solve_ms": 0.04,
        "machine": {"cores": 2},
    }
    met = {c["figure"]: c["met"] for c in suite.target_checks(results)}
    assert met == {
        "VirtualSphereMapper (µs/step)": False,  # 32.2 > 30
        "overhead ratio sipc_ball_manipulation": True,  # 1.25 <= 1.3
        "real-time factor sipc_ball_manipulation": False,  # 2.5 < 3
        suite.VSTAR_LABEL: True,
    }
    lines = suite.format_table(results).splitlines()
    assert lines[1].split()[-3:] == ["≤", "30", "missed"]
    assert lines[2].split() == ["SphereToSipcReference", "(µs/step)", "36.0"]
    assert "≥ 3  missed" in lines[4] and lines[5].endswith("≤ 0.15  met")
    text = "\n".join(lines)
    assert "2 of 4 targets met (2 missed)" in text
    assert "benchmarks/README.md" in text and "reference machine" in text


@pytest.mark.parametrize("verbose", [False, True])
def test_meshcats_listening_line_only_with_verbose(verbose, tmp_path, caplog):
    """A replay written to a file serves no one: Drake's "Meshcat listening
    for connections" INFO line shows only with --verbose (or --interactive)."""
    import logging

    caplog.set_level(logging.INFO, logger="drake")
    argv = ["run", "sipc_ball_grasp", "--duration", "0.05", "--quiet"]
    argv += ["--html", str(tmp_path / "x.html")] + (["--verbose"] if verbose else [])
    assert cli.main(argv) == 0
    listening = [r for r in caplog.records if "Meshcat listening" in r.getMessage()]
    assert bool(listening) == verbose
    assert (tmp_path / "x.html").stat().st_size > 0
