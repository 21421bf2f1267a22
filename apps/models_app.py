"""Prints the hand models (joints, actuators, fingertip frames, couplings):
the shipped ones, or with --hand a hand description of your own (written by
drake-synergy import-hand); --html writes a replay of the hands sweeping
through their joint ranges."""

from __future__ import annotations

import argparse

# Light imports only (numpy, pydrake and the hands come with run): --help and
# a mistyped option answer at once.
from drake_synergy import outputs


def _shipped_layout() -> dict:
    """Palm poses that put the three hands side by side, 0.3 m apart,
    fingers along +y (the DLR Hand II's fingers point along its palm's z)."""
    import numpy as np
    from pydrake.math import RigidTransform, RotationMatrix

    return {
        "paradigmatic_hand": RigidTransform([-0.3, 0.0, 0.0]),
        "dlr_hand_ii": RigidTransform(
            RotationMatrix.MakeXRotation(-np.pi / 2), [0, 0, 0]
        ),
        "schunk_s5fh": RigidTransform([0.3, 0.0, 0.0]),
    }


def describe(spec) -> str:
    """The hand (a models.HandSpec) in a few lines."""
    import numpy as np

    lines = [f"{spec.name}  ({spec.url})"]
    lines.append(f"  fingers: {', '.join(spec.fingers)}")
    lines.append(f"  tip frames: {', '.join(spec.tip_frames)}")
    lines.append(f"  joints ({len(spec.joint_names)}): {', '.join(spec.joint_names)}")
    lines.append(
        f"  actuated ({len(spec.actuated_joint_names)}): "
        f"{', '.join(spec.actuated_joint_names)}"
    )
    if spec.source:
        lines.append(f"  description: {spec.source}")
        lines.append(
            f"  palm: {spec.palm_frame} (normal {np.round(spec.palm_normal, 3)}, "
            f"fingers along {np.round(spec.finger_direction, 3)})"
        )
    for m in spec.mimics:
        offset = f" {m.offset:+g}" if m.offset else ""
        lines.append(f"  coupled: {m.follower} = {m.multiplier:g} * {m.leader}{offset}")
    if spec.motor_names:
        pairs = zip(spec.motor_names, spec.motor_joint_names, strict=True)
        lines.append("  motors: " + ", ".join(f"{m} -> {j}" for m, j in pairs))
    return "\n".join(lines)


def _layout(hands) -> dict:
    """{spec: X_WP}: the shipped hands side by side as _LAYOUT, your own 0.3 m
    apart along x, fingers along +y (rotated by their palm axes)."""
    import numpy as np
    from pydrake.math import RigidTransform, RotationMatrix

    from drake_synergy.hands import models

    if hands is None:
        return {models.hand_spec(name): X for name, X in _shipped_layout().items()}
    layout = {}
    for k, spec in enumerate(hands):
        # Fingers along world +y, palm normal along world -z.
        d, n = spec.finger_direction, spec.palm_normal
        palm = np.column_stack([d, n, np.cross(d, n)])
        world = np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0, 0]])
        R = RotationMatrix(world @ palm.T)
        layout[spec] = RigidTransform(R, [0.3 * (k - (len(hands) - 1) / 2), 0, 0])
    return layout


def record_models_replay(
    html_path: str, duration: float = 3.0, fps: int = 30, hands=None
) -> None:
    """Records the hands (the shipped ones, or the HandSpecs ``hands``)
    closing and opening, written to ``html_path``."""
    import numpy as np
    from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.framework import DiagramBuilder

    from drake_synergy import replay
    from drake_synergy.hands import kinematics, models

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    layout = _layout(hands)
    instances = {
        spec: models.add_hand(plant, spec, X_WP) for spec, X_WP in layout.items()
    }
    plant.Finalize()
    meshcat = replay.make_meshcat()
    MeshcatVisualizer.AddToBuilder(
        builder,
        scene_graph,
        meshcat,
        MeshcatVisualizerParams(role=Role.kIllustration),
    )
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    ranges = {}
    for spec, instance in instances.items():
        lower, upper = [], []
        for joint in spec.independent_joint_names:
            j = plant.GetJointByName(joint, instance)
            lower.append(max(j.position_lower_limits()[0], 0.0))
            upper.append(min(j.position_upper_limits()[0], 1.2))
        ranges[spec] = (np.array(lower), np.array(upper))
    visualizer = diagram.GetSystems()[-1]
    visualizer.StartRecording()
    tips = []
    for k in range(int(duration * fps) + 1):
        t = k / fps
        s = 0.5 - 0.5 * np.cos(2 * np.pi * t / duration)  # open -> closed -> open
        context.SetTime(t)
        for spec, instance in instances.items():
            lower, upper = ranges[spec]
            kinematics.set_hand_positions(
                plant, plant_context, spec, instance, lower + s * (upper - lower)
            )
            tips.append(
                kinematics.fingertip_positions(plant, plant_context, spec, instance)
            )
        diagram.ForcedPublish(context)
    visualizer.StopRecording()
    visualizer.PublishRecording()
    corners = [X.translation() + (0, -0.05, -0.05) for X in layout.values()]
    replay.set_camera_to_fit(
        meshcat, np.vstack(tips + corners), direction=(0.0, -0.4, 1.0)
    )
    replay.export_html(meshcat, html_path)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--hand",
        action="append",
        metavar="FILE.yaml",
        help="a hand description of your own instead of the shipped hands (repeatable)",
    )
    parser.add_argument("--html", help="write a replay of the hands to this file")
    parser.add_argument(
        "--duration", type=float, default=3.0, help="replay length in s (> 0)"
    )


def run(args: argparse.Namespace) -> int:
    if args.duration <= 0:
        raise ValueError(f"--duration must be > 0 s, got {args.duration}")
    if args.html:
        outputs.check_writable(args.html, "--html")
    from drake_synergy.hands import models

    hands = None
    if args.hand:
        hands = []
        for path in args.hand:
            if not str(path).endswith((".yaml", ".yml")):
                raise ValueError(f"--hand must be a hand description .yaml, got {path}")
            hands.append(models.load_hand(path))
    for spec in hands or [models.hand_spec(name) for name in models.HAND_NAMES]:
        print(describe(spec))
    print(f"objects: {', '.join(models.OBJECT_NAMES)}")
    if args.html:
        record_models_replay(args.html, args.duration, hands=hands)
        outputs.commit()  # the replay goes into place before it is announced
        print(f"wrote {args.html}")
    return 0
