"""Randomized trials: reproducible variants, the same results on one process,
several, or a Dask cluster."""

import json

import numpy as np
import pytest

from drake_synergy.apps import main as cli
from drake_synergy.experiments.salvietti import scenarios, trials

SHORT = ("duration=1.0",)


def test_variants_are_drawn_in_their_ranges_and_reproducibly():
    scenario = scenarios.load_scenario("sipc_ball_grasp_contact_loss")
    variants = [trials.draw_variant(scenario, 7, i) for i in range(50)]
    again = [trials.draw_variant(scenario, 7, i) for i in range(50)]
    assert variants == again
    assert variants != [trials.draw_variant(scenario, 8, i) for i in range(50)]
    scales = [v.scale for v in variants]
    assert 0.8 <= min(scales) and max(scales) <= 1.2 and np.ptp(scales) > 0.2
    assert max(abs(x) for v in variants for x in v.offset) <= 0.005
    assert all(0.6 <= v.friction <= 1.2 for v in variants)
    assert {v.loss_finger for v in variants} == {"index", "middle", "ring"}
    assert all(1.8 <= v.loss_time <= 2.5 for v in variants)
    # Without a contact loss in the scenario, none is drawn.
    plain = scenarios.load_scenario("sipc_ball_grasp")
    assert trials.draw_variant(plain, 7, 0).loss_finger is None


def test_a_varied_ball_starts_clear_of_the_fingers():
    scenario = scenarios.load_scenario("sipc_ball_grasp")
    for index in range(3):
        variant = trials.draw_variant(scenario, 3, index)
        varied = trials.apply_variant(scenario, variant)
        assert varied.object.scale == pytest.approx(variant.scale)
        # make_diagram raises on an interpenetrating start; it builds.
        from drake_synergy.experiments.salvietti.diagram import make_diagram

        make_diagram(varied)


def test_results_do_not_depend_on_the_workers():
    one = trials.run_trials("sipc_ball_grasp", 2, seed=5, overrides=SHORT)
    two = trials.run_trials("sipc_ball_grasp", 2, seed=5, workers=2, overrides=SHORT)
    assert one == two
    assert one["nan_count"] == 0
    # Each trial's own run is checked; the closed loop's energy never rises
    # beyond what its inputs gave it. (The controller's own balance flags a
    # few steps of these noisy variants: the 4 ms hold fails Colgate's
    # condition, README.)
    assert one["passivity_checked"] == 2
    assert one["passivity_closed_loop_violations"] == 0
    for trial in one["trials"]:
        assert trial["energy_violations"]["steps"] == 999
    assert len(one["max_displacement_m"]) == 2


def test_trials_run_on_a_dask_cluster():
    distributed = pytest.importorskip("dask.distributed")
    local = trials.run_trials("sipc_ball_grasp", 2, seed=5, overrides=SHORT)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as cluster:
        remote = trials.run_trials(
            "sipc_ball_grasp",
            2,
            seed=5,
            scheduler=cluster.scheduler_address,
            overrides=SHORT,
        )
    assert remote == local


def test_trials_cli_writes_the_documented_json(tmp_path):
    out = tmp_path / "trials.json"
    code = cli.main(
        [
            "trials",
            "sipc_ball_grasp",
            "--n",
            "1",
            "--seed",
            "2",
            "--json",
            str(out),
            "--set",
            "duration=0.5",
        ]
    )
    assert code == 0
    report = json.loads(out.read_text())
    for key in (
        "scenario",
        "n",
        "seed",
        "held_rate",
        "max_displacement_m",
        "passivity_violations",
        "nan_count",
    ):
        assert key in report
    assert report["n"] == 1 and report["seed"] == 2
    assert cli.main(["trials", "sipc_ball_grasp", "--n", "0"]) == 2


# --- streaming, resuming, lost workers -------------------------------------

TINY = ("duration=0.3", "support_release_time=0.2")


def _lines(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_the_log_streams_one_line_per_trial_and_a_rerun_skips_them(tmp_path):
    out = tmp_path / "trials.jsonl"
    first = trials.run_trials("sipc_ball_grasp", 2, seed=4, overrides=TINY, out=out)
    lines = _lines(out)
    assert [line["trial"]["index"] for line in lines] == [0, 1]
    assert {line["scenario"] for line in lines} == {"sipc_ball_grasp"}
    assert all(line["seed"] == 4 and line["overrides"] == list(TINY) for line in lines)
    # A torn last line (a run killed mid-write) is dropped, then a rerun of
    # more trials runs only the missing one.
    with open(out, "a") as file:
        file.write('{"scenario": "sipc_ball_gr')
    more = trials.run_trials("sipc_ball_grasp", 3, seed=4, overrides=TINY, out=out)
    assert [line["trial"]["index"] for line in _lines(out)] == [0, 1, 2]
    assert more["trials"][:2] == first["trials"]
    assert more == trials.run_trials("sipc_ball_grasp", 3, seed=4, overrides=TINY)
    # Another seed must not mix into the same file.
    with pytest.raises(ValueError, match="other arguments"):
        trials.run_trials("sipc_ball_grasp", 1, seed=5, overrides=TINY, out=out)


def test_a_killed_run_resumes_where_it_stopped(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "trials.jsonl"
    command = [sys.executable, "-m", "drake_synergy.apps.main", "trials",
               "sipc_ball_grasp", "--n", "4", "--seed", "9", "--quiet",
               "--out", str(out)]  # fmt: skip
    for assignment in TINY:
        command += ["--set", assignment]
    # From tmp_path: the installed package, not the checkout's source folder.
    run = subprocess.Popen(command, stdout=subprocess.DEVNULL, cwd=tmp_path)
    try:
        while not (out.exists() and out.read_text().count("\n") >= 1):
            assert run.poll() is None, "the run ended before it could be killed"
            time.sleep(0.05)
    finally:
        os.kill(run.pid, signal.SIGKILL)
        run.wait()
    before = _lines(out)
    assert 1 <= len(before) < 4
    resumed = trials.run_trials("sipc_ball_grasp", 4, seed=9, overrides=TINY, out=out)
    after = _lines(out)
    assert after[: len(before)] == before
    assert sorted(line["trial"]["index"] for line in after) == [0, 1, 2, 3]
    assert resumed == trials.run_trials("sipc_ball_grasp", 4, seed=9, overrides=TINY)


def test_a_worker_killed_on_a_dask_cluster_loses_and_duplicates_nothing(tmp_path):
    import os
    import signal
    import threading
    import time

    distributed = pytest.importorskip("dask.distributed")
    out = tmp_path / "trials.jsonl"
    n = 4
    expected = trials.run_trials("sipc_ball_grasp", n, seed=6, overrides=TINY)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as cluster, distributed.Client(cluster) as client:  # fmt: skip
        result = {}

        def run():
            result["summary"] = trials.run_trials(
                "sipc_ball_grasp",
                n,
                seed=6,
                scheduler=cluster.scheduler_address,
                overrides=TINY,
                out=out,
            )

        thread = threading.Thread(target=run)
        thread.start()
        # Kill a worker in the middle of a trial: one that is processing.
        killed = None
        while killed is None and thread.is_alive():
            busy = [w for w, tasks in client.processing().items() if tasks]
            if busy:
                pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
                os.kill(pid, signal.SIGKILL)
                killed = pid
            time.sleep(0.05)
        thread.join(timeout=600)
    assert killed is not None
    indices = [line["trial"]["index"] for line in _lines(out)]
    assert sorted(indices) == list(range(n))  # nothing lost, nothing twice
    assert result["summary"] == expected


def test_a_bad_scheduler_address_fails_with_one_line(capsys):
    pytest.importorskip("dask.distributed")
    code = cli.main(
        ["trials", "sipc_ball_grasp", "--n", "1", "--scheduler", "tcp://127.0.0.1:9"]
    )
    assert code == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1
    assert "cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'" in error
    assert cli.main(["trials", "sipc_ball_grasp", "--scheduler", "nonsense:::"]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1 and "not an address" in error
