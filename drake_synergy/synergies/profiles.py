"""Synergy activation profiles z(t) with their exact time derivative.

A profile describes how the synergy activations z (n_z values) of a hand
evolve in time. Profiles are plain dataclasses that
`pydrake.common.yaml.yaml_load_typed` reads from scenario files; a field
typed `SynergyProfile` selects the kind by YAML tag:

    profile: !Knots {times: [0, 1, 2], values: [[0, 0], [1, 0.5], [1, 0]]}
    profile: !Ramp {start_time: 0.5, duration: 2, start: [0], end: [1.2]}
    profile: !Sinusoid {offset: [0.5], amplitude: [0.3], frequency_hz: 0.5}

Every profile holds its value (with zero velocity) before it starts and,
where it ends, after it ends. `evaluate` returns z and zdot, the exact time
derivative of z (the right derivative where z has a kink).
"""

import dataclasses
import math

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

_KNOT_INTERPOLATIONS = ("cubic", "linear", "pchip")
_RAMP_SHAPES = ("smooth", "linear")


@dataclasses.dataclass
class Knots:
    """z interpolated through knots (t_i, z_i)."""

    # Knot times (s), strictly increasing, at least two.
    times: list[float] = dataclasses.field(default_factory=list)
    # z at each knot: one row per knot, n_z values each.
    values: list[list[float]] = dataclasses.field(default_factory=list)
    # "cubic": the C2 cubic spline with zero velocity at the first and last
    # knot (PiecewisePolynomial.CubicWithContinuousSecondDerivatives with
    # clamped ends), so z and zdot stay continuous when the profile holds
    # its end values; "linear": piecewise linear (FirstOrderHold); "pchip":
    # the shape-preserving cubic (PiecewisePolynomial.CubicShapePreserving,
    # zero velocity at the ends), C1 and local: a knot's value changes only
    # the two segments beside it (the C2 spline changes them all), so two
    # profiles that differ from some knot on are equal before it.
    interpolation: str = "cubic"


@dataclasses.dataclass
class Ramp:
    """z moves from `start` to `end` during [start_time, start_time + duration]."""

    # Time the ramp starts (s).
    start_time: float = 0.0
    # Ramp duration (s), > 0.
    duration: float = 1.0
    # z before the ramp (n_z values).
    start: list[float] = dataclasses.field(default_factory=list)
    # z after the ramp (n_z values).
    end: list[float] = dataclasses.field(default_factory=list)
    # "smooth": the quintic minimum-jerk blend s = 10 tau^3 - 15 tau^4 +
    # 6 tau^5 (zero velocity and acceleration at both ends); "linear":
    # constant velocity (a kink at both ends).
    shape: str = "smooth"


@dataclasses.dataclass
class Sinusoid:
    """z = offset + amplitude sin(2 pi f (t - start_time) + phase)."""

    # Mean value (n_z values).
    offset: list[float] = dataclasses.field(default_factory=list)
    # Amplitude (n_z values).
    amplitude: list[float] = dataclasses.field(default_factory=list)
    # Frequency (Hz, >= 0): one for all synergies or n_z values.
    frequency_hz: list[float] | float = 1.0
    # Phase at start_time (rad, n_z values); empty means all zero.
    phase: list[float] = dataclasses.field(default_factory=list)
    # Before start_time z holds its start value (s).
    start_time: float = 0.0


# The profile kinds, a tagged union in YAML (!Knots, !Ramp, !Sinusoid).
SynergyProfile = Knots | Ramp | Sinusoid


def _check_n_z(n_z):
    if isinstance(n_z, bool) or not isinstance(n_z, int | np.integer) or n_z < 1:
        raise ValueError(f"n_z must be an integer >= 1, got {n_z!r}")


def _check_finite(value, name):
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")


def _check_vector(values, name, n_z):
    if len(values) != n_z:
        raise ValueError(f"{name} must have n_z = {n_z} values, got {len(values)}")
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{name} must be finite, got {list(values)}")


def _validate_knots(profile, n_z):
    times = profile.times
    if len(times) < 2:
        raise ValueError(f"Knots.times must have at least 2 times, got {len(times)}")
    if not all(math.isfinite(t) for t in times):
        raise ValueError(f"Knots.times must be finite, got {list(times)}")
    if any(
        later <= earlier for earlier, later in zip(times[:-1], times[1:], strict=True)
    ):
        raise ValueError(f"Knots.times must be strictly increasing, got {list(times)}")
    if len(profile.values) != len(times):
        raise ValueError(
            f"Knots.values must have one row per time ({len(times)}), "
            f"got {len(profile.values)}"
        )
    for i, row in enumerate(profile.values):
        _check_vector(row, f"Knots.values[{i}]", n_z)
    if profile.interpolation not in _KNOT_INTERPOLATIONS:
        raise ValueError(
            f"Knots.interpolation must be one of {_KNOT_INTERPOLATIONS}, "
            f"got {profile.interpolation!r}"
        )


def _validate_ramp(profile, n_z):
    _check_finite(profile.start_time, "Ramp.start_time")
    if not (math.isfinite(profile.duration) and profile.duration > 0.0):
        raise ValueError(
            f"Ramp.duration must be finite and > 0, got {profile.duration}"
        )
    _check_vector(profile.start, "Ramp.start", n_z)
    _check_vector(profile.end, "Ramp.end", n_z)
    if profile.shape not in _RAMP_SHAPES:
        raise ValueError(
            f"Ramp.shape must be one of {_RAMP_SHAPES}, got {profile.shape!r}"
        )


def _validate_sinusoid(profile, n_z):
    _check_vector(profile.offset, "Sinusoid.offset", n_z)
    _check_vector(profile.amplitude, "Sinusoid.amplitude", n_z)
    frequency = profile.frequency_hz
    if np.ndim(frequency) == 0:
        frequency = [frequency]
        _check_finite(frequency[0], "Sinusoid.frequency_hz")
    else:
        _check_vector(frequency, "Sinusoid.frequency_hz", n_z)
    if any(f < 0.0 for f in frequency):
        raise ValueError(f"Sinusoid.frequency_hz must be >= 0, got {frequency}")
    if profile.phase:
        _check_vector(profile.phase, "Sinusoid.phase", n_z)
    _check_finite(profile.start_time, "Sinusoid.start_time")


_VALIDATORS = {
    Knots: _validate_knots,
    Ramp: _validate_ramp,
    Sinusoid: _validate_sinusoid,
}


def validate(profile, n_z):
    """Raises ValueError unless `profile` is a well-formed profile of n_z values.

    Args:
        profile: A Knots, Ramp or Sinusoid.
        n_z: Number of synergies, >= 1.
    """
    _check_n_z(n_z)
    validator = _VALIDATORS.get(type(profile))
    if validator is None:
        raise ValueError(
            f"profile must be a Knots, Ramp or Sinusoid, got {type(profile).__name__}"
        )
    validator(profile, n_z)


def profile_size(profile):
    """Returns the number of synergies n_z a profile describes."""
    if isinstance(profile, Knots):
        size, field = (len(profile.values[0]) if profile.values else 0), "values"
    elif isinstance(profile, Ramp):
        size, field = len(profile.start), "start"
    elif isinstance(profile, Sinusoid):
        size, field = len(profile.offset), "offset"
    else:
        raise ValueError(
            f"profile must be a Knots, Ramp or Sinusoid, got {type(profile).__name__}"
        )
    if size == 0:
        raise ValueError(
            f"{type(profile).__name__}.{field} must not be empty (it sets n_z)"
        )
    return size


class _KnotsEvaluator:
    def __init__(self, profile, n_z):
        times = list(map(float, profile.times))
        samples = np.array(profile.values, dtype=float).T
        if profile.interpolation == "linear":
            self._z = PiecewisePolynomial.FirstOrderHold(times, samples)
        elif profile.interpolation == "pchip":
            self._z = PiecewisePolynomial.CubicShapePreserving(
                times, samples, zero_end_point_derivatives=True
            )
        else:
            rest = np.zeros((n_z, 1))
            self._z = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
                times, samples, rest, rest
            )
        self._zdot = self._z.derivative(1)
        self._start, self._end = times[0], times[-1]
        self._first, self._last = samples[:, 0].copy(), samples[:, -1].copy()

    def __call__(self, t):
        if t < self._start:
            return self._first.copy(), np.zeros_like(self._first)
        if t >= self._end:
            return self._last.copy(), np.zeros_like(self._last)
        return self._z.value(t)[:, 0], self._zdot.value(t)[:, 0]


class _RampEvaluator:
    def __init__(self, profile, n_z):
        self._start_time = float(profile.start_time)
        self._duration = float(profile.duration)
        self._start = np.array(profile.start, dtype=float)
        self._delta = np.array(profile.end, dtype=float) - self._start
        self._smooth = profile.shape == "smooth"

    def __call__(self, t):
        tau = (t - self._start_time) / self._duration
        if tau < 0.0 or tau >= 1.0:
            blend, rate = (0.0 if tau < 0.0 else 1.0), 0.0
        elif self._smooth:
            blend = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
            rate = 30.0 * (tau * (1.0 - tau)) ** 2 / self._duration
        else:
            blend, rate = tau, 1.0 / self._duration
        return self._start + blend * self._delta, rate * self._delta


class _SinusoidEvaluator:
    def __init__(self, profile, n_z):
        self._offset = np.array(profile.offset, dtype=float)
        self._amplitude = np.array(profile.amplitude, dtype=float)
        self._omega = 2.0 * np.pi * np.broadcast_to(profile.frequency_hz, (n_z,))
        self._phase = np.array(profile.phase or [0.0] * n_z, dtype=float)
        self._start_time = float(profile.start_time)

    def __call__(self, t):
        if t < self._start_time:
            z = self._offset + self._amplitude * np.sin(self._phase)
            return z, np.zeros_like(z)
        angle = self._omega * (t - self._start_time) + self._phase
        return (
            self._offset + self._amplitude * np.sin(angle),
            self._amplitude * self._omega * np.cos(angle),
        )


_EVALUATORS = {
    Knots: _KnotsEvaluator,
    Ramp: _RampEvaluator,
    Sinusoid: _SinusoidEvaluator,
}


def make_evaluator(profile, n_z=None):
    """Validates a profile and returns its evaluator t -> (z, zdot).

    The evaluator precomputes what it can (the knots' polynomials), so build
    it once and call it every step.

    Args:
        profile: A Knots, Ramp or Sinusoid.
        n_z: Expected number of synergies; taken from the profile if None.

    Returns:
        A function of the time t (s) returning z and zdot, each (n_z,).
    """
    if n_z is None:
        n_z = profile_size(profile)
    validate(profile, n_z)
    return _EVALUATORS[type(profile)](profile, n_z)


def evaluate(profile, t):
    """Returns (z, zdot) of a profile at time t (s), each of shape (n_z,).

    zdot is the exact time derivative of z (the right derivative at a kink).
    For repeated evaluation use `make_evaluator`.
    """
    if not math.isfinite(t):
        raise ValueError(f"t must be finite, got {t}")
    return make_evaluator(profile)(float(t))
