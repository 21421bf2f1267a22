"""Table II's options beyond the paper's protocol: the hold after the
stand's release (``hold``) and ``table2 --set``."""

import numpy as np
import pytest

from drake_synergy.apps import main as cli
from drake_synergy.experiments.ficuciello import grasp_run, scenarios
from drake_synergy.hands import models
from drake_synergy.s5fh import motor_model, synergy_clik
from drake_synergy.systems.s5fh_clik_config import S5fhClikConfig
from drake_synergy.systems.s5fh_synergy_clik import S5fhSynergyClik

SPEC = models.hand_spec("schunk_s5fh")


def test_references_hold_fixes_the_hand_from_the_release():
    """hold: references (the hold's control case): from the stand's release
    on every motor's reference and set point stays where it was, sigma
    included, while the run up to the release is the default one's; the
    motors held by the hold report no freeze time."""
    scenario = scenarios.load_grasp_scenario("sphere_five_finger", "centroid")
    scenario.duration = 1.6
    scenario.hold = "references"
    result = grasp_run.run_grasp(scenario, log_period=1e-3)
    default = scenarios.load_grasp_scenario("sphere_five_finger", "centroid")
    default.duration = 1.6
    plain = grasp_run.run_grasp(default, log_period=1e-3)
    released = result.metrics["release_time_s"]
    assert released == plain.metrics["release_time_s"]
    assert released < scenario.duration - 0.2
    t, references = result.logs["motor_references"]
    _, sigma = result.logs["sigma"]
    _, set_points = result.logs["motor_set_points"]
    _, frozen = result.logs["frozen"]
    before = t <= released + 1e-9
    np.testing.assert_array_equal(
        references[before], plain.logs["motor_references"][1][before]
    )
    # The CLIK latches at its first tick after the release; the ramp's set
    # points one tick later.
    after = t > released + 2e-3
    assert np.all(frozen[after] == 1.0)
    assert np.ptp(references[after], axis=0).max() == 0.0
    assert np.ptp(sigma[after], axis=0).max() == 0.0
    assert np.ptp(set_points[t > released + 3e-3], axis=0).max() == 0.0
    # The default hold keeps moving the motors that had not frozen.
    assert np.ptp(plain.logs["motor_references"][1][after], axis=0).max() > 0.0
    current_freezes = plain.logs["frozen"][1][before][-1] > 0.5
    times = result.metrics["freeze_times_s"]
    for k in range(9):
        assert (times[k] is not None) == bool(current_freezes[k])


def test_freeze_all_motors_holds_the_references_and_sigma():
    S_s = np.linalg.qr(np.random.default_rng(3).normal(size=(9, 3)))[0]
    lower, upper = motor_model.motor_range(SPEC)
    m_bar = 0.5 * (lower + upper)
    kinematics = synergy_clik.S5fhKinematics(SPEC)
    kinematics.set_motors(m_bar + 0.2 * S_s[:, 0])
    clik = S5fhSynergyClik(
        S5fhClikConfig(k=2000.0, alpha_c=0.005, alpha_q=0.0),
        synergies_S_s=S_s,
        motor_mean=m_bar,
        x_d=kinematics.tips().reshape(-1).copy(),
        sigma0=np.zeros(3),
    )
    context = clik.CreateDefaultContext()
    clik.GetInputPort("motor_positions").FixValue(context, m_bar)
    clik.GetInputPort("motor_currents").FixValue(context, np.zeros(9))
    context.SetDiscreteState(clik.EvalUniquePeriodicDiscreteUpdate(context))
    moving = clik.GetOutputPort("sigma").Eval(context).copy()
    assert np.abs(moving).max() > 0  # the CLIK moves sigma ...
    clik.FreezeAllMotors(context)
    m_d = clik.GetOutputPort("motor_references").Eval(context).copy()
    for _ in range(3):
        context.SetDiscreteState(clik.EvalUniquePeriodicDiscreteUpdate(context))
    # ... and holds it, and every reference, once every motor is latched.
    np.testing.assert_array_equal(clik.GetOutputPort("sigma").Eval(context), moving)
    np.testing.assert_array_equal(
        clik.GetOutputPort("motor_references").Eval(context), m_d
    )
    np.testing.assert_array_equal(clik.GetOutputPort("frozen").Eval(context), 1.0)


def test_table2_set_overrides_every_grasp_and_bad_keys_fail_first(monkeypatch, capsys):
    seen = []

    def recorded(scenario, *args, **kwargs):
        seen.append(scenario)
        raise RuntimeError("stop after the scenario")

    monkeypatch.setattr(grasp_run, "run_grasp", recorded)
    argv = ["table2", "--grasps", "bipodal", "tripodal", "--workers", "1"]
    with pytest.raises(RuntimeError, match="stop after the scenario"):
        cli.main([*argv, "--set", "hold=references", "--set", "clik.alpha_c=0.02"])
    assert seen and all(s.hold == "references" for s in seen)
    assert all(s.clik.alpha_c == 0.02 for s in seen)

    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated despite a bad input")

    monkeypatch.setattr(grasp_run, "run_grasp", no_simulation)
    for assignment, message in (
        ("holds=references", "unknown key 'holds': scenario has the fields"),
        ("hold=posture", "hold must be one of ['clik', 'references']"),
        ("clik.k=fast", "--set clik.k: expected a value like"),
        ("hold", "--set takes key=value"),
    ):
        assert cli.main([*argv, "--set", assignment]) == 2
        assert message in capsys.readouterr().err
