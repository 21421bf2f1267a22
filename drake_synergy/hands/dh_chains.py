"""Denavit-Hartenberg finger chains and the URDF of a hand built from them.

Every hand model is a palm plus one DH chain per finger, each row
H = Rz(q + theta) Tz(d) Tx(a) Rx(alpha) a joint; TIP_RADII holds each hand's
fingertip sphere radius (the models' READMEs give their provenance).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_synergy.hands.urdf_writer import (
    FrameDef,
    JointDef,
    LinkDef,
    Segment,
    rot_x,
    rot_z,
    translation,
    write_urdf,
)

MM = 1e-3
DEG = np.pi / 180.0
# Radius of each hand's fingertip spheres (m), centred on the <finger>_tip
# frames; the models' READMEs give their provenance.
TIP_RADII = {"paradigmatic_hand": 0.008, "dlr_hand_ii": 0.012, "schunk_s5fh": 0.009}


@dataclasses.dataclass(frozen=True)
class DhJoint:
    """One standard DH row, H = Rz(q + theta) Tz(d) Tx(a) Rx(alpha), and its joint."""

    name: str
    a: float
    alpha: float
    d: float
    theta: float
    lower: float
    upper: float
    effort: float
    mass: float
    mimic: tuple[str, float] | None = None


@dataclasses.dataclass(frozen=True)
class DhFinger:
    name: str
    X_PB: np.ndarray  # finger base frame in the palm frame
    rows: tuple[DhJoint, ...]
    radius: float
    tip_radius: float
    # The first row's joint already exists (a joint shared by two chains).
    shares_first_joint: bool = False


def _dh_chain(finger: DhFinger, damping: float) -> tuple[list, list, FrameDef]:
    """Links, joints and the tip frame of a DH chain rooted at ``palm``."""
    links, joints = [], []
    parent, X_post = "palm", finger.X_PB
    for k, row in enumerate(finger.rows):
        link_name = f"{row.name}_link"
        end = (row.a, 0.0, row.d)
        if not (k == 0 and finger.shares_first_joint):
            joints.append(
                JointDef(
                    name=row.name,
                    parent=parent,
                    child=link_name,
                    X_PC=X_post @ rot_z(row.theta),
                    lower=row.lower,
                    upper=row.upper,
                    effort=row.effort,
                    damping=damping,
                    mimic=row.mimic,
                )
            )
            segments = []
            if row.d != 0:
                segments.append(Segment((0, 0, 0), (0, 0, row.d), finger.radius))
            if row.a != 0:
                segments.append(Segment((0, 0, row.d), end, finger.radius))
            is_last = k == len(finger.rows) - 1
            links.append(
                LinkDef(
                    name=link_name,
                    mass=row.mass,
                    segments=tuple(segments),
                    tip_sphere=(end, finger.tip_radius) if is_last else None,
                )
            )
        parent = link_name
        X_post = translation(*end) @ rot_x(row.alpha)
    tip = FrameDef(f"{finger.name}_tip", parent, X_post)
    return links, joints, tip


def _dh_model(name, palm, fingers, comment, damping, color) -> dict:
    """The keyword arguments of write_urdf for a palm and its DH fingers."""
    links, joints, frames = [palm], [], []
    for finger in fingers:
        finger_links, finger_joints, tip = _dh_chain(finger, damping)
        links += finger_links
        joints += finger_joints
        frames.append(tip)
    return {
        "name": name,
        "links": links,
        "joints": joints,
        "frames": frames,
        "comment": comment,
        "color": color,
    }


def _dh_hand(name, palm, fingers, comment, damping, color) -> str:
    return write_urdf(**_dh_model(name, palm, fingers, comment, damping, color))
