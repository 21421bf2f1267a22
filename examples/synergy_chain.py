"""The Salvietti et al. chain in your own diagram: synergies of the human
hand drive the DLR Hand II's s-IPC through the virtual sphere.

SynergySource (a ramp of synergy 1: the hand closes) → VirtualSphereMapper
(the sphere through the paradigmatic hand's fingertips and its twist) →
SphereToSipcReference (integrates the twist into X_WO_desired and the rest
lengths, starting from the robot's own tips) → SipcController (the s-IPC on
the hand) → the plant, where the ball waits at the hand's documented grasp
pose on a support that is removed at --release. This is what
``drake-synergy run sipc_ball_grasp`` builds, without the logs and plots.

    python examples/synergy_chain.py --duration 2 --html chain.html
"""

from __future__ import annotations

import argparse

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_synergy import replay
from drake_synergy.experiments import grasp_poses
from drake_synergy.hands import kinematics, models
from drake_synergy.object_mapping.sipc_params import SipcParams
from drake_synergy.synergies import basis
from drake_synergy.synergies.profiles import Ramp
from drake_synergy.systems import (
    ObjectSupport,
    ObjectSupportConfig,
    SipcController,
    SphereToSipcReference,
    SynergySource,
    VirtualSphereMapper,
)

# The palm faces down, 0.3 m above the world origin.
X_WP = RigidTransform(RollPitchYaw(np.radians([-90.0, 0.0, 0.0])), [0.0, 0.0, 0.3])
# The hand: a shipped name, or the path of your own hand description (see
# the README's "Your own hand"; then also give the ball's place).
HAND = "dlr_hand_ii"
# The gains of diagrams/sipc.scenarios.yaml (sipc_ball_grasp).
PARAMS = SipcParams(K_t=[1000.0] * 3, K_r=[0.05] * 3, K_hc=[300.0])


def build(*, ramp_start=0.05, ramp_duration=0.3, release_time=0.4, meshcat=None):
    """The diagram and what a caller reads from it (a dict)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap"),
        builder,
    )
    spec = models.resolve_hand(HAND)
    # The paradigmatic hand's fingers point along its palm's +y and flex
    # towards -z; R_rh (human palm in robot palm) aligns them with the
    # description's finger_direction and palm_normal (the DLR Hand II's: +z,
    # flexing towards +y).
    R_robot_human = spec.R_robot_human
    pose = grasp_poses.grasp_pose("dlr_hand_ii")
    hand = models.add_hand(plant, spec, X_WP)
    kinematics.set_default_hand_positions(plant, spec, hand, pose.q_independent)
    ball_instance = models.add_object(plant, pose.object, pose.X_WO(X_WP))
    plant.Finalize()
    ball = plant.GetBodyByName(pose.object, ball_instance)

    # Synergy 1 of the project's default paradigmatic basis closes the hand.
    synergies = basis.default_paradigmatic(2)
    source = SynergySource.AddToBuilder(
        builder=builder,
        n_z=synergies.n_z,
        profile=Ramp(
            start_time=ramp_start, duration=ramp_duration, start=[0, 0], end=[1, 0]
        ),
    )
    mapper = builder.AddNamedSystem(
        "virtual_sphere_mapper",
        VirtualSphereMapper(synergies=synergies, R_robot_human=R_robot_human),
    )
    builder.Connect(source.GetOutputPort("z"), mapper.GetInputPort("z"))
    builder.Connect(source.GetOutputPort("zdot"), mapper.GetInputPort("zdot"))
    # The references start at the robot's virtual object frame (its tips at
    # t = 0) with rest lengths shortened by the preload, then follow the
    # sphere: x scaled by r_robot / r_human, the rest lengths by eq. (11).
    reference = builder.AddNamedSystem(
        "sipc_reference",
        SphereToSipcReference(
            hand=spec,
            X_WP=X_WP,
            alpha=0.2,
            preload=0.03,
            period=0.02,
            R_robot_human=R_robot_human,
        ),
    )
    for port in ("sphere", "sphere_twist"):
        builder.Connect(mapper.GetOutputPort(port), reference.GetInputPort(port))
    hand_state = plant.get_state_output_port(hand)
    builder.Connect(hand_state, reference.GetInputPort("hand_state"))
    # AddToBuilder wires hand_state and actuation; we feed the references.
    sipc = SipcController.AddToBuilder(
        builder=builder, plant=plant, hand_instance=hand, hand=spec, params=PARAMS
    )
    for port in ("X_WO_desired", "rest_lengths"):
        builder.Connect(reference.GetOutputPort(port), sipc.GetInputPort(port))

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
    return {
        "diagram": builder.Build(),
        "plant": plant,
        "ball": ball,
        "sipc": sipc,
        "reference": reference,
        "visualizer": visualizer,
    }


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=1.0, help="(s, > 0.1)")
    parser.add_argument("--release", type=float, default=0.4, help="(s, >= 0)")
    parser.add_argument("--html", help="write a Meshcat replay to this file")
    args = parser.parse_args(argv)
    if not args.duration > 0.1:
        parser.error(f"--duration must be > 0.1 s, got {args.duration}")
    if args.html:
        replay.check_writable(args.html, "--html")
    meshcat = replay.make_meshcat() if args.html else None
    built = build(release_time=args.release, meshcat=meshcat)
    simulator = Simulator(built["diagram"])
    plant, ball = built["plant"], built["ball"]
    plant_context = plant.GetMyContextFromRoot(simulator.get_context())
    if built["visualizer"] is not None:
        built["visualizer"].StartRecording()
    simulator.AdvanceTo(min(args.release, args.duration))
    p_release = plant.EvalBodyPoseInWorld(plant_context, ball).translation().copy()
    simulator.AdvanceTo(args.duration)
    p_end = plant.EvalBodyPoseInWorld(plant_context, ball).translation().copy()
    drift = float(np.linalg.norm(p_end - p_release))
    print(f"ball moved {1e3 * drift:.1f} mm after its release at {args.release} s")
    if meshcat is not None:
        built["visualizer"].StopRecording()
        built["visualizer"].PublishRecording()
        replay.set_camera_to_fit(meshcat, [X_WP.translation(), p_end])
        replay.export_html(meshcat, args.html)
        print(f"wrote replay: {args.html}")
    return {"drift_m": drift, "ball_position_W": p_end, "release_W": p_release}


if __name__ == "__main__":
    main()
