"""SignalRecorder: one logger for many signals, per-context logs."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantValueSource,
    ConstantVectorSource,
    Integrator,
    LogVectorOutput,
)

from drake_synergy.systems.recorder import SignalRecorder, pose_to_vector


def _diagram(period=0.1):
    builder = DiagramBuilder()
    recorder = builder.AddSystem(SignalRecorder(period))
    ramp = builder.AddSystem(Integrator(2))
    rate = builder.AddSystem(ConstantVectorSource([1.0, -2.0]))
    builder.Connect(rate.get_output_port(), ramp.get_input_port())
    X = RigidTransform(RollPitchYaw(0.1, 0.2, 0.3), [1.0, 2.0, 3.0])
    pose = builder.AddSystem(ConstantValueSource(AbstractValue.Make(X)))
    recorder.record(builder, ramp.get_output_port(), "ramp")
    recorder.record(builder, pose.get_output_port(), "pose")
    recorder.record(
        builder,
        pose.get_output_port(),
        "height",
        to_vector=lambda X: np.array([X.translation()[2]]),
    )
    reference = LogVectorOutput(ramp.get_output_port(), builder, period)
    return builder.Build(), recorder, reference, X


def test_records_like_a_vector_log_sink():
    diagram, recorder, reference, X = _diagram()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(1.0)
    logs = recorder.logs(simulator.get_context())
    assert recorder.names() == ["ramp", "pose", "height"]
    times, ramp = logs["ramp"]
    expected = reference.FindLog(simulator.get_context())
    np.testing.assert_allclose(times, expected.sample_times())
    np.testing.assert_allclose(ramp, expected.data().T)
    np.testing.assert_allclose(times, np.linspace(0.0, 1.0, 11), atol=1e-12)
    _, pose = logs["pose"]
    assert pose.shape == (11, 7)
    np.testing.assert_allclose(pose[-1], pose_to_vector(X))
    np.testing.assert_allclose(logs["height"][1], np.full((11, 1), 3.0))


def test_every_simulator_has_its_own_log():
    diagram, recorder, _, _ = _diagram()
    first, second = Simulator(diagram), Simulator(diagram)
    first.AdvanceTo(0.5)
    second.AdvanceTo(0.2)
    assert len(recorder.logs(first.get_context())["ramp"][0]) == 6
    assert len(recorder.logs(second.get_context())["ramp"][0]) == 3


def test_bad_input():
    with pytest.raises(ValueError, match="period must be > 0"):
        SignalRecorder(0.0)
    builder = DiagramBuilder()
    recorder = builder.AddSystem(SignalRecorder(0.1))
    source = builder.AddSystem(ConstantVectorSource([1.0]))
    recorder.record(builder, source.get_output_port(), "x")
    with pytest.raises(ValueError, match="already records a signal 'x'"):
        recorder.record(builder, source.get_output_port(), "x")
    with pytest.raises(ValueError, match="to_vector is for abstract ports"):
        recorder.record(builder, source.get_output_port(), "y", to_vector=abs)
