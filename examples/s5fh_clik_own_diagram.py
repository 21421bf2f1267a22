"""The synergy CLIK of Ficuciello et al. in your own diagram: the SCHUNK
S5FH closes on a ball in its 3-D synergy subspace.

The hand (palm facing down) starts open (m = 0) with the ball on a stand
at the hand's documented grasp pose (grasp_poses.grasp_pose: the ball where
the pre-shape's fingertips sink 5 mm into it). The CLIK (S5fhSynergyClik)
drives the motors towards the library pre-shape x_d of the five-finger
sphere grasp, with the centroid correction of eq. (3); motor currents over
half their limits freeze the references (§IV-C). A set-point ramp
(ReferenceRamp, 3 rad/s) between the CLIK and the motor servos keeps the
first reference, far from the open hand, from saturating the motors. The
stand is removed at --release; then the ball must stay held.

    python examples/s5fh_clik_own_diagram.py --duration 2.5 --html s5fh.html
"""

from __future__ import annotations

import argparse

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_synergy import replay
from drake_synergy.experiments import grasp_poses
from drake_synergy.hands import models
from drake_synergy.hands.object_definitions import object_def
from drake_synergy.s5fh import grasp_library
from drake_synergy.systems import (
    ObjectSupport,
    ObjectSupportConfig,
    ReferenceRamp,
    S5fhClikConfig,
    S5fhLinearMotorServo,
    S5fhSynergyClik,
)

# The palm faces down (its fingers flex towards +z of the palm), 0.3 m up.
X_WP = RigidTransform(RotationMatrix.MakeYRotation(np.pi), [0.0, 0.0, 0.3])
CLIK_PERIOD = 1e-3  # T (s)


def build(*, release_time: float = 1.5, meshcat=None):
    """The diagram and what a caller reads from it (a dict)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap"),
        builder,
    )
    spec = models.hand_spec("schunk_s5fh")
    pose = grasp_poses.grasp_pose("schunk_s5fh", "sphere_five_finger")
    hand = models.add_hand(plant, "schunk_s5fh", X_WP)  # open: q = 0
    X_WO = pose.X_WO(X_WP)
    ball_instance = models.add_object(plant, pose.object, X_WO, scale=pose.scale)
    plant.Finalize()
    ball = plant.GetBodyByName(pose.object, ball_instance)
    # The stand: a spring holding the ball's start position until release.
    ObjectSupport.AddToBuilder(
        ObjectSupportConfig(release_time=release_time, hold_stiffness=300.0),
        builder=builder,
        plant=plant,
        body_index=ball.index(),
        name="stand",
        p_WO=X_WO.translation(),
    )

    # The low level: per-motor PD servos, effort limited by the current
    # limits; they report motor positions and currents.
    servo = S5fhLinearMotorServo.AddToBuilder(
        builder=builder, plant=plant, instance=hand
    )
    # The synergy subspace (S_s, m̄) and the library pre-shape for this ball.
    S_s, m_bar, _ = grasp_library.load_s5fh_synergies()
    radius = object_def(pose.object).size[0] * pose.scale
    entry = grasp_library.select_preshape(pose.grasp, "sphere", radius)
    weight_P = X_WP.rotation().inverse() @ (
        ball.default_mass() * plant.gravity_field().gravity_vector()
    )
    clik = builder.AddNamedSystem(
        "s5fh_synergy_clik",
        S5fhSynergyClik(
            # The fields of a scenario file's clik: (diagrams/s5fh.scenarios.yaml).
            S5fhClikConfig(
                k=3000.0,
                alpha_c=0.01,
                alpha_q=0.0,  # the centroid law; < 0 adds eq. (8)'s quality step
                period=CLIK_PERIOD,
                threshold_fraction=0.5,  # of each motor's current limit
            ),
            synergies_S_s=S_s,
            motor_mean=m_bar,
            x_d=np.asarray(entry.x_d),
            employed=[finger in entry.fingers for finger in spec.fingers],
            object_weight=weight_P,
        ),
    )
    for port in ("motor_positions", "motor_currents"):
        builder.Connect(servo.GetOutputPort(port), clik.GetInputPort(port))
    ramp = builder.AddNamedSystem(
        "reference_ramp", ReferenceRamp(np.zeros(9), 3.0, CLIK_PERIOD)
    )
    builder.Connect(
        clik.GetOutputPort("motor_references"), ramp.GetInputPort("motor_references")
    )
    builder.Connect(clik.GetOutputPort("frozen"), ramp.GetInputPort("frozen"))
    builder.Connect(ramp.get_output_port(), servo.GetInputPort("motor_references"))
    visualizer = None
    if meshcat is not None:
        replay.make_translucent(scene_graph, plant, ball)
        visualizer = replay.add_visualization(builder, scene_graph, plant, meshcat)
    return {
        "diagram": builder.Build(),
        "plant": plant,
        "ball": ball,
        "clik": clik,
        "visualizer": visualizer,
        "X_WO_start": X_WO,
    }


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.5, help="(s)")
    parser.add_argument("--release", type=float, default=1.5, help="(s, >= 0)")
    parser.add_argument("--html", help="write a Meshcat replay to this file")
    args = parser.parse_args(argv)
    if not args.duration > args.release >= 0:
        parser.error(
            f"need 0 <= --release < --duration, got {args.release}, {args.duration}"
        )
    if args.html:
        replay.check_writable(args.html, "--html")
    meshcat = replay.make_meshcat() if args.html else None
    built = build(release_time=args.release, meshcat=meshcat)
    simulator = Simulator(built["diagram"])
    context = simulator.get_context()
    plant, ball, clik = built["plant"], built["ball"], built["clik"]
    plant_context = plant.GetMyContextFromRoot(context)
    if built["visualizer"] is not None:
        built["visualizer"].StartRecording()
    simulator.AdvanceTo(args.release)
    p_release = plant.EvalBodyPoseInWorld(plant_context, ball).translation().copy()
    simulator.AdvanceTo(args.duration)
    p_end = plant.EvalBodyPoseInWorld(plant_context, ball).translation().copy()
    frozen = clik.GetOutputPort("frozen").Eval(clik.GetMyContextFromRoot(context))
    drift = float(np.linalg.norm(p_end - p_release))
    print(
        f"ball moved {1e3 * drift:.1f} mm after the release at {args.release} s; "
        f"{int(frozen.sum())} of 9 motors frozen"
    )
    if meshcat is not None:
        built["visualizer"].StopRecording()
        built["visualizer"].PublishRecording()
        replay.set_camera_to_fit(meshcat, [X_WP.translation(), p_end])
        replay.export_html(meshcat, args.html)
        print(f"wrote replay: {args.html}")
    return {"drift_m": drift, "frozen": frozen.copy(), "ball_position_W": p_end}


if __name__ == "__main__":
    main()
