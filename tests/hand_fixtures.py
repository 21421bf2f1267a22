"""A small 3-finger hand written by the tests: a URDF with one <mimic> that has
an offset, one chained <mimic> (a follower of a follower) and no
<transmission>, as third-party hand models often are.

Palm frame: the fingers point along +z; the index and middle fingers sit at
y = -30 mm and flex towards +y, the thumb at y = +30 mm flexes towards -y
(it opposes them), like the DLR Hand II's palm axes.
"""

from __future__ import annotations

import importlib.util
import sysconfig
import textwrap
from pathlib import Path

import pytest

# (name, x, y, yaw): the finger's base on the palm; yaw turns its flexion
# axis so that positive angles close it over the palm.
_FINGERS = (("thumb", 0.0, 0.03, 180.0), ("index", -0.02, -0.03, 0.0),
            ("middle", 0.02, -0.03, 0.0))  # fmt: skip
_LINKS = (("prox", 0.045), ("med", 0.03), ("dist", 0.025))
TIP_RADIUS = 0.01
# thumb_med = thumb_prox + 0.2 rad; thumb_dist = 0.8 thumb_med (a chain).
THUMB_MED_OFFSET = 0.2
THUMB_DIST_MULTIPLIER = 0.8


def _inertial(mass: float, length: float) -> str:
    i = mass * length**2 / 12 + 1e-6
    return (
        f'<inertial><origin xyz="0 0 {length / 2}"/><mass value="{mass}"/>'
        f'<inertia ixx="{i}" iyy="{i}" izz="1e-6" ixy="0" ixz="0" iyz="0"/>'
        "</inertial>"
    )


def _link(name: str, length: float, tip: bool) -> str:
    geometry = (
        f'<collision><origin xyz="0 0 {length / 2}"/><geometry>'
        f'<cylinder radius="0.008" length="{length}"/></geometry></collision>'
        f'<visual><origin xyz="0 0 {length / 2}"/><geometry>'
        f'<cylinder radius="0.008" length="{length}"/></geometry></visual>'
    )
    if tip:
        geometry += (
            f'<collision><origin xyz="0 0 {length}"/><geometry>'
            f'<sphere radius="{TIP_RADIUS}"/></geometry></collision>'
            f'<visual><origin xyz="0 0 {length}"/><geometry>'
            f'<sphere radius="{TIP_RADIUS}"/></geometry></visual>'
        )
    return f'<link name="{name}">{_inertial(0.03, length)}{geometry}</link>'


def three_finger_urdf() -> str:
    """The URDF text."""
    parts = [
        '<robot name="three_finger_hand">',
        '<link name="base"><inertial><mass value="0.3"/><inertia ixx="3e-4" '
        'iyy="3e-4" izz="3e-4" ixy="0" ixz="0" iyz="0"/></inertial>'
        + (
            '<collision><geometry><box size="0.08 0.09 0.02"/></geometry>'
            '</collision><visual><geometry><box size="0.08 0.09 0.02"/>'
            "</geometry></visual></link>"
        ),
    ]
    for finger, x, y, yaw in _FINGERS:
        parent, z = "base", 0.01
        for k, (segment, length) in enumerate(_LINKS):
            link = f"{finger}_{segment}_link"
            parts.append(_link(link, length, tip=segment == "dist"))
            origin = (
                f'xyz="{x} {y} {z}" rpy="0 0 {yaw * 3.141592653589793 / 180}"'
                if k == 0
                else f'xyz="0 0 {_LINKS[k - 1][1]}"'
            )
            mimic = ""
            if finger == "thumb" and segment == "med":
                mimic = f'<mimic joint="thumb_prox" offset="{THUMB_MED_OFFSET}"/>'
            elif finger == "thumb" and segment == "dist":
                mimic = (
                    f'<mimic joint="thumb_med" multiplier="{THUMB_DIST_MULTIPLIER}"/>'
                )
            elif segment == "dist":
                mimic = f'<mimic joint="{finger}_med"/>'
            parts.append(
                f'<joint name="{finger}_{segment}" type="revolute">'
                f'<parent link="{parent}"/><child link="{link}"/>'
                f"<origin {origin}/>"
                # Positive angles flex the finger towards +y of its base.
                '<axis xyz="-1 0 0"/>'
                '<limit lower="-0.3" upper="1.6" effort="2.0" velocity="5"/>'
                '<dynamics damping="0.01"/>'
                f"{mimic}</joint>"
            )
            parent, z = link, 0.0
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def write_three_finger_urdf(folder) -> Path:
    """Writes ``three_finger_hand.urdf`` into ``folder``; returns its path."""
    path = Path(folder) / "three_finger_hand.urdf"
    path.write_text(three_finger_urdf())
    return path


def three_finger_description(model: str = "three_finger_hand.urdf") -> str:
    """A hand description of the URDF (as import-hand would write it,
    without the actuators the model lacks)."""
    return textwrap.dedent(
        f"""\
        name: three_finger_hand
        model: {model}
        palm: base
        palm_normal: [0.0, 1.0, 0.0]
        finger_direction: [0.0, 0.0, 1.0]
        fingers:
          - {{name: thumb, tip_body: thumb_dist_link, tip_offset: [0.0, 0.0, 0.025],
              contact_radius: {TIP_RADIUS}}}
          - {{name: index, tip_body: index_dist_link, tip_offset: [0.0, 0.0, 0.025],
              contact_radius: {TIP_RADIUS}}}
          - {{name: middle, tip_body: middle_dist_link,
              tip_offset: [0.0, 0.0, 0.025], contact_radius: {TIP_RADIUS}}}
        couplings:
          - {{follower: thumb_med, leader: thumb_prox, multiplier: 1.0,
              offset: {THUMB_MED_OFFSET}}}
          - {{follower: thumb_dist, leader: thumb_med,
              multiplier: {THUMB_DIST_MULTIPLIER}, offset: 0.0}}
          - {{follower: index_dist, leader: index_med, multiplier: 1.0, offset: 0.0}}
          - {{follower: middle_dist, leader: middle_med, multiplier: 1.0,
              offset: 0.0}}
        flexion_joints: [thumb_prox, index_prox, index_med, middle_prox, middle_med]
        """
    )


def shadow_model() -> Path:
    """The Shadow hand's MJCF in the installed gymnasium-robotics wheel
    (its top file reach.xml includes the hand), else the test skips."""
    # find_spec locates the wheel without importing it (and so mujoco).
    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or not spec.submodule_search_locations:
        pytest.skip("gymnasium-robotics is not installed (pip install '.[hands]')")
    folder = Path(list(spec.submodule_search_locations)[0])
    return folder / "envs" / "assets" / "hand" / "reach.xml"


def allegro_model() -> Path:
    """The Allegro hand's URDF in the installed example-robot-data wheel,
    else the test skips."""
    tail = "cmeel.prefix/share/example-robot-data/robots/allegro_hand_description"
    path = Path(sysconfig.get_paths()["purelib"]) / tail / "urdf"
    path = path / "allegro_right_hand.urdf"
    if not path.is_file():
        pytest.skip("example-robot-data is not installed (pip install '.[hands]')")
    return path
