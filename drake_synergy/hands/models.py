"""Hand and object models: hand descriptions, AddHand/AddObject.

Models ship in the package's ``urdf/`` folder (package name ``drake_synergy``)
and are always loaded through the package map, so a non-editable install works.
A hand is described by a YAML hand description (``hand_description``); the
shipped hands have theirs beside their models, and ``drake-synergy
import-hand`` writes one for a third-party model. Every function that takes
a hand takes a shipped name, a HandSpec or the path of a hand description.
"""

from __future__ import annotations

import dataclasses
import functools
import weakref
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, ModelInstanceIndex

from drake_synergy.hands import hand_description
from drake_synergy.hands.hand_spec import HAND_NAMES, HandSpec, Mimic, shipped_url
from drake_synergy.hands.object_definitions import OBJECTS, object_sdf
from drake_synergy.hands.packages import (
    PACKAGE_NAME,
    SCENES_PACKAGE_NAME,
    data_folder,
    make_parser,
    model_path,
    package_xml,
)
from drake_synergy.hands.schunk_s5fh_definition import S5FH_LEADERS, S5FH_S_M

__all__ = [
    "HAND_NAMES",
    "OBJECT_NAMES",
    "PACKAGE_NAME",
    "SCENES_PACKAGE_NAME",
    "HandSpec",
    "Mimic",
    "add_hand",
    "add_object",
    "add_scene",
    "filter_self_collisions",
    "data_folder",
    "hand_spec",
    "load_hand",
    "make_parser",
    "model_path",
    "package_xml",
    "resolve_hand",
    "scene_names",
    "scene_url",
]

OBJECT_NAMES = tuple(OBJECTS)

_S5FH_MOTORS = (
    "thumb_opposition",
    "thumb_flexion",
    "index_proximal",
    "index_distal",
    "middle_proximal",
    "middle_distal",
    "ring",
    "little",
    "spread",
)


def scene_names() -> list[str]:
    """The shipped scenes: diagrams/<name>.dmd.yaml."""
    folder = data_folder("diagrams")
    return sorted(p.name.removesuffix(".dmd.yaml") for p in folder.glob("*.dmd.yaml"))


def scene_url(name: str) -> str:
    """``package://drake_synergy_diagrams/<name>.dmd.yaml`` of a shipped scene
    (load it with a parser from make_parser, or with add_scene)."""
    names = scene_names()
    if name not in names:
        raise ValueError(f"scene name must be one of {names}, got {name!r}")
    return f"package://{SCENES_PACKAGE_NAME}/{name}.dmd.yaml"


def add_scene(plant: MultibodyPlant, name: str) -> list[ModelInstanceIndex]:
    """Adds a shipped scene (its hand welded, its object) to ``plant``;
    returns the model instances it added."""
    return make_parser(plant).AddModels(url=scene_url(name))


def description_path(name: str) -> Path:
    """The hand description of a shipped hand: urdf/<name>/<name>.hand.yaml."""
    return model_path(name).with_suffix(".hand.yaml")


@functools.cache
def hand_spec(name: str) -> HandSpec:
    """The HandSpec of a shipped hand, from its hand description."""
    if name not in HAND_NAMES:
        raise ValueError(f"hand name must be one of {list(HAND_NAMES)}, got {name!r}")
    spec = load_hand(description_path(name))
    if Path(spec.url.removeprefix("file://")) != model_path(name).resolve():
        raise ValueError(f"{spec.source}: field model must be {name}.urdf")
    # The same file through the package map (a non-editable install works).
    spec = dataclasses.replace(spec, url=shipped_url(name))
    if name != "schunk_s5fh":
        return spec
    # The S5FH's mechanical synergies (q = S_m m) are not part of a hand
    # description: its CLIK and servos are this hand's own.
    return dataclasses.replace(
        spec,
        S_m=S5FH_S_M.copy(),
        motor_names=_S5FH_MOTORS,
        motor_joint_names=S5FH_LEADERS,
    )


def load_hand(path) -> HandSpec:
    """The HandSpec of a hand description file (checked against its model;
    a ValueError names the file and the field)."""
    path = Path(path).expanduser().resolve()
    return _load_hand(path, path.stat().st_mtime_ns if path.is_file() else 0)


@functools.lru_cache(maxsize=32)
def _load_hand(path: Path, mtime_ns: int) -> HandSpec:
    from drake_synergy.hands.hand_loading import spec_from_description

    description = hand_description.read_hand_description(path)
    return spec_from_description(description, path)


def resolve_hand(hand, base: Path | None = None) -> HandSpec:
    """A HandSpec from a shipped name, a HandSpec, or the path of a hand
    description (.yaml, relative to ``base`` when given)."""
    if isinstance(hand, HandSpec):
        return hand
    if isinstance(hand, str) and hand in HAND_NAMES:
        return hand_spec(hand)
    if isinstance(hand, (str, Path)) and str(hand).endswith((".yaml", ".yml")):
        path = Path(hand)
        if base is not None and not path.is_absolute():
            path = Path(base) / path
        return load_hand(path)
    raise ValueError(
        f"hand must be one of {list(HAND_NAMES)}, a HandSpec or a hand description "
        f"file (.yaml), got {hand!r}"
    )


# The hands that add_hand welded into each plant: [(spec, instance, X_WP)].
_HANDS_ADDED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def add_hand(
    plant: MultibodyPlant,
    hand,
    X_WP: RigidTransform | None = None,
    *,
    model_name: str | None = None,
) -> ModelInstanceIndex:
    """Adds a hand and welds its palm frame to world at ``X_WP``.

    The fingertip frames ``<finger>_tip`` are added where the model has none
    (a shipped model's own must sit where its description says), and the
    description's couplings that the model's parser does not make (MJCF
    tendons and equalities, which Drake drops) become coupler constraints.

    Args:
        plant: a plant not yet finalized.
        hand: a shipped name (HAND_NAMES), a HandSpec, or a hand description.
        X_WP: pose of the palm in world (identity by default).
        model_name: instance name, when the same hand is added twice (for a
            non-shipped hand, a prefix: ``<model_name>::<model's name>``).
    """
    spec = resolve_hand(hand)
    if spec.shipped and model_name is not None:
        text = (
            model_path(spec.name)
            .read_text()
            .replace(f'<robot name="{spec.name}"', f'<robot name="{model_name}"', 1)
        )
        (instance,) = make_parser(plant).AddModelsFromString(text, "urdf")
    else:
        parser = make_parser(plant, spec.package_xmls, model_name)
        (instance,) = parser.AddModels(url=spec.url)
    _add_tip_frames(plant, spec, instance)
    for coupling in spec.couplings:
        if coupling.follower not in spec.model_followers:
            # q_follower = multiplier q_leader + offset (Drake's q0 = ρ q1 + Δq).
            plant.AddCouplerConstraint(
                joint0=plant.GetJointByName(coupling.follower, instance),
                joint1=plant.GetJointByName(coupling.leader, instance),
                gear_ratio=coupling.multiplier,
                offset=coupling.offset,
            )
    X_WP = X_WP if X_WP is not None else RigidTransform()
    plant.WeldFrames(
        plant.world_frame(), plant.GetFrameByName(spec.palm_frame, instance), X_WP
    )
    _HANDS_ADDED.setdefault(plant, []).append((spec, instance, X_WP))
    return instance


def filter_self_collisions(plant, scene_graph, instance) -> None:
    """Filters every contact between two links of the hand ``instance`` (a
    hand description's ``self_collisions: false``); its contacts with other
    bodies (the object) stay."""
    from pydrake.geometry import CollisionFilterDeclaration

    bodies = [plant.get_body(index) for index in plant.GetBodyIndices(instance)]
    geometries = plant.CollectRegisteredGeometries(bodies)
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(geometries)
    )


def _add_tip_frames(plant, spec: HandSpec, instance) -> None:
    """The ``<finger>_tip`` frames at each tip body's offset."""
    if spec.tip_offsets is None:
        return
    for name, body, offset in zip(
        spec.tip_frames, spec.tip_bodies, spec.tip_offsets, strict=True
    ):
        tip_body = plant.GetBodyByName(body, instance)
        if plant.HasFrameNamed(name, instance):
            frame = plant.GetFrameByName(name, instance)
            X = frame.GetFixedPoseInBodyFrame()
            if frame.body().name() != body or not np.allclose(
                X.translation(), offset, atol=1e-9
            ):
                raise ValueError(
                    f"{spec.source or spec.name}: the model's frame {name!r} is on "
                    f"{frame.body().name()} at {X.translation().tolist()}, the "
                    f"description puts the tip on {body} at {list(offset)}"
                )
            continue
        plant.AddFrame(
            FixedOffsetFrame(
                name,
                tip_body.body_frame(),
                RigidTransform(np.asarray(offset)),
                instance,
            )
        )


def add_object(
    plant: MultibodyPlant,
    name: str,
    X_WO: RigidTransform | None = None,
    *,
    scale: float = 1.0,
    model_name: str | None = None,
    friction: float | None = None,
    mass: float | None = None,
    check_clear: bool = True,
) -> ModelInstanceIndex:
    """Adds a shipped free object; its body is named like the model.

    The object must start clear of the hands already in ``plant`` (every
    hand added by add_hand, at its default joint positions at this call):
    a ValueError says how deep it starts inside which link, so that a ball
    left at the origin (inside the palm) is not simulated
    silently. ``grasp_poses.grasp_pose(hand)`` gives a documented pose.

    Args:
        plant: a plant not yet finalized.
        name: one of OBJECT_NAMES.
        X_WO: default pose of the object's body in world.
        scale: lengths scaled by ``scale``, mass by ``scale**3`` (1 loads the
            shipped file).
        model_name: instance name, when the same object is added twice.
        friction: Coulomb friction of the object (None: the model's).
        mass: mass of the object (kg; None: the model's times scale³).
        check_clear: False skips the check that the object starts clear of
            the hands (e.g. to start it pressed into a grasp on purpose).
    """
    model_path(name)  # validates the name
    parser = make_parser(plant)
    if scale == 1.0 and model_name is None and friction is None and mass is None:
        (instance,) = parser.AddModels(
            url=f"package://{PACKAGE_NAME}/objects/{name}.sdf"
        )
    else:
        text = object_sdf(
            name, scale=scale, model_name=model_name, friction=friction, mass=mass
        )
        (instance,) = parser.AddModelsFromString(text, "sdf")
    if X_WO is not None:
        plant.SetDefaultFloatingBaseBodyPose(plant.GetBodyByName(name, instance), X_WO)
    if check_clear:
        _check_clear_of_hands(plant, name, X_WO or RigidTransform(), scale)
    return instance


# Deeper than this (m) counts as starting inside the hand.
_PENETRATION_TOLERANCE = 1e-4


def default_penetrations(diagram, plant, scene_graph) -> list:
    """[(pair, [body_A, body_B])]: every point-pair penetration of
    ``scene_graph`` at the default context of ``diagram``, with the bodies of
    ``plant`` that its two geometries belong to."""
    context = diagram.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(
        scene_graph.GetMyContextFromRoot(context)
    )
    inspector = query.inspector()
    penetrations = []
    for pair in query.ComputePointPairPenetration():
        geometries = (pair.id_A, pair.id_B)
        bodies = [plant.GetBodyFromFrameId(inspector.GetFrameId(g)) for g in geometries]
        penetrations.append((pair, bodies))
    return penetrations


def _check_clear_of_hands(plant, name: str, X_WO: RigidTransform, scale: float):
    """Raises ValueError when object ``name`` at ``X_WO`` penetrates a hand of
    ``plant`` at its default positions (checked on a private calculator
    plant holding only that hand and the object)."""
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.framework import DiagramBuilder

    for spec, instance, X_WP in _HANDS_ADDED.get(plant, []):
        hand = spec.name
        builder = DiagramBuilder()
        calc, scene_graph = AddMultibodyPlant(
            MultibodyPlantConfig(time_step=0.0), builder
        )
        calc_hand = add_hand(calc, spec, X_WP)
        for j in plant.GetJointIndices(instance):
            joint = plant.get_joint(j)
            if joint.num_positions() == 1:
                calc.GetJointByName(joint.name(), calc_hand).set_default_positions(
                    joint.default_positions()
                )
        add_object(calc, name, X_WO, scale=scale, check_clear=False)
        calc.Finalize()
        diagram = builder.Build()
        for pair, bodies in default_penetrations(diagram, calc, scene_graph):
            if pair.depth <= _PENETRATION_TOLERANCE:
                continue
            links = [b.name() for b in bodies if b.model_instance() == calc_hand]
            if len(links) != 1:
                continue
            p_WO = np.round(1e3 * X_WO.translation(), 1).tolist()
            raise ValueError(
                f"add_object: the {name} at p_WO = {p_WO} mm starts "
                f"{1e3 * pair.depth:.1f} mm inside the {hand}'s {links[0]}; place "
                f"it clear of the hand (grasp_poses.grasp_pose({hand!r}) gives a "
                "documented grasp pose), open the hand first, or pass "
                "check_clear=False"
            )
