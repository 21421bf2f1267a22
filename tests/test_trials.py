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
    assert one["passivity_violations"] == 0 and one["passivity_checked"] == 2
    assert len(one["max_displacement_m"]) == 2


def test_trials_run_on_a_dask_cluster():
    distributed = pytest.importorskip("dask.distributed")
    local = trials.run_trials("sipc_ball_grasp", 2, seed=5, overrides=SHORT)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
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
