"""Synergy activations from Meshcat sliders, for interactive use."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem


def rate_limited_step(z, target, max_step):
    """z moved towards target by at most max_step per entry (arrays)."""
    return z + np.clip(target - z, -max_step, max_step)


class SynergySliders(LeafSystem):
    """Outputs synergy activations set by hand on Meshcat sliders.

    .. pydrake_system::

        name: SynergySliders
        output_ports:
        - z
        - zdot

    A drop-in for SynergySource: the same ports, driven by one Meshcat
    slider per synergy ("Synergy 1", ...) instead of a profile. Every
    ``period`` seconds z moves towards the sliders' values by at most
    ``max_rate * period`` per synergy (a slider dragged far does not step the
    hand), and zdot is that step divided by ``period``, held until the next
    update: integrated over the run, zdot gives exactly the change of z, so
    the mapper's twist and the references integrated from it stay consistent
    with z. Both are discrete state, read back by the outputs.

    Args:
        meshcat: The Meshcat that shows the sliders (they are added here).
        initial: z at t = 0 (n_z,); also the sliders' start values.
        lower, upper: Slider ranges, scalars or (n_z,) (lower < upper).
        max_rate: Largest |zdot| per synergy, > 0, 1/s.
        period: Update period, > 0, s.
        step: Slider resolution.
    """

    def __init__(
        self,
        *,
        meshcat,
        initial,
        lower=-1.0,
        upper=1.0,
        max_rate=1.0,
        period=0.01,
        step=0.01,
    ):
        super().__init__()
        initial = np.asarray(initial, dtype=float)
        if initial.ndim != 1 or initial.size == 0 or not np.all(np.isfinite(initial)):
            raise ValueError(
                f"initial must be a finite (n_z,) vector, n_z >= 1, got {initial!r}"
            )
        n_z = initial.size
        lower = np.broadcast_to(np.asarray(lower, dtype=float), (n_z,))
        upper = np.broadcast_to(np.asarray(upper, dtype=float), (n_z,))
        if not np.all(np.isfinite(lower) & np.isfinite(upper) & (lower < upper)):
            raise ValueError(
                f"lower < upper must hold for every synergy, got {lower} and {upper}"
            )
        if np.any(initial < lower) or np.any(initial > upper):
            raise ValueError(
                f"initial must lie in [lower, upper], got {initial} outside "
                f"[{lower}, {upper}]"
            )
        for name, value in (("max_rate", max_rate), ("period", period), ("step", step)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value}")
        self._meshcat = meshcat
        self._names = [f"Synergy {i + 1}" for i in range(n_z)]
        for name, lo, hi, z0 in zip(self._names, lower, upper, initial, strict=True):
            meshcat.AddSlider(name, float(lo), float(hi), float(step), float(z0))
        self._max_step = float(max_rate) * float(period)
        self._period = float(period)
        self._n = n_z
        self._state = self.DeclareDiscreteState(np.concatenate([initial, 0 * initial]))
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)
        state = {self.xd_ticket()}
        self.DeclareVectorOutputPort(
            "z", n_z, self._output(slice(0, n_z)), prerequisites_of_calc=state
        )
        self.DeclareVectorOutputPort(
            "zdot", n_z, self._output(slice(n_z, 2 * n_z)), prerequisites_of_calc=state
        )

    @property
    def slider_names(self) -> list[str]:
        return list(self._names)

    def slider_values(self) -> np.ndarray:
        """The sliders' current values (n_z,)."""
        return np.array([self._meshcat.GetSliderValue(n) for n in self._names])

    def remove_sliders(self) -> None:
        for name in self._names:
            self._meshcat.DeleteSlider(name)

    def _output(self, rows):
        def calc(context, output):
            output.SetFromVector(context.get_discrete_state(self._state).value()[rows])

        return calc

    def _update(self, context, discrete_state):
        z = context.get_discrete_state(self._state).value()[: self._n]
        z_next = rate_limited_step(z, self.slider_values(), self._max_step)
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            np.concatenate([z_next, (z_next - z) / self._period])
        )
