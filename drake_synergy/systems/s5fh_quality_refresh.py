"""The S5FH synergy CLIK's quality-gradient refreshes, spread over ticks.

A mixin of systems.S5fhSynergyClik (it reads the CLIK's discrete-state
indices and models): every ``quality_period`` one refresh of ∇_sigma V by
central differences, its 2 n_s + 1 evaluations one a tick, so that no tick
pays for a whole gradient. ``_refresh_quality`` differentiates the
fingertip-centroid model about a sigma, ``_refresh_object_quality`` the
object model about the measured motors (s5fh.object_quality).
"""

from __future__ import annotations

import numpy as np

from drake_synergy.s5fh import grasp_quality


class QualityRefreshes:
    """The refresh steps (see the module docstring)."""

    def _refresh_quality(self, state, discrete_state, sigma):
        """Advances the ∇V refresh by one evaluation; returns the gradient
        to use this tick."""
        tick, evaluation = state.get_vector(self._ticks).get_value()
        tick, evaluation = int(tick), int(evaluation)
        gradient = state.get_vector(self._gradient).get_value()
        if tick % self._quality_ticks == 0:
            evaluation = 0
            discrete_state.set_value(self._sigma_q, sigma)
            sigma_q = sigma
        else:
            sigma_q = state.get_vector(self._sigma_q).get_value()
        if evaluation < self._n_evaluations:
            warm = state.get_vector(self._warm).get_value()
            point = sigma_q.copy()
            if evaluation > 0:
                coordinate, sign = divmod(evaluation - 1, 2)
                point[coordinate] += self._h if sign == 0 else -self._h
            # All-zero forces: no centre solved yet, use the solver's start
            # and solve fully. Later centres start from the previous
            # refresh's optimum, which moves little in one quality period:
            # grasp_quality.CENTRE_NEWTON_STEPS steps track it (and bound the
            # tick's cost). The perturbed points are evaluated at the
            # centre's internal forces, with grasp_quality.PERTURBED_NEWTON_STEPS
            # solver steps (the envelope theorem, see
            # grasp_quality.quality_gradient).
            solved = warm.any()
            if evaluation == 0:
                steps = grasp_quality.CENTRE_NEWTON_STEPS if solved else 50
            else:
                steps = grasp_quality.PERTURBED_NEWTON_STEPS
            result = self._evaluate_quality(point, warm if solved else None, steps)
            values = discrete_state.get_mutable_vector(self._values).get_mutable_value()
            values[evaluation] = result.v_star
            if evaluation == 0:
                discrete_state.set_value(self._warm, result.internal_forces)
            evaluation += 1
            if evaluation == self._n_evaluations:
                gradient = (values[1::2] - values[2::2]) / (2.0 * self._h)
                discrete_state.set_value(self._gradient, gradient)
                discrete_state.set_value(self._quality, values[:1])
        discrete_state.set_value(self._ticks, [tick + 1, evaluation])
        return gradient

    def _refresh_object_quality(self, state, discrete_state, m, free):
        """Advances the object model's ∇V refresh by one evaluation (at the
        measured motors and free mask of the refresh's first tick); returns
        the gradient to use this tick."""
        # Read-only views of the state (DiscreteValues.value); the idle ticks
        # between refreshes read only the counters and the gradient.
        tick, evaluation = state.value(self._ticks).tolist()
        tick, evaluation = int(tick), int(evaluation)
        gradient = state.value(self._gradient)
        if tick % self._quality_ticks == 0:
            evaluation = 0
            discrete_state.set_value(self._m_q, m)
            discrete_state.set_value(self._free_q, free.astype(float))
            m_q, free_q = m, free
        elif evaluation < self._n_evaluations:
            m_q = state.value(self._m_q)
            free_q = state.value(self._free_q) > 0.5
        if evaluation < self._n_evaluations:
            model = self._object_quality
            warm = state.value(self._warm)
            if evaluation == 0:
                # The centre, solved from the last centre's internal forces.
                v, internal = model.value(m_q, free_q, warm if warm.any() else None)
                discrete_state.set_value(self._warm, internal)
            else:
                # The perturbed postures at the centre's internal forces
                # (the envelope theorem, grasp_quality.quality_gradient).
                coordinate, sign = divmod(evaluation - 1, 2)
                step = self._h if sign == 0 else -self._h
                # m_q + step diag(free) S_s e_i inside the motor range (the
                # ufuncs of np.clip; free * column is np.where(free, column, 0)).
                point = free_q * self._synergy_columns[coordinate]
                point *= step
                point += m_q
                np.maximum(point, self._lower, out=point)
                np.minimum(point, self._upper, out=point)
                v, _ = model.value(
                    point, free_q, warm, grasp_quality.PERTURBED_NEWTON_STEPS
                )
            values = discrete_state.get_mutable_value(self._values)
            values[evaluation] = v
            evaluation += 1
            if evaluation == self._n_evaluations:
                raw = (values[1::2] - values[2::2]) / (2.0 * self._h)
                if not free_q.any():
                    raw = np.zeros_like(raw)
                gradient = model.deadband.apply(raw, values[0])
                discrete_state.set_value(self._gradient, gradient)
                discrete_state.set_value(self._quality, values[:1])
        counters = self._tick_counters
        counters[0], counters[1] = tick + 1, evaluation
        discrete_state.set_value(self._ticks, counters)
        return gradient
