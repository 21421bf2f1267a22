"""Per-step cost of the S5FH low level and synergy CLIK (µs).

    python benchmarks/bench_s5fh.py

The CLIK's periodic update is evaluated on a moving motor input (so no cache
hides work) and its result written back into the context, so that the
quality refresh advances as in a simulation.
"""

from __future__ import annotations

import time

import numpy as np

from drake_synergy.benchmarks.eval_timing import eval_cost_us
from drake_synergy.hands import models
from drake_synergy.s5fh import motor_model, synergy_clik
from drake_synergy.systems.s5fh_clik_config import S5fhClikConfig
from drake_synergy.systems.s5fh_motor_servo import (
    S5fhLinearMotorServo,
    S5fhMotorServo,
)
from drake_synergy.systems.s5fh_synergy_clik import S5fhSynergyClik

_SPEC = models.hand_spec("schunk_s5fh")


def _synergies():
    """A synergy basis for the benchmark: a random orthonormal S_s (9 x 3)
    and the middle of the motor range as mean."""
    lower, upper = motor_model.motor_range(_SPEC)
    S_s = np.linalg.qr(np.random.default_rng(0).normal(size=(9, 3)))[0]
    return S_s, 0.5 * (lower + upper), upper - lower


def _clik(with_quality: bool, quality_period: float):
    S_s, m_bar, _ = _synergies()
    kinematics = synergy_clik.S5fhKinematics(_SPEC)
    kinematics.set_motors(m_bar + 0.3 * S_s[:, 0])
    x_d = kinematics.tips().reshape(-1).copy()
    config = S5fhClikConfig(
        k=2000.0,
        alpha_c=0.005,
        alpha_q=0.005 if with_quality else 0.0,
        period=1e-3,
        quality_period=quality_period,
    )
    return S5fhSynergyClik(
        config, synergies_S_s=S_s, motor_mean=m_bar, x_d=x_d, sigma0=np.zeros(3)
    )


def clik_step_cost_us(
    with_quality: bool, n: int = 2000, quality_period: float = 0.02
) -> dict[str, float]:
    """Median µs of one CLIK update; with the quality term also the medians
    over the ticks that evaluate V* (``quality_tick``: the 2 n_s perturbed
    evaluations of a refresh and its centre solve), over the centre solves
    alone (``centre_tick``) and over the other ticks (``plain_tick``).

    Returns:
        {"all": median, "mean": mean (the refresh amortised over the
        ticks), "quality_tick": ..., "centre_tick": ..., "plain_tick": ...}
        (µs; the last three only with_quality).
    """
    dut = _clik(with_quality, quality_period)
    context = dut.CreateDefaultContext()
    _, m_bar, span = _synergies()
    m_value = dut.GetInputPort("motor_positions").FixValue(context, m_bar)
    dut.GetInputPort("motor_currents").FixValue(context, np.zeros(9))
    n_evaluations = 2 * 3 + 1
    ticks_per_refresh = round(quality_period / 1e-3)
    times = np.empty(n)
    for i in range(n):
        m = m_bar + 0.05 * span * np.sin(1e-3 * i * np.arange(1, 10))
        start = time.perf_counter()
        m_value.GetMutableData().set_value(m)
        update = dut.EvalUniquePeriodicDiscreteUpdate(context)
        context.SetDiscreteState(update)
        times[i] = time.perf_counter() - start
    # "mean": every tick's share of the work the ticks trigger (the quality
    # refresh's V* solves included), the median hides them.
    result = {
        "all": float(np.median(times) * 1e6),
        "mean": float(np.mean(times) * 1e6),
    }
    if with_quality:
        phase = np.arange(n) % ticks_per_refresh
        is_quality = phase < n_evaluations
        result["quality_tick"] = float(np.median(times[is_quality]) * 1e6)
        result["centre_tick"] = float(np.median(times[phase == 0]) * 1e6)
        result["plain_tick"] = float(np.median(times[~is_quality]) * 1e6)
    return result


def servo_step_cost_us(n: int = 5000, linear: bool = False) -> float:
    """Median µs of one servo step: actuation, motor positions and motor
    currents evaluated after a change of the hand state (``linear``: the
    C++-primitive S5fhLinearMotorServo)."""
    dut = S5fhLinearMotorServo() if linear else S5fhMotorServo()
    context = dut.CreateDefaultContext()
    state_value = dut.GetInputPort("hand_state").FixValue(context, np.zeros(40))
    dut.GetInputPort("motor_references").FixValue(context, np.full(9, 0.3))
    ports = [
        dut.GetOutputPort(name)
        for name in ("actuation", "motor_positions", "motor_currents")
    ]
    states = [np.full(40, 1e-4 * i) for i in range(n)]
    return eval_cost_us(context, ports, [(state_value, states)])


def main() -> None:
    plain = clik_step_cost_us(False)
    quality = clik_step_cost_us(True)
    print(f"S5fhSynergyClik, no quality term: {plain['all']:.1f} µs/step")
    print(
        "S5fhSynergyClik, quality term: "
        f"{quality['plain_tick']:.1f} µs/step, "
        f"{quality['quality_tick']:.1f} µs on a V* evaluation tick "
        f"({quality['centre_tick']:.1f} µs on the centre solve of a refresh)"
    )
    print(f"S5fhMotorServo: {servo_step_cost_us():.1f} µs/step")
    print(f"S5fhLinearMotorServo: {servo_step_cost_us(linear=True):.1f} µs/step")


if __name__ == "__main__":
    main()
