"""Stops a simulation before a non-finite command reaches the plant."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class NonFiniteCommandError(RuntimeError):
    """A controller produced NaN or Inf."""


def check_finite(values, *, system, port: str, context) -> None:
    """Raises NonFiniteCommandError naming ``system``, ``port`` and the
    simulated time when ``values`` holds NaN or Inf (controllers call it on
    their command before it can reach a plant)."""
    if not np.all(np.isfinite(values)):
        bad = np.flatnonzero(~np.isfinite(values)).tolist()
        raise NonFiniteCommandError(
            f"{system.get_name() or type(system).__name__}.{port} holds a "
            f"non-finite value at t = {context.get_time():.4f} s (entries {bad}); "
            "stopping before any command reaches the plant"
        )


class FiniteGuard(LeafSystem):
    """Passes a vector through; raises on NaN/Inf, naming its source.

    .. pydrake_system::

        name: FiniteGuard
        input_ports:
        - u_in
        output_ports:
        - u

    Args:
        size: vector size.
        source: "<system>.<port>" of the guarded signal, for the message.
    """

    def __init__(self, *, size: int, source: str):
        super().__init__()
        self._source = source
        self._input = self.DeclareVectorInputPort("u_in", size)
        self.DeclareVectorOutputPort("u", BasicVector(size), self._calc)

    def _calc(self, context, output):
        u = self._input.Eval(context)
        if not np.all(np.isfinite(u)):
            bad = np.flatnonzero(~np.isfinite(u)).tolist()
            raise NonFiniteCommandError(
                f"{self._source} produced a non-finite value at t = "
                f"{context.get_time():.4f} s (entries {bad}); stopping before it "
                "reaches the plant"
            )
        output.SetFromVector(u)

    @staticmethod
    def Insert(builder, port, source: str):
        """Adds a guard after ``port``; returns the guarded output port."""
        guard = builder.AddSystem(FiniteGuard(size=port.size(), source=source))
        guard.set_name(f"finite_guard({source})")
        builder.Connect(port, guard.get_input_port())
        return guard.get_output_port()
