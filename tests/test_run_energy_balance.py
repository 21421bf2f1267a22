"""The energy balance of a run's own simulation (energy_balance.run_energy_balance):
its formulas against closed forms, the default s-IPC runs (0 violations), the
control cases it must flag (no damping, a control period five times too
long: >= 90 % of checks) and the perturbations whose work it must account
for (a pull, a push, an actuation cut, a lock: flagged once their work is
dropped).

The checks are short (0.3 s to 3 s simulated); the file takes about a
minute on two cores.
"""

from __future__ import annotations

import copy
import dataclasses
import functools

import numpy as np
import pytest

from drake_synergy.experiments.salvietti import (
    energy_balance,
    held_commands,
    runs,
    scenarios,
    trials,
)

# The control-case population: noise-free trial variants (object size,
# start offset and posture, friction; trials.draw_variant), each checked
# over the first 0.3 s, where the preloaded springs move the hand fastest.
VARIANTS = range(10)
WINDOW = 0.3
# The detection rate the control cases must reach.
DETECTION_RATE = 0.9
# D = 0: SipcParams.validate wants xi > 0; at 1e-9 (and no joint damping)
# D is ~1e-11 N m s/rad.
NO_DAMPING = {"xi": 1e-9, "joint_damping": 0.0}
# Five times the deployed loop's 4 ms.
LONG_PERIOD = 0.02


def _balance(scenario):
    built, simulator = energy_balance.simulate_with_energy_logs(scenario)
    return energy_balance.run_energy_balance(built, simulator.get_context(), scenario)


def _grasp(duration, **fields):
    """sipc_ball_grasp, shortened, with scenario fields set."""
    scenario = scenarios.load_scenario("sipc_ball_grasp")
    scenario.duration = duration
    for name, value in fields.items():
        setattr(scenario, name, value)
    scenarios.validate(scenario)
    return scenario


# ------------------------------------------------------------ closed forms


def test_command_samples_follow_the_plant_first_update_order():
    # A 4-step hold: step 0 on the initialized hold, steps 1-4 on the tick
    # at 0 (state x_1, references of sample 0), steps 5-8 on the tick at 4.
    state, reference = held_commands.command_samples(10, 4)
    np.testing.assert_array_equal(state, [0, 1, 1, 1, 1, 5, 5, 5, 5, 9])
    np.testing.assert_array_equal(reference, [0, 0, 0, 0, 0, 4, 4, 4, 4, 8])
    state, reference = held_commands.command_samples(5, 0)  # no hold
    np.testing.assert_array_equal(state, np.arange(5))
    np.testing.assert_array_equal(reference, np.arange(5))


def test_damping_design_samples():
    # Refreshed every 20 steps: sample 0 shows the initialization's design,
    # samples 1-20 the refresh at 0 (from x_1), 21-40 the one at 20.
    design = held_commands.damping_design_samples([0, 1, 20, 21, 40, 41], 20)
    np.testing.assert_array_equal(design, [-1, 0, 0, 20, 20, 40])


def _held_spring(k_spring, theta0, delta, steps):
    """A unit-free 1-DoF spring V = ½ k θ² whose force −k θ_0 is held over
    ``steps`` plant steps of constant motion δ (no kinetic energy, no
    gravity): the inputs of energy_residuals."""
    theta = theta0 + delta * np.arange(steps + 1)
    potential = 0.5 * k_spring * theta**2
    zeros = np.zeros(steps + 1)
    return dict(
        kinetic=zeros,
        potential=potential,
        potential_after=potential[1:],
        object_potential=zeros,
        hand_gravity_potential=zeros,
        command_work=np.full(steps, -k_spring * theta0 * delta),
        port_work=np.zeros(steps),
    ), theta


def test_a_held_spring_injects_k_i_delta_squared():
    # Closed form: the i-th step of the hold injects k (i + ½) δ², of which
    # the plant-rate part ½ k δ² is the tolerance.
    k_spring, delta = 7.7, 5e-4
    inputs, theta = _held_spring(k_spring, 0.1, delta, steps=4)
    closed_loop, controller = energy_balance.energy_residuals(**inputs)
    expected = k_spring * (np.arange(4) + 0.5) * delta**2
    np.testing.assert_allclose(controller, expected, rtol=1e-9)
    np.testing.assert_allclose(closed_loop, expected - inputs["command_work"])
    spring_work = -k_spring * theta[:-1] * delta  # evaluated at every step
    tolerance = energy_balance.sampled_spring_tolerance(
        spring_work, inputs["potential"], inputs["potential_after"]
    )
    np.testing.assert_allclose(
        tolerance - energy_balance.ROUNDOFF_TOLERANCE, 0.5 * k_spring * delta**2
    )
    # Flagged from the hold's second step on: 3 of every 4 steps.
    assert (controller > tolerance).tolist() == [False, True, True, True]


def test_the_references_step_is_their_work():
    # V_d(q_{k+1}, ρ_{k+1}) − V_d(q_{k+1}, ρ_k) drops out of the residuals:
    # a reference step at rest leaves them zero.
    inputs = dict(
        kinetic=[1.0, 1.0],
        potential=[0.2, 0.7],  # the references moved between the samples
        potential_after=[0.2],  # at the old references, nothing moved
        object_potential=[3.0, 3.0],
        hand_gravity_potential=[2.0, 2.0],
        command_work=[0.0],
        port_work=[0.0],
    )
    closed_loop, controller = energy_balance.energy_residuals(**inputs)
    assert closed_loop.tolist() == [0.0] and controller.tolist() == [0.0]


# ------------------------------------------------- the default s-IPC runs


@pytest.mark.parametrize(
    "name, duration",
    [
        ("sipc_ball_grasp", 3.0),  # the whole grasp, the release at 1.5 s
        ("sipc_ball_hold_and_swing", 2.6),  # and 0.6 s of synergy 2's swing
    ],
)
def test_default_runs_show_no_violations(name, duration):
    scenario = scenarios.load_scenario(name)
    scenario.duration = duration
    balance = _balance(scenario)
    assert balance.violations == 0, balance.first_violation_time
    assert balance.first_violation_time is None and balance.passive
    # Every step but the first (its command is not logged) is checked.
    assert balance.steps == round(duration / 1e-3) - 1
    assert balance.notes == [
        "step 0 not checked: its sample precedes runs.initialize_holds, the "
        "logs do not show its command"
    ]
    # The timing model reproduces every held command to rounding.
    assert balance.command_error < 1e-12
    # Both balances are strictly dissipative, by more than 1e-8 J a step.
    checked = balance.checked
    assert balance.closed_loop[checked].max() < -1e-8
    assert (balance.controller - balance.tolerance)[checked].max() < -1e-8
    # The references moved (their work is accounted for, not assumed away),
    # the support worked until its release, and the contacts gave back some
    # of what they stored.
    assert np.abs(balance.work["reference"]).sum() > 0.05
    assert np.abs(balance.work["object_forces"]).sum() > 1e-3
    assert balance.contact_release.min() >= 0 and balance.contact_release.max() > 0
    for port in ("pulls", "cut", "noise", "lock"):
        assert not balance.work[port].any()


# ----------------------------------------------------------- control cases


@functools.cache
def _control_check(case: str, index: int):
    """One check of the control population: variant ``index``, over WINDOW,
    with the s-IPC's damping ("default"), without ("no_damping") or with a
    control period five times too long ("long_period")."""
    base = scenarios.load_scenario("sipc_ball_grasp")
    varied = copy.deepcopy(
        trials.apply_variant(base, trials.draw_variant(base, 0, index))
    )
    varied.joint_noise_std = 0.0  # sensor noise is its own case below
    varied.duration = WINDOW
    if case == "no_damping":
        control = varied.controller
        control.params = dataclasses.replace(control.params, **NO_DAMPING)
    elif case == "long_period":
        varied.control_period = LONG_PERIOD
    scenarios.validate(varied)
    return _balance(varied)


def test_the_s_ipc_damping_passes_every_check_of_the_population():
    results = [_control_check("default", i) for i in VARIANTS]
    assert [r.violations for r in results] == [0] * len(VARIANTS)


@pytest.mark.parametrize("case", ["no_damping", "long_period"])
def test_control_cases_are_flagged(case):
    results = [_control_check(case, i) for i in VARIANTS]
    flagged = np.mean([r.violations > 0 for r in results])
    assert flagged >= DETECTION_RATE, [r.violations for r in results]
    # Not by a hair: at least a third of the steps.
    assert min(r.violations for r in results) > results[0].steps / 3
    if case == "no_damping":
        # The undamped s-IPC injects at its joints: from the second step of
        # each hold on, k i δ² beyond the plant's own sampling of the
        # springs. The closed loop does not show it: the contacts' and
        # the URDF's damping dissipate more (see run_energy_balance).
        assert all(r.controller_violations == r.violations for r in results)
        assert all(r.closed_loop_violations == 0 for r in results)
    else:
        # Five times too slow, the loop gains energy as a whole.
        assert all(r.closed_loop_violations > 0 for r in results)


def test_no_damping_is_flagged_in_every_window_of_a_long_run():
    # The population of 0.3 s windows of one undamped run: closing, the
    # release at 1.5 s, holding.
    scenario = _grasp(2.4)
    control = scenario.controller
    control.params = dataclasses.replace(control.params, **NO_DAMPING)
    balance = _balance(scenario)
    over = balance.checked & (balance.controller > balance.tolerance)
    windows = over.reshape(-1, round(WINDOW / 1e-3)).sum(axis=1)
    assert np.mean(windows > 0) >= DETECTION_RATE, windows


# -------------------------------------------- perturbations and their work


def _perturbed(kind):
    """A 0.9 s grasp (the ball on its support) perturbed from 0.4 s; the
    ports whose work must be accounted for."""
    if kind == "pull":
        pull = scenarios.FingertipPull(finger="index", force=3.0, start=0.4, end=0.7)
        return _grasp(0.9, fingertip_pulls=[pull]), ("pulls",)
    if kind == "push":
        push = scenarios.Disturbance(force=[0.0, 1.0, 0.0], start=0.4, end=0.7)
        return _grasp(0.9, disturbances=[push]), ("object_forces",)
    if kind == "cut":
        cut = scenarios.ContactLoss(finger="index", time=0.4)
        return _grasp(0.9, contact_loss=cut), ("cut",)
    raise ValueError(kind)


@pytest.mark.parametrize("kind", ["pull", "push", "cut"])
def test_a_perturbation_is_not_flagged_once_its_work_is_accounted_for(kind):
    scenario, ports = _perturbed(kind)
    balance = _balance(scenario)
    assert balance.violations == 0, balance.first_violation_time
    checked = balance.checked
    allowance = balance.tolerance + balance.contact_release
    for port in ports:
        assert np.abs(balance.work[port]).sum() > 1e-3
    # Dropping the perturbation's work flags the closed loop.
    dropped = balance.closed_loop + sum(balance.work[port] for port in ports)
    assert (checked & (dropped > allowance)).sum() >= 20


@pytest.mark.parametrize("time", [0.4, 0.4003])
def test_a_lock_is_accounted_for_on_a_plant_step_and_excluded_between(time):
    block = scenarios.FingerBlock(finger="index", time=time)
    balance = _balance(_grasp(0.6, finger_block=block))
    assert balance.violations == 0
    if time == 0.4:
        # The lock takes the finger's kinetic energy at step 400.
        assert balance.work["lock"][400] < -1e-6
        assert balance.steps == 599
    else:
        # Inside step 400: the hold of t = 0.4 s read the state before the
        # lock, which no sample shows; its four steps are not checked.
        assert not balance.work["lock"].any()
        assert not balance.checked[401:405].any() and balance.steps == 595
        assert any("steps 401-404 not checked" in note for note in balance.notes)


def test_sensor_noise_is_modelled_and_its_work_accounted_for():
    scenario = _grasp(0.5, joint_noise_std=0.002, noise_seed=3)
    balance = _balance(scenario)
    # The commands on the noisy readings are reproduced exactly ...
    assert balance.command_error < 1e-12
    assert np.abs(balance.work["noise"]).sum() > 1e-4
    # ... and the closed loop, the noise's work accounted for, is passive.
    assert balance.closed_loop_violations == 0


# -------------------------------------------------------------- the API


def test_a_run_without_its_context_or_a_joint_mapping_is_refused():
    scenario = _grasp(0.3)
    built, simulator = energy_balance.simulate_with_energy_logs(scenario)
    result = type("Result", (), {"built": built, "scenario": scenario})()
    with pytest.raises(ValueError, match="root context"):
        energy_balance.run_energy_balance(result)
    result.simulator = simulator  # one that keeps it
    assert energy_balance.run_energy_balance(result).violations == 0
    # runs.RunResult keeps it.
    run = runs.run_scenario(scenario, record_energy=True)
    assert energy_balance.run_energy_balance(run).steps == 299
    joint_mapping = scenarios.load_scenario("joint_mapping_ball_grasp")
    with pytest.raises(ValueError, match="not an s-IPC"):
        energy_balance.run_energy_balance(built, simulator.get_context(), joint_mapping)
