"""Hand and object models: package lookup, hand specifications, AddHand/AddObject.

Models ship in the package's ``urdf/`` folder (package name ``drake_synergy``)
and are always loaded through the package map, so a non-editable install works.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.resources
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

from drake_synergy.hands.object_definitions import OBJECTS, object_sdf
from drake_synergy.hands.schunk_s5fh_definition import S5FH_LEADERS, S5FH_S_M

PACKAGE_NAME = "drake_synergy"
# The shipped scenes (diagrams/*.dmd.yaml) are a second package, so that
# package://drake_synergy_diagrams/<scene>.dmd.yaml finds them (the models'
# package, drake_synergy, is the urdf/ folder).
SCENES_PACKAGE_NAME = "drake_synergy_diagrams"
HAND_NAMES = ("paradigmatic_hand", "dlr_hand_ii", "schunk_s5fh")
OBJECT_NAMES = tuple(OBJECTS)

_FINGERS = {
    "paradigmatic_hand": ("thumb", "index", "middle", "ring", "little"),
    "dlr_hand_ii": ("thumb", "index", "middle", "ring"),
    "schunk_s5fh": ("thumb", "index", "middle", "ring", "little"),
}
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


@dataclasses.dataclass(frozen=True)
class Mimic:
    """q_follower = multiplier * q_leader + offset (a URDF <mimic> element)."""

    follower: str
    leader: str
    multiplier: float
    offset: float = 0.0


@dataclasses.dataclass(frozen=True, eq=False)
class HandSpec:
    """What a controller needs to know about a hand model.

    Attributes:
        name: model name (a folder of ``urdf/``).
        url: ``package://drake_synergy/<name>/<name>.urdf``.
        fingers: finger names, thumb first.
        tip_frames: ``<finger>_tip`` frame names, in finger order.
        joint_names: every joint of the hand in model order.
        actuated_joint_names: the joints with an actuator, in model order.
        mimics: coupled joints (followers of an actuated leader).
        S_m: for the S5FH the 20 x 9 mechanical synergy matrix (q = S_m m),
            rows in ``joint_names`` order; else None.
        motor_names: the S5FH's 9 motors (columns of S_m); else ().
        motor_joint_names: the actuated leader joint of each motor; else ().
    """

    name: str
    url: str
    fingers: tuple[str, ...]
    tip_frames: tuple[str, ...]
    joint_names: tuple[str, ...]
    actuated_joint_names: tuple[str, ...]
    mimics: tuple[Mimic, ...]
    S_m: np.ndarray | None = None
    motor_names: tuple[str, ...] = ()
    motor_joint_names: tuple[str, ...] = ()

    @property
    def num_fingers(self) -> int:
        return len(self.fingers)

    @property
    def independent_joint_names(self) -> tuple[str, ...]:
        followers = {m.follower for m in self.mimics}
        return tuple(j for j in self.joint_names if j not in followers)

    def finger_index(self, finger: str) -> int:
        if finger not in self.fingers:
            raise ValueError(
                f"finger must be one of {list(self.fingers)} of {self.name}, "
                f"got {finger!r}"
            )
        return self.fingers.index(finger)


def data_folder(name: str) -> Path:
    """An installed data folder of the package (``urdf`` or ``diagrams``)."""
    installed = Path(str(importlib.resources.files("drake_synergy"))) / name
    if installed.is_dir():
        return installed
    # A source checkout on PYTHONPATH, or an editable install: the top-level
    # folders that the wheel maps into the package.
    return Path(__file__).resolve().parents[2] / name


def _urdf_root() -> Path:
    return data_folder("urdf")


def package_xml() -> str:
    """Path of the shipped ``urdf/package.xml`` (package ``drake_synergy``)."""
    path = _urdf_root() / "package.xml"
    if not path.exists():
        raise FileNotFoundError(f"the installed package lacks {path}")
    return str(path)


def model_path(name: str) -> Path:
    """File path of a shipped hand (URDF) or object (SDF) model."""
    if name in HAND_NAMES:
        return _urdf_root() / name / f"{name}.urdf"
    if name in OBJECT_NAMES:
        return _urdf_root() / "objects" / f"{name}.sdf"
    raise ValueError(
        f"model name must be one of {list(HAND_NAMES + OBJECT_NAMES)}, got {name!r}"
    )


def make_parser(plant: MultibodyPlant) -> Parser:
    """A Parser whose package map knows ``drake_synergy`` (the models) and
    ``drake_synergy_diagrams`` (the scenes)."""
    parser = Parser(plant)
    package_map = parser.package_map()
    if not package_map.Contains(PACKAGE_NAME):
        package_map.AddPackageXml(package_xml())
    if not package_map.Contains(SCENES_PACKAGE_NAME):
        package_map.Add(SCENES_PACKAGE_NAME, str(data_folder("diagrams")))
    return parser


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


@functools.cache
def hand_spec(name: str) -> HandSpec:
    """The HandSpec of a shipped hand, read from its URDF."""
    if name not in HAND_NAMES:
        raise ValueError(f"hand name must be one of {list(HAND_NAMES)}, got {name!r}")
    root = ET.parse(model_path(name)).getroot()
    joints, mimics = [], []
    for joint in root.findall("joint"):
        if joint.get("type") == "fixed":
            continue
        joints.append(joint.get("name"))
        mimic = joint.find("mimic")
        if mimic is not None:
            mimics.append(
                Mimic(
                    follower=joint.get("name"),
                    leader=mimic.get("joint"),
                    multiplier=float(mimic.get("multiplier", "1")),
                    offset=float(mimic.get("offset", "0")),
                )
            )
    transmitted = {t.find("joint").get("name") for t in root.findall("transmission")}
    fingers = _FINGERS[name]
    is_s5fh = name == "schunk_s5fh"
    return HandSpec(
        name=name,
        url=f"package://{PACKAGE_NAME}/{name}/{name}.urdf",
        fingers=fingers,
        tip_frames=tuple(f"{f}_tip" for f in fingers),
        joint_names=tuple(joints),
        actuated_joint_names=tuple(j for j in joints if j in transmitted),
        mimics=tuple(mimics),
        S_m=S5FH_S_M.copy() if is_s5fh else None,
        motor_names=_S5FH_MOTORS if is_s5fh else (),
        motor_joint_names=S5FH_LEADERS if is_s5fh else (),
    )


def add_hand(
    plant: MultibodyPlant,
    name: str,
    X_WP: RigidTransform | None = None,
    *,
    model_name: str | None = None,
) -> ModelInstanceIndex:
    """Adds a shipped hand and welds its ``palm`` frame to world at ``X_WP``.

    Args:
        plant: a plant not yet finalized.
        name: one of HAND_NAMES.
        X_WP: pose of the palm in world (identity by default).
        model_name: instance name, when the same hand is added twice.
    """
    spec = hand_spec(name)
    parser = make_parser(plant)
    if model_name is not None:
        text = (
            model_path(name)
            .read_text()
            .replace(f'<robot name="{name}"', f'<robot name="{model_name}"', 1)
        )
        (instance,) = parser.AddModelsFromString(text, "urdf")
    else:
        (instance,) = parser.AddModels(url=spec.url)
    plant.WeldFrames(
        plant.world_frame(),
        plant.GetFrameByName("palm", instance),
        X_WP if X_WP is not None else RigidTransform(),
    )
    return instance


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

    The object must start clear of the hands already in ``plant`` (the
    shipped hands added by add_hand, at their default joint positions at
    this call): a ValueError says how deep it starts inside which link, so
    that a ball left at the origin (inside the palm) is not simulated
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


def _hands_in(plant: MultibodyPlant) -> list[tuple[str, ModelInstanceIndex]]:
    """(hand name, instance) of every shipped hand in ``plant``."""
    hands = []
    for i in range(plant.num_model_instances()):
        instance = ModelInstanceIndex(i)
        name = plant.GetModelInstanceName(instance)
        if name in HAND_NAMES and plant.HasFrameNamed("palm", instance):
            hands.append((name, instance))
    return hands


def _palm_weld(plant: MultibodyPlant, instance) -> RigidTransform | None:
    """X_WP of a palm welded to world by add_hand, else None."""
    for index in plant.GetJointIndices(instance):
        joint = plant.get_joint(index)
        if (
            joint.type_name() == "weld"
            and joint.frame_on_parent().index() == plant.world_frame().index()
            and joint.frame_on_child().name() == "palm"
        ):
            return joint.X_FM()
    return None


def _check_clear_of_hands(plant, name: str, X_WO: RigidTransform, scale: float):
    """Raises ValueError when object ``name`` at ``X_WO`` penetrates a hand of
    ``plant`` at its default positions (checked on a private calculator
    plant holding only that hand and the object)."""
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.framework import DiagramBuilder

    for hand, instance in _hands_in(plant):
        X_WP = _palm_weld(plant, instance)
        if X_WP is None:
            continue
        builder = DiagramBuilder()
        calc, scene_graph = AddMultibodyPlant(
            MultibodyPlantConfig(time_step=0.0), builder
        )
        calc_hand = add_hand(calc, hand, X_WP)
        for j in plant.GetJointIndices(instance):
            joint = plant.get_joint(j)
            if joint.num_positions() == 1:
                calc.GetJointByName(joint.name(), calc_hand).set_default_positions(
                    joint.default_positions()
                )
        add_object(calc, name, X_WO, scale=scale, check_clear=False)
        calc.Finalize()
        diagram = builder.Build()
        context = diagram.CreateDefaultContext()
        query = scene_graph.get_query_output_port().Eval(
            scene_graph.GetMyContextFromRoot(context)
        )
        inspector = query.inspector()
        for pair in query.ComputePointPairPenetration():
            bodies = [
                calc.GetBodyFromFrameId(inspector.GetFrameId(g))
                for g in (pair.id_A, pair.id_B)
            ]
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
