"""The logs of make_diagram's diagram: the s-IPC's telemetry as its control
loop holds it, the signals behind the metrics and plots, and the per-step
logs of a run's energy balance (energy_balance.run_energy_balance)."""

from __future__ import annotations

from pydrake.systems.primitives import Demultiplexer, VectorLogSink, ZeroOrderHold

from drake_synergy.experiments.salvietti.diagram_parts import DiagramParts
from drake_synergy.systems.actuation_cut import ActuationCut
from drake_synergy.systems.monitors import (
    ContactNormalPower,
    FingerForces,
    PoseToVector,
)


def record_telemetry(builder, parts: DiagramParts, controller) -> None:
    """Logs the s-IPC's X_WO, object_wrench, connection_forces and
    potential_energy as its control loop samples them.

    With a control period, the values held since the last control tick
    (what the controller's telemetry reports): a log then reads the held
    sample instead of making the controller compute once more at its own
    times. One hold serves the actuation and the four signals: the
    controller's ``actuation_and_telemetry`` vector (the pose as
    [x, y, z, qw, qx, qy, qz]), so each tick costs one discrete update and
    one Python output call. (A pose held as a RigidTransform would need an
    unrestricted update, which runs before the plant's step is applied and
    so samples a different state than the actuation hold.) A C++
    demultiplexer splits the held vector: the actuation for the plant
    (parts.held_actuation) and the signals for the recorder, which reads
    them only at its own samples.
    """
    layout = controller.telemetry_layout()
    sizes = [size for _, size in layout]
    if parts.scenario.control_period > 0:
        port = controller.GetOutputPort("actuation_and_telemetry")
        sizes = [controller.GetOutputPort("actuation").size()] + sizes
        hold = builder.AddNamedSystem(
            "control_hold", ZeroOrderHold(parts.scenario.control_period, port.size())
        )
        builder.Connect(port, hold.get_input_port())
        port = hold.get_output_port()
    else:
        port = controller.GetOutputPort("telemetry")
    split = builder.AddNamedSystem("control_split", Demultiplexer(sizes))
    builder.Connect(port, split.get_input_port())
    first = len(sizes) - len(layout)
    if first:
        parts.held_actuation = split.get_output_port(0)
    for k, (name, _) in enumerate(layout):
        parts.recorder.record(builder, split.get_output_port(first + k), name)


def record_signals(builder, parts: DiagramParts) -> None:
    """The object's and the hand's state, z, the sphere and finger forces."""
    physics, recorder = parts.physics, parts.recorder
    plant, object_body = physics.plant, physics.object_body
    recorder.record(
        builder,
        plant.get_state_output_port(object_body.model_instance()),
        "object_state",
    )
    recorder.record(builder, parts.true_hand_state, "hand_state")
    recorder.record(builder, parts.source.GetOutputPort("z"), "z")
    recorder.record(builder, parts.mapper.GetOutputPort("sphere"), "sphere")
    recorder.record(builder, parts.mapper.GetOutputPort("sphere_twist"), "sphere_twist")
    for name, normal in (("finger_forces", False), ("finger_normal_forces", True)):
        FingerForces(
            plant=plant,
            hand_instance=physics.hand_instance,
            spec=parts.spec,
            object_body=object_body,
            normal=normal,
        ).record(recorder, builder, name)


def add_energy_logs(builder, parts: DiagramParts) -> dict:
    """VectorLogSinks, at every plant step but where said (each sample
    sees the context before that step, i.e. what the step uses), of what
    a run's energy balance needs (energy_balance.run_energy_balance):

    * hand_state, object_state: the true states;
    * actuation: what the plant's actuation input receives, and
      actuation_command: what the controller's (held) output commands,
      when an ActuationCut sits between them;
    * measured_hand_state: what the controllers read, with sensor noise;
    * pull_forces: each fingertip pull's world force (FingertipPull);
    * contact_power: the contacts' normal power on the bodies, total and
      separating only (systems.monitors.ContactNormalPower; a discrete plant's
      contact results are its last step's, so sample k shows step k − 1's);
    * for the s-IPC: V_d (its potential_energy at the current state and
      references), and at the references' own period (they change only
      then) X_WO_desired ([x, y, z, qw, qx, qy, qz]) and rest_lengths.

    Their cost on the s-IPC's 4 s task: ~35 % more CPU than the run
    without them (1.2 s → 1.65 s): V_d ~0.15 s (it evaluates the controller
    at every plant step, not at its ticks only), the contacts' power
    ~0.1 s (a Python system, ~25 µs a step), the rest ~0.1 s.
    """
    physics = parts.physics
    plant = physics.plant
    sources = {
        "hand_state": parts.true_hand_state,
        "object_state": plant.get_state_output_port(
            physics.object_body.model_instance()
        ),
    }
    # What the plant's actuation input receives, found from the wiring, and
    # the command upstream of an actuation cut.
    connections = builder.connection_map()
    actuation_input = plant.get_actuation_input_port(physics.hand_instance)
    system, index = connections[(plant, actuation_input.get_index())]
    sources["actuation"] = system.get_output_port(index)
    if isinstance(system, ActuationCut):
        upstream, index = connections[
            (system, system.GetInputPort("actuation_in").get_index())
        ]
        sources["actuation_command"] = upstream.get_output_port(index)
    if parts.hand_state is not parts.true_hand_state:
        sources["measured_hand_state"] = parts.hand_state
    if physics.fingertip_pull is not None:
        sources["pull_forces"] = physics.fingertip_pull.GetOutputPort("applied_forces")
    # The contacts' normal power (of the step before each sample).
    contact = builder.AddNamedSystem("energy_contact_power", ContactNormalPower())
    builder.Connect(plant.get_contact_results_output_port(), contact.get_input_port())
    sources["contact_power"] = contact.get_output_port()
    if parts.reference is not None:
        sources["V_d"] = parts.controller.GetOutputPort("potential_energy")
    periods = dict.fromkeys(sources, parts.scenario.plant_config.time_step)
    if parts.reference is not None:
        pose = builder.AddNamedSystem("energy_X_WO_desired_vector", PoseToVector())
        builder.Connect(
            parts.reference.GetOutputPort("X_WO_desired"), pose.get_input_port()
        )
        sources["X_WO_desired"] = pose.get_output_port()
        sources["rest_lengths"] = parts.reference.GetOutputPort("rest_lengths")
        # Sampled when they update: the sample at t_i shows the references
        # of the plant steps since the previous update.
        period = parts.scenario.controller.reference_period
        periods["X_WO_desired"] = periods["rest_lengths"] = period
    logs = {}
    for key, port in sources.items():
        sink = builder.AddNamedSystem(
            f"energy_log_{key}", VectorLogSink(port.size(), periods[key])
        )
        builder.Connect(port, sink.get_input_port())
        logs[key] = sink
    return logs
