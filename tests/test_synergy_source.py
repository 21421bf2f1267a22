import dataclasses
import textwrap

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from drake_synergy.synergies.profiles import (
    Knots,
    Ramp,
    Sinusoid,
    SynergyProfile,
    evaluate,
    make_evaluator,
    validate,
)
from drake_synergy.systems.synergy_source import SynergySource

KNOTS = Knots(
    times=[0.5, 1.0, 2.5, 3.0], values=[[0, 1], [1, -0.5], [0.3, 0.2], [0.8, 0]]
)


def profiles():
    yield KNOTS
    yield dataclasses.replace(KNOTS, interpolation="linear")
    yield Ramp(
        start_time=0.4, duration=1.5, start=[0.1, -0.2, 0.0], end=[1.2, 0.3, -0.7]
    )
    yield Ramp(start_time=0.4, duration=1.5, start=[0.1], end=[1.2], shape="linear")
    yield Sinusoid(
        offset=[0.5, -0.1],
        amplitude=[0.3, 0.2],
        frequency_hz=0.7,
        phase=[0.2, -1.0],
        start_time=0.6,
    )
    yield Sinusoid(offset=[0.5, 0.0], amplitude=[0.3, 1.0], frequency_hz=[0.7, 2.0])


def kinks(profile):
    """Times where z is only piecewise smooth."""
    if isinstance(profile, Knots):
        return profile.times if profile.interpolation == "linear" else []
    if isinstance(profile, Ramp):
        end = profile.start_time + profile.duration
        return [profile.start_time, end] if profile.shape == "linear" else []
    return [profile.start_time]


@pytest.mark.parametrize("profile", list(profiles()), ids=lambda p: type(p).__name__)
def test_zdot_equals_central_differences(profile):
    h = 1e-6
    checked = 0
    for t in np.linspace(-0.3, 4.0, 97):
        if any(abs(t - kink) < 2 * h for kink in kinks(profile)):
            continue
        z, zdot = evaluate(profile, t)
        z_plus, _ = evaluate(profile, t + h)
        z_minus, _ = evaluate(profile, t - h)
        np.testing.assert_allclose(zdot, (z_plus - z_minus) / (2 * h), atol=1e-7)
        checked += 1
    assert checked > 90


def test_knots_are_hit_and_held():
    for interpolation in ("cubic", "linear"):
        profile = dataclasses.replace(KNOTS, interpolation=interpolation)
        for t, value in zip(profile.times, profile.values, strict=True):
            np.testing.assert_allclose(evaluate(profile, t)[0], value, atol=1e-12)
        for t, value in ((-1.0, profile.values[0]), (10.0, profile.values[-1])):
            z, zdot = evaluate(profile, t)
            np.testing.assert_array_equal(z, value)
            np.testing.assert_array_equal(zdot, 0.0)
    # Clamped cubic: zero velocity at the first and last knot.
    np.testing.assert_allclose(evaluate(KNOTS, 0.5)[1], 0.0, atol=1e-12)
    np.testing.assert_allclose(evaluate(KNOTS, 3.0 - 1e-12)[1], 0.0, atol=1e-9)


def test_knots_closed_forms():
    linear = Knots(times=[1.0, 3.0], values=[[2.0], [6.0]], interpolation="linear")
    z, zdot = evaluate(linear, 1.5)
    assert z[0] == pytest.approx(3.0) and zdot[0] == pytest.approx(2.0)
    # Two clamped knots: the cubic Hermite blend 3 tau^2 - 2 tau^3.
    cubic = dataclasses.replace(linear, interpolation="cubic")
    z, zdot = evaluate(cubic, 1.5)
    assert z[0] == pytest.approx(2.0 + 4.0 * (3 * 0.25**2 - 2 * 0.25**3), abs=1e-12)
    assert zdot[0] == pytest.approx(4.0 * (6 * 0.25 - 6 * 0.25**2) / 2.0, abs=1e-12)


def test_ramp_closed_forms():
    smooth = Ramp(start_time=1.0, duration=2.0, start=[1.0, 0.0], end=[3.0, -1.0])
    z, zdot = evaluate(smooth, 2.0)
    np.testing.assert_allclose(z, [2.0, -0.5], atol=1e-15)
    np.testing.assert_allclose(zdot, np.array([2.0, -1.0]) * 30 / 16 / 2.0, atol=1e-15)
    for t, value in ((0.5, smooth.start), (3.0, smooth.end), (9.0, smooth.end)):
        z, zdot = evaluate(smooth, t)
        np.testing.assert_array_equal(z, value)
        np.testing.assert_array_equal(zdot, 0.0)
    linear = dataclasses.replace(smooth, shape="linear")
    z, zdot = evaluate(linear, 1.5)
    np.testing.assert_allclose(z, [1.5, -0.25], atol=1e-15)
    np.testing.assert_allclose(zdot, [1.0, -0.5], atol=1e-15)


def test_sinusoid_closed_forms():
    profile = Sinusoid(
        offset=[1.0, 0.0],
        amplitude=[0.5, 2.0],
        frequency_hz=[0.25, 1.0],
        start_time=2.0,
    )
    z, zdot = evaluate(profile, 3.0)
    np.testing.assert_allclose(z, [1.5, 0.0], atol=1e-14)
    np.testing.assert_allclose(zdot, [0.0, 4 * np.pi], atol=1e-14)
    z, zdot = evaluate(profile, 0.0)
    np.testing.assert_array_equal(z, [1.0, 0.0])
    np.testing.assert_array_equal(zdot, [0.0, 0.0])


def test_profiles_load_from_yaml():
    @dataclasses.dataclass
    class Holder:
        profiles: list[SynergyProfile] = dataclasses.field(default_factory=list)

    data = textwrap.dedent(
        """
        profiles:
        - !Knots {times: [0, 1], values: [[0, 0], [1, 0.5]], interpolation: linear}
        - !Ramp {start_time: 0.5, duration: 2, start: [0], end: [1.2]}
        - !Sinusoid {offset: [0.5], amplitude: [0.3], frequency_hz: [0.5]}
        """
    )
    dut = yaml_load_typed(schema=Holder, data=data).profiles
    assert dut == [
        Knots(
            times=[0.0, 1.0], values=[[0.0, 0.0], [1.0, 0.5]], interpolation="linear"
        ),
        Ramp(start_time=0.5, duration=2.0, start=[0.0], end=[1.2]),
        Sinusoid(offset=[0.5], amplitude=[0.3], frequency_hz=[0.5]),
    ]
    np.testing.assert_allclose(evaluate(dut[0], 0.5)[0], [0.5, 0.25])


@pytest.mark.parametrize(
    "profile, n_z, message",
    [
        (Knots(times=[0.0], values=[[0.0]]), 1, "Knots.times must have at least 2"),
        (
            Knots(times=[0.0, 0.0], values=[[0.0], [1.0]]),
            1,
            "Knots.times must be strictly increasing",
        ),
        (
            Knots(times=[1.0, 0.0], values=[[0.0], [1.0]]),
            1,
            "Knots.times must be strictly increasing",
        ),
        (
            Knots(times=[0.0, np.nan], values=[[0.0], [1.0]]),
            1,
            "Knots.times must be finite",
        ),
        (
            Knots(times=[0.0, 1.0], values=[[0.0]]),
            1,
            r"Knots.values must have one row per time \(2\)",
        ),
        (
            Knots(times=[0.0, 1.0], values=[[0.0], [1.0, 2.0]]),
            1,
            r"Knots.values\[1\] must have n_z = 1",
        ),
        (
            Knots(times=[0.0, 1.0], values=[[0.0], [np.inf]]),
            1,
            r"Knots.values\[1\] must be finite",
        ),
        (
            Knots(times=[0.0, 1.0], values=[[0.0], [1.0]], interpolation="quadratic"),
            1,
            "Knots.interpolation",
        ),
        (
            Ramp(duration=0.0, start=[0.0], end=[1.0]),
            1,
            "Ramp.duration must be finite and > 0",
        ),
        (
            Ramp(start_time=np.inf, start=[0.0], end=[1.0]),
            1,
            "Ramp.start_time must be finite",
        ),
        (Ramp(start=[0.0], end=[1.0]), 2, "Ramp.start must have n_z = 2"),
        (Ramp(start=[0.0], end=[1.0, 2.0]), 1, "Ramp.end must have n_z = 1"),
        (Ramp(start=[0.0], end=[1.0], shape="cubic"), 1, "Ramp.shape"),
        (
            Sinusoid(offset=[0.0], amplitude=[]),
            1,
            "Sinusoid.amplitude must have n_z = 1",
        ),
        (
            Sinusoid(offset=[0.0], amplitude=[1.0], frequency_hz=-1.0),
            1,
            "Sinusoid.frequency_hz must be >= 0",
        ),
        (
            Sinusoid(offset=[0.0], amplitude=[1.0], frequency_hz=[1.0, 2.0]),
            1,
            "Sinusoid.frequency_hz must have n_z = 1",
        ),
        (
            Sinusoid(offset=[0.0], amplitude=[1.0], phase=[0.0, 1.0]),
            1,
            "Sinusoid.phase must have n_z = 1",
        ),
        (
            Sinusoid(offset=[0.0], amplitude=[1.0], start_time=np.nan),
            1,
            "Sinusoid.start_time must be finite",
        ),
        (Ramp(start=[0.0], end=[1.0]), 0, "n_z must be an integer >= 1"),
        ("ramp", 1, "profile must be a Knots, Ramp or Sinusoid"),
    ],
)
def test_validate_errors(profile, n_z, message):
    with pytest.raises(ValueError, match=message):
        validate(profile, n_z)


def test_evaluate_errors():
    with pytest.raises(ValueError, match="Ramp.start must not be empty"):
        evaluate(Ramp(), 0.0)
    with pytest.raises(ValueError, match="t must be finite"):
        evaluate(KNOTS, np.nan)
    validate(KNOTS, 2)  # well formed
    with pytest.raises(ValueError, match="Knots.values"):
        make_evaluator(KNOTS, n_z=3)


def build(profile, n_z):
    builder = DiagramBuilder()
    source = SynergySource.AddToBuilder(builder=builder, n_z=n_z, profile=profile)
    logger = LogVectorOutput(source.GetOutputPort("zdot"), builder, 0.1)
    return builder.Build(), source, logger


@pytest.mark.parametrize("profile", list(profiles()), ids=lambda p: type(p).__name__)
def test_source_outputs_follow_the_profile(profile):
    n_z = len(evaluate(profile, 0.0)[0])
    diagram, dut, logger = build(profile, n_z)
    assert dut.get_name() == "synergy_source"
    assert dut.num_input_ports() == 0
    assert [dut.get_output_port(i).get_name() for i in range(2)] == ["z", "zdot"]
    assert dut.GetOutputPort("z").size() == n_z
    simulator = Simulator(diagram)
    context = dut.GetMyContextFromRoot(simulator.get_mutable_context())
    for t in (0.0, 0.55, 1.3, 2.7, 3.5):
        simulator.AdvanceTo(t)
        z, zdot = evaluate(profile, t)
        np.testing.assert_array_equal(dut.GetOutputPort("z").Eval(context), z)
        np.testing.assert_array_equal(dut.GetOutputPort("zdot").Eval(context), zdot)
    log = logger.FindLog(simulator.get_context())
    assert log.sample_times()[-1] == pytest.approx(3.5)
    for t, zdot in zip(log.sample_times(), log.data().T, strict=True):
        np.testing.assert_allclose(zdot, evaluate(profile, t)[1], atol=1e-12)


def test_source_rejects_mismatched_profile():
    with pytest.raises(ValueError, match="Ramp.start must have n_z = 3"):
        SynergySource(n_z=3, profile=Ramp(start=[0.0], end=[1.0]))
    builder = DiagramBuilder()
    dut = SynergySource.AddToBuilder(
        builder=builder, n_z=1, profile=Ramp(start=[0.0], end=[1.0]), name="z_source"
    )
    assert dut.get_name() == "z_source"
