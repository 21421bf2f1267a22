"""Ctrl-C that never lies: a real SIGINT at points spread over a run, from
the imports to after the last output, and each time the one line it prints
against the files on disk; the outputs written whole and all together
(drake_synergy.outputs); the trials a --out log keeps."""

import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest

from drake_synergy import outputs
from drake_synergy.apps import main as cli
from drake_synergy.benchmarks.bench_startup import command

# A short grasp with every output: the replay, the metrics, the plots folder.
OUTPUTS = {"x.html", "m.json", "plots/"}
RUN = ["run", "sipc_ball_grasp", "--duration", "0.3", "--quiet"]
RUN += ["--html", "x.html", "--metrics", "m.json", "--plots", "plots"]
# The one line an interrupted command ends with.
MESSAGE = re.compile(r"^drake-synergy( run)?: interrupted; (.+)$")
# What else a run may print on stderr.
EXPECTED_STDERR = ("INFO:drake:Meshcat listening for connections at",)


def _start(folder: Path) -> subprocess.Popen:
    # Unbuffered: the test sees each stdout line when the run prints it.
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(
        [*command(), *RUN],
        cwd=folder,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _complete(folder: Path, name: str) -> bool:
    """Whether the output ``name`` is on disk, whole."""
    path = folder / name.rstrip("/")
    if name == "x.html":
        return path.is_file() and path.read_text().rstrip().endswith("</html>")
    if name == "m.json":
        return path.is_file() and "sim_time_s" in json.loads(path.read_text())
    png = path / "fig6.png"
    data = png.read_bytes() if png.is_file() else b""
    return data.startswith(b"\x89PNG") and data[-8:-4] == b"IEND"


def _check(folder: Path, code: int, out: str, err: str) -> str:
    """Checks what the run said against the disk; returns what it said."""
    assert not re.search(r"Traceback|LOG ERROR|Exception ignored|CRITICAL", err), err
    lines = err.strip().splitlines()
    others = [x for x in lines if not MESSAGE.match(x)]
    assert all(x.startswith(EXPECTED_STDERR) for x in others), err
    on_disk = {p.name + ("/" if p.is_dir() else "") for p in folder.iterdir()}
    # No temporary file is left, in the folder or in a plots folder.
    hidden = [p for p in folder.rglob(".*")]
    assert hidden == [], hidden
    if code == 0:
        assert on_disk == OUTPUTS and all(_complete(folder, n) for n in OUTPUTS)
        assert out.rstrip().endswith("wrote metrics: m.json")
        return "finished"
    assert code == cli.EXIT_INTERRUPTED, (code, err)
    said = [m.group(2) for m in map(MESSAGE.match, lines) if m]
    assert len(said) == 1 and lines[-1].startswith("drake-synergy"), err
    if said[0] == "nothing written":
        assert on_disk == set(), on_disk
        return "nothing written"
    assert said[0].startswith("written in full: "), said
    listed = set(said[0].removeprefix("written in full: ").split(", "))
    assert listed == OUTPUTS == on_disk
    assert all(_complete(folder, n) for n in OUTPUTS)
    return "written in full"


def _interrupt_after(folder: Path, delay: float):
    process = _start(folder)
    time.sleep(delay)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=300)
    return process.returncode, out, err


def _interrupt_on_line(folder: Path, prefix: str):
    """SIGINT as soon as the run prints a stdout line starting so."""
    seen = []
    with _start(folder) as process:
        while line := process.stdout.readline():
            seen.append(line)
            if line.startswith(prefix):
                process.send_signal(signal.SIGINT)
                break
        # Read through the same buffers (communicate would skip what they
        # hold); stderr holds a few lines only.
        seen.append(process.stdout.read())
        err = process.stderr.read()
        code = process.wait(timeout=300)
    return code, "".join(seen), err


def test_ctrl_c_at_any_point_of_a_run_says_what_is_on_disk(tmp_path):
    # How long the work takes here and now, up to the metrics printed just
    # before the outputs go into place: the points are fractions of it.
    folder = tmp_path / "whole"
    folder.mkdir()
    start = time.perf_counter()
    with _start(folder) as process:
        first = process.stdout.readline()
        work = time.perf_counter() - start
        out, err = first + process.stdout.read(), process.stderr.read()
        code = process.wait(timeout=300)
    assert first == "{\n" and _check(folder, code, out, err) == "finished"
    results = {}
    # From the imports (pydrake's take ~1 s) to the writing of the outputs;
    # not before 0.25 s: the first ~50 ms (more under load) are Python's own
    # start-up, before any of the program's code runs, which no program can
    # speak for.
    # (2.0: well after the end even when this machine's load slows the run
    # down by its usual up to 1.8x.)
    fractions = (0.03, 0.1, 0.2, 0.3, 0.45, 0.6, 0.75, 0.88, 0.96, 1.02, 2.0)
    for k, fraction in enumerate(fractions):
        folder = tmp_path / f"at_{k}"
        folder.mkdir()
        delay = max(fraction * work, 0.25)
        results[f"{delay:.2f} s"] = _check(folder, *_interrupt_after(folder, delay))
    # After the last output: every file is there, whether the Ctrl-C still
    # finds the command running (and says so) or finds it done.
    folder = tmp_path / "last"
    folder.mkdir()
    results["last line"] = _check(folder, *_interrupt_on_line(folder, "wrote metrics"))
    assert results["last line"] in ("finished", "written in full")
    said = set(results.values())
    assert "nothing written" in said and "finished" in said, results


def test_ctrl_c_during_the_renames_waits_for_them_and_lists_the_files(
    tmp_path, capsys, monkeypatch
):
    """A SIGINT while the outputs go into place: all of them go, then the
    interruption names them."""
    real = os.replace

    def replace_then_interrupted(source, target):
        if Path(target).name == "x.html":  # the first of the outputs
            signal.raise_signal(signal.SIGINT)
        return real(source, target)

    monkeypatch.setattr(outputs.os, "replace", replace_then_interrupted)
    monkeypatch.chdir(tmp_path)
    argv = ["run", "sipc_ball_grasp", "--duration", "0.05", "--quiet"]
    argv += ["--html", "x.html", "--metrics", "m.json", "--plots", "plots"]
    before = signal.getsignal(signal.SIGINT)
    assert cli.main(argv) == cli.EXIT_INTERRUPTED
    captured = capsys.readouterr()
    assert "wrote" not in captured.out  # interrupted before announcing them
    assert captured.err.splitlines()[-1] == (
        "drake-synergy run: interrupted; written in full: x.html, plots/, m.json"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json", "plots", "x.html"]
    assert all(_complete(tmp_path, n) for n in OUTPUTS)
    # The caller's handler is back.
    assert signal.getsignal(signal.SIGINT) is before


def test_an_interrupted_trials_run_counts_the_trials_kept_for_resume(
    tmp_path, capsys, monkeypatch
):
    from drake_synergy.experiments.salvietti import trials

    def run_trial(name, seed, index, overrides=()):
        if index == 2:
            raise KeyboardInterrupt
        return {"index": index, "held": True}

    monkeypatch.setattr(trials, "run_trial", run_trial)
    log, report = tmp_path / "t.jsonl", tmp_path / "t.json"
    argv = ["trials", "sipc_ball_grasp", "--n", "4", "--quiet"]
    argv += ["--out", str(log), "--json", str(report)]
    assert cli.main(argv) == cli.EXIT_INTERRUPTED
    err = capsys.readouterr().err
    assert err == (
        f"drake-synergy trials: interrupted; 2 finished trials kept in {log} for "
        "resume (run the same command again to go on); nothing else written\n"
    )
    assert len(log.read_text().splitlines()) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.jsonl"]


def test_outputs_wait_for_the_commit_and_vanish_without_it(tmp_path):
    with outputs.collecting():
        outputs.write_atomically(tmp_path / "a.txt", "a")
        folder = outputs.staged_folder(tmp_path / "figures")
        outputs.write_atomically(folder / "f.png", b"png")
        # Nothing is in place yet: only hidden temporary files.
        assert all(p.name.startswith(".") for p in tmp_path.iterdir())
        written = outputs.commit()
        assert written == [tmp_path / "a.txt", tmp_path / "figures"]
        assert (tmp_path / "figures" / "f.png").read_bytes() == b"png"
    with pytest.raises(RuntimeError), outputs.collecting():
        outputs.write_atomically(tmp_path / "b.txt", "b")
        outputs.staged_folder(tmp_path / "more")
        raise RuntimeError
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "figures"]
    # Outside a command a write is in place at once.
    outputs.write_atomically(tmp_path / "c.txt", "c")
    assert (tmp_path / "c.txt").read_text() == "c"


def test_a_robustness_log_counts_variants(tmp_path):
    from drake_synergy.experiments.trial_runner import TrialLog

    path = tmp_path / "r.jsonl"
    with outputs.collecting():
        log = TrialLog(path, {"command": "robustness", "seed": 0})
        assert log.load() == {}
        assert outputs.report() == "nothing written"
        log.append({"index": 0})
        assert outputs.report() == (
            f"1 finished variant kept in {path} for resume (run the same command "
            "again to go on); nothing else written"
        )
