"""Per-step cost of a system's outputs on changing inputs: what the
per-step benchmarks of the mapper and the S5FH servos share (a new input
value every step, so no cache hides work)."""

from __future__ import annotations

import time

import numpy as np


def eval_cost_us(context, ports, inputs) -> float:
    """Median µs of one step: each fixed input value of ``inputs`` (pairs of
    a FixedInputPortValue and its values, one per step) set to the step's
    value, then every output port of ``ports`` evaluated on ``context``."""
    n_calls = len(inputs[0][1])
    times = np.empty(n_calls)
    for i in range(n_calls):
        start = time.perf_counter()
        for value, values in inputs:
            value.GetMutableData().set_value(values[i])
        for port in ports:
            port.Eval(context)
        times[i] = time.perf_counter() - start
    return float(np.median(times) * 1e6)
