"""One logger for many signals: a Drake system per signal costs at every
plant step (~1 µs for a C++ VectorLogSink, ~2 µs for a Python system, even
when idle), so a diagram with a dozen logs pays more for the loggers than
for its controllers."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem, PortDataType, ValueProducer


def pose_to_vector(X: RigidTransform) -> np.ndarray:
    """A RigidTransform as [x, y, z, qw, qx, qy, qz]."""
    return np.concatenate([X.translation(), X.rotation().ToQuaternion().wxyz()])


class _Log:
    """The samples of one context: times and one row list per signal."""

    def __init__(self, names):
        self.times = []
        self.rows = {name: [] for name in names}


class SignalRecorder(LeafSystem):
    """Samples named signals every ``period`` seconds into one log.

    .. pydrake_system::

        name: SignalRecorder
        input_ports:
        - <name> (one per recorded signal)

    Declare the signals with ``record`` before the diagram is built; each
    becomes an input port of that name. A signal is sampled at t = 0 and
    every ``period`` after (like VectorLogSink's periodic publish), as a
    vector: vector ports as they are, abstract ports through their
    ``to_vector`` function (a RigidTransform by default as
    [x, y, z, qw, qx, qy, qz]). The log lives in the Context, so every
    Simulator of the diagram has its own.

    Args:
        period: Sampling period, s (> 0).
    """

    def __init__(self, period: float):
        super().__init__()
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"SignalRecorder period must be > 0 s, got {period}")
        self._period = float(period)
        self._signals = []  # (name, input port, to_vector or None)
        # A cache entry that depends on nothing holds the per-context log
        # (VectorLogSink keeps its per-context log the same way).
        self._log_entry = self.DeclareCacheEntry(
            "log",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(_Log([])),
                calc=lambda context, value: None,
            ),
            {self.nothing_ticket()},
        )
        self.DeclarePeriodicPublishEvent(self._period, 0.0, self._sample)

    @property
    def period(self) -> float:
        return self._period

    def record(
        self,
        builder,
        port,
        name: str,
        *,
        to_vector: Callable | None = None,
        model_value: AbstractValue | None = None,
    ):
        """Declares the signal ``name`` and connects ``port`` to it.

        Args:
            builder: The DiagramBuilder that holds this system and ``port``.
            port: A vector or abstract output port.
            name: The signal's (unique) name.
            to_vector: For an abstract port, maps its value to a 1-D array;
                default pose_to_vector.
            model_value: For an abstract port, a model of its value;
                default a RigidTransform.
        """
        if any(name == existing for existing, _, _ in self._signals):
            raise ValueError(f"SignalRecorder already records a signal {name!r}")
        if port.get_data_type() == PortDataType.kVectorValued:
            if to_vector is not None:
                raise ValueError(f"signal {name!r}: to_vector is for abstract ports")
            input_port = self.DeclareVectorInputPort(name, port.size())
        else:
            model = model_value or AbstractValue.Make(RigidTransform())
            input_port = self.DeclareAbstractInputPort(name, model)
            to_vector = to_vector or pose_to_vector
        builder.Connect(port, input_port)
        self._signals.append((name, input_port, to_vector))
        return input_port

    def names(self) -> list[str]:
        return [name for name, _, _ in self._signals]

    def _log(self, context) -> _Log:
        log = self._log_entry.Eval(context)
        if not log.rows:
            log.rows = {name: [] for name in self.names()}
        return log

    def _sample(self, context):
        log = self._log(context)
        log.times.append(context.get_time())
        rows = log.rows
        for name, port, to_vector in self._signals:
            value = port.Eval(context)
            rows[name].append(
                np.array(value, dtype=float) if to_vector is None else to_vector(value)
            )

    def logs(self, root_context) -> dict:
        """{name: (times (k,), samples (k, n))} of the Simulator whose root
        context is ``root_context`` (copies)."""
        log = self._log(self.GetMyContextFromRoot(root_context))
        times = np.array(log.times)
        out = {}
        for name, _, _ in self._signals:
            rows = log.rows[name]
            data = np.array(rows) if rows else np.zeros((0, 0))
            out[name] = (times.copy(), data.reshape(len(times), -1))
        return out
