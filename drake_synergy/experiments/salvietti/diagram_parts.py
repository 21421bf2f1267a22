"""The parts of make_diagram's diagram and its replay steps: the
paradigmatic hand drawn beside the robot, and the Meshcat visualization
(both hands, contact forces, the virtual sphere, the s-IPC frame and
springs)."""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.geometry import Role
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from drake_synergy import replay
from drake_synergy.experiments.salvietti.physics import ScenarioPhysics
from drake_synergy.experiments.salvietti.scenarios import Scenario
from drake_synergy.hands import models
from drake_synergy.systems.recorder import SignalRecorder
from drake_synergy.systems.replay_overlay import ReplayOverlay


@dataclasses.dataclass
class DiagramParts:
    """What the steps of make_diagram add, for the steps after them."""

    scenario: Scenario
    spec: models.HandSpec
    X_WP: RigidTransform
    # The paradigmatic hand's palm in the robot's palm.
    R_rh: RotationMatrix
    physics: ScenarioPhysics | None = None
    to_pose: object | None = None
    X_WH: RigidTransform | None = None
    source: object | None = None
    mapper: object | None = None
    # The plant's hand state, and what the controllers read (noisy or not).
    true_hand_state: object | None = None
    hand_state: object | None = None
    recorder: SignalRecorder | None = None
    controller: object | None = None
    reference: object | None = None
    # The controller's actuation as held by the control loop, when the
    # controller's step added that hold (the s-IPC holds it together with
    # its telemetry).
    held_actuation: object | None = None


def add_human_hand(builder, parts: DiagramParts, meshcat) -> None:
    """A kinematic plant of the paradigmatic hand in the same SceneGraph,
    posed from the mapper's joint positions (no proximity geometry, or the
    simulation plant would meet geometry it does not own). Only drawn:
    without a Meshcat it is left out (it costs a pose update of its 20
    links at every step)."""
    vis = parts.scenario.visualization
    parts.X_WH = parts.X_WP @ RigidTransform(
        parts.R_rh, np.asarray(vis.human_offset, dtype=float)
    )
    if meshcat is None or not vis.show_human_hand:
        return
    scene_graph = parts.physics.scene_graph
    human_plant = MultibodyPlant(0.0)
    human_plant.RegisterAsSourceForSceneGraph(scene_graph)
    models.add_hand(human_plant, "paradigmatic_hand", parts.X_WH)
    human_plant.Finalize()
    source_id = human_plant.get_source_id()
    for body_index in human_plant.GetBodyIndices(
        human_plant.GetModelInstanceByName("paradigmatic_hand")
    ):
        body = human_plant.get_body(body_index)
        for geometry_id in human_plant.GetCollisionGeometriesForBody(body):
            scene_graph.RemoveRole(source_id, geometry_id, Role.kProximity)
    parts.to_pose = builder.AddNamedSystem(
        "human_hand_pose", MultibodyPositionToGeometryPose(human_plant)
    )
    builder.Connect(
        parts.to_pose.get_output_port(), scene_graph.get_source_pose_port(source_id)
    )


def add_visualization(builder, parts: DiagramParts, meshcat):
    """Meshcat visualizer of the scene (both hands, contact forces) and the
    replay overlay (virtual sphere; s-IPC frame and springs); None without a
    Meshcat.

    The sphere drawn is the mapper's minimum enclosing sphere of the human
    fingertips. The references integrate eq. (3)'s twist instead (eq. (4):
    the centre ∫ ȯ_h; eq. (11): the radius strain ρ = ∫ ṙ_h / r_h), which
    the least-squares fit of all the reference points gives: the drawn
    centre departs from the integrated one by up to 4 mm along synergy 1,
    and the drawn radius is not monotone in z1 (smallest near z1 = 0.7)
    while ρ is. The metrics' human_sphere_displacement_m and Fig. 6's radius
    are the integrated ones."""
    if meshcat is None:
        return None
    vis, physics = parts.scenario.visualization, parts.physics
    visualizer = replay.add_visualization(
        builder,
        physics.scene_graph,
        physics.plant,
        meshcat,
        vis.publish_period,
        translucent=() if vis.opaque_object else (physics.object_body,),
    )
    is_sipc = parts.reference is not None
    overlay = builder.AddNamedSystem(
        "replay_overlay",
        ReplayOverlay(
            meshcat=meshcat,
            X_WH=parts.X_WH,
            hand=parts.spec,
            X_WP=parts.X_WP,
            period=vis.publish_period,
            sipc=is_sipc,
        ),
    )
    builder.Connect(
        parts.mapper.GetOutputPort("sphere"), overlay.GetInputPort("sphere")
    )
    if is_sipc:
        builder.Connect(
            parts.controller.GetOutputPort("X_WO"), overlay.GetInputPort("X_WO")
        )
        builder.Connect(
            parts.reference.GetOutputPort("X_WO_desired"),
            overlay.GetInputPort("X_WO_desired"),
        )
        builder.Connect(parts.true_hand_state, overlay.GetInputPort("hand_state"))
    return visualizer
