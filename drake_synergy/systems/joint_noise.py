"""Joint-sensor noise: what a controller reads instead of the true state."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class JointSensorNoise(LeafSystem):
    """Adds zero-mean Gaussian noise to joint positions (and velocities).

    .. pydrake_system::

        name: JointSensorNoise
        input_ports:
        - state_in
        output_ports:
        - state

    The noise is a deterministic function of (seed, sample index) with a new
    sample every ``period`` s (held in between), so a run is reproducible
    whatever else runs in the process.

    Args:
        n_q: number of positions (the first n_q entries of the state).
        position_std: standard deviation on positions (rad), >= 0.
        velocity_std: standard deviation on velocities (rad/s), >= 0.
        seed: the noise seed.
        period: sample period (s), > 0.
    """

    def __init__(self, *, n_q, position_std, velocity_std=0.0, seed=0, period=1e-3):
        super().__init__()
        if not (position_std >= 0 and velocity_std >= 0 and period > 0):
            raise ValueError(
                "position_std and velocity_std must be >= 0 and period > 0, got "
                f"{position_std}, {velocity_std}, {period}"
            )
        self._std = np.concatenate(
            [np.full(n_q, position_std), np.full(n_q, velocity_std)]
        )
        self._seed, self._period = int(seed), period
        self._input = self.DeclareVectorInputPort("state_in", 2 * n_q)
        self.DeclareVectorOutputPort("state", BasicVector(2 * n_q), self._calc)

    def _calc(self, context, output):
        k = int(np.floor(context.get_time() / self._period + 1e-9))
        rng = np.random.default_rng([self._seed, k])
        x = self._input.Eval(context)
        output.SetFromVector(x + self._std * rng.standard_normal(x.size))
