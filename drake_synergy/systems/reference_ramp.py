"""Motor set points that follow the CLIK's references at a bounded rate."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_synergy.s5fh.clik_kernels import set_point_step_kernel


class ReferenceRamp(LeafSystem):
    """The motor set points: each moves towards its reference at a bounded
    rate (a hand's low-level trajectory generation) and stops for good once
    the CLIK freezes its motor (§IV-C: the applied reference is held).

    .. pydrake_system::

        name: ReferenceRamp
        input_ports:
        - motor_references
        - frozen
        output_ports:
        - set_points

    Args:
        m0: Initial set points (n,), the motors at rest (rad).
        rate: Largest set-point speed of any motor, > 0 (rad/s).
        period: Update period, > 0 (s).
    """

    def __init__(self, m0, rate, period):
        super().__init__()
        rate = np.asarray(rate, dtype=float)
        if rate.shape not in ((), (len(m0),)):
            raise ValueError(
                f"rate must be a scalar or one per motor ({len(m0)},), got shape "
                f"{rate.shape}"
            )
        if not (np.all(rate > 0) and period > 0):
            raise ValueError(f"rate and period must be > 0, got {rate}, {period}")
        # A scalar, or one rate per motor (scaled to each motor's
        # travel so that every finger arrives together).
        self._max_step = np.ascontiguousarray(
            np.broadcast_to(rate * period, (len(m0),)), dtype=float
        )
        self._out = np.empty(len(m0))  # set_value copies it
        self._set_points = self.DeclareDiscreteState(np.asarray(m0, dtype=float))
        self._references = self.DeclareVectorInputPort("motor_references", len(m0))
        self._frozen = self.DeclareVectorInputPort("frozen", len(m0))
        self.DeclareStateOutputPort("set_points", self._set_points)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _update(self, context, discrete_state):
        # m + clip(references - m, -max_step, max_step), frozen motors held
        # (s5fh.clik_kernels.set_point_step_kernel, one compiled call).
        set_point_step_kernel(
            context.get_discrete_state(self._set_points).get_value(),
            self._references.Eval(context),
            self._frozen.Eval(context),
            self._max_step,
            self._out,
        )
        discrete_state.set_value(self._set_points, self._out)
