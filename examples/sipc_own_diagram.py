"""The s-IPC in your own diagram: a DLR Hand II grasps a ball.

Builds the plant (SAP: the hand's coupled joints need it) with the hand,
palm facing down, and the ball at the hand's documented grasp pose
(grasp_poses.grasp_pose), starts the hand at that pose's posture (the
<mimic> followers set), and holds the hand where its fingertips are with an
SipcController whose references come from the current tips
(references_from_tips: the virtual object frame and the tip distances,
shortened by a preload so the springs squeeze the ball). A support cancels
the ball's gravity until --release, then the ball must stay held.
With --html, writes a Meshcat replay.

    python examples/sipc_own_diagram.py --duration 2 --html sipc.html
"""

from __future__ import annotations

import argparse

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from drake_synergy import replay
from drake_synergy.experiments import grasp_poses
from drake_synergy.hands import kinematics, models
from drake_synergy.object_mapping.sipc_params import SipcParams
from drake_synergy.object_mapping.sipc_references import references_from_tips
from drake_synergy.systems import ObjectSupport, ObjectSupportConfig, SipcController

# The palm faces down, 0.3 m above the world origin: a ball that is not
# held falls away from the hand.
X_WP = RigidTransform(RollPitchYaw(np.radians([-90.0, 0.0, 0.0])), [0.0, 0.0, 0.3])
# The s-IPC gains of diagrams/sipc.scenarios.yaml (sipc_ball_grasp).
PARAMS = SipcParams(K_t=[1000.0] * 3, K_r=[0.05] * 3, K_hc=[300.0])
# Every rest length is the tip's distance to the tips' centroid minus this (m).
PRELOAD = 0.03


def build(*, meshcat=None, release_time: float = 0.3):
    """The diagram and what a caller reads from it (a dict)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap"),
        builder,
    )
    spec = models.hand_spec("dlr_hand_ii")
    pose = grasp_poses.grasp_pose("dlr_hand_ii")  # the ball's grasp pose
    hand = models.add_hand(plant, "dlr_hand_ii", X_WP)
    # Start the hand at the pose's posture (followers set) before adding the
    # ball: add_object refuses an object that starts inside the hand.
    kinematics.set_default_hand_positions(plant, spec, hand, pose.q_independent)
    ball_instance = models.add_object(plant, pose.object, pose.X_WO(X_WP))
    plant.Finalize()
    ball = plant.GetBodyByName(pose.object, ball_instance)

    # The references that hold the hand where its tips are now.
    tips_W = kinematics.fingertip_positions_at(spec, pose.q_independent, X_WP)
    X_WO_desired, rest_lengths = references_from_tips(tips_W, PRELOAD)

    # AddToBuilder wires hand_state (from the plant) and actuation (to the
    # plant); the two references are ours to feed.
    sipc = SipcController.AddToBuilder(
        builder=builder, plant=plant, hand_instance=hand, hand=spec, params=PARAMS
    )
    pose_source = builder.AddNamedSystem(
        "X_WO_desired", ConstantValueSource(AbstractValue.Make(X_WO_desired))
    )
    builder.Connect(pose_source.get_output_port(), sipc.GetInputPort("X_WO_desired"))
    lengths = builder.AddNamedSystem("rest_lengths", ConstantVectorSource(rest_lengths))
    builder.Connect(lengths.get_output_port(), sipc.GetInputPort("rest_lengths"))

    # The ball floats (its gravity cancelled) until release_time.
    ObjectSupport.AddToBuilder(
        ObjectSupportConfig(release_time=release_time),
        builder=builder,
        plant=plant,
        body_index=ball.index(),
        name="ball_support",
    )
    visualizer = None
    if meshcat is not None:
        replay.make_translucent(scene_graph, plant, ball)
        visualizer = replay.add_visualization(builder, scene_graph, plant, meshcat)
    diagram = builder.Build()
    return {
        "diagram": diagram,
        "plant": plant,
        "ball": ball,
        "sipc": sipc,
        "visualizer": visualizer,
        "X_WO_start": pose.X_WO(X_WP),
    }


def ball_position(built, simulator) -> np.ndarray:
    """The ball centre in world (m)."""
    plant = built["plant"]
    context = plant.GetMyContextFromRoot(simulator.get_context())
    return plant.EvalBodyPoseInWorld(context, built["ball"]).translation()


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=1.5, help="(s, > 0.1)")
    parser.add_argument("--release", type=float, default=0.3, help="(s, >= 0)")
    parser.add_argument("--html", help="write a Meshcat replay to this file")
    args = parser.parse_args(argv)
    if not args.duration > 0.1:
        parser.error(f"--duration must be > 0.1 s, got {args.duration}")
    if args.html:
        replay.check_writable(args.html, "--html")
    meshcat = replay.make_meshcat() if args.html else None
    built = build(meshcat=meshcat, release_time=args.release)
    simulator = Simulator(built["diagram"])
    if built["visualizer"] is not None:
        built["visualizer"].StartRecording()
    simulator.AdvanceTo(args.duration)
    p_W = ball_position(built, simulator)
    drift = float(np.linalg.norm(p_W - built["X_WO_start"].translation()))
    print(f"ball moved {1e3 * drift:.1f} mm from its grasp pose in {args.duration} s")
    if meshcat is not None:
        built["visualizer"].StopRecording()
        built["visualizer"].PublishRecording()
        replay.set_camera_to_fit(meshcat, [X_WP.translation(), p_W])
        replay.export_html(meshcat, args.html)
        print(f"wrote replay: {args.html}")
    return {"drift_m": drift, "ball_position_W": p_W}


if __name__ == "__main__":
    main()
