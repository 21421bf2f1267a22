"""The three hand models, as kinematic chains; writes ``urdf/<hand>/<hand>.urdf``.

Every number here is explained in the README of the model's folder. Run
``python -m drake_synergy.hand_definitions OUTPUT_DIR`` to rewrite the URDFs
(``OUTPUT_DIR`` is the ``urdf/`` folder of a checkout).
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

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


def _dh_hand(name, palm, fingers, comment, damping, color) -> str:
    links, joints, frames = [palm], [], []
    for finger in fingers:
        finger_links, finger_joints, tip = _dh_chain(finger, damping)
        links += finger_links
        joints += finger_joints
        frames.append(tip)
    return write_urdf(
        name=name,
        links=links,
        joints=joints,
        frames=frames,
        comment=comment,
        color=color,
    )


# --- paradigmatic human hand (Gabiccini et al. 2011, as used by SynGrasp) ----

# Active human ranges of motion (rad), rounded; they bound the posture search
# of the synergy generator (the model itself is used kinematically).
_HUMAN_LIMITS = {
    "thumb_1": (-1.6, 0.6),
    "thumb_2": (-0.3, 2.0),
    "thumb_3": (-0.6, 1.2),
    "thumb_4": (-0.3, 1.4),
    "abd": (-0.35, 0.35),
    "mcp": (-0.35, 1.6),
    "pip": (0.0, 1.9),
    "dip": (0.0, 1.3),
}


def paradigmatic_urdf() -> str:
    """DH rows [alpha, a, theta = q, d = 0] and bases Rz(+90 deg) of DESIGN.md."""
    a_mm = {
        "thumb": (0, 25, 15, 10),
        "index": (0, 37, 30, 15),
        "middle": (0, 40, 35, 17),
        "ring": (0, 37, 30, 15),
        "little": (0, 27, 25, 10),
    }
    base_mm = {
        "thumb": (-37, 45, 0),
        "index": (-24, 73, 0),
        "middle": (-8, 73, 0),
        "ring": (8, 73, 0),
        "little": (24, 73, 0),
    }
    fingers = []
    for finger, lengths in a_mm.items():
        if finger == "thumb":
            alphas = (-90 * DEG, 0.0, 90 * DEG, 0.0)
            names = [f"thumb_{k}" for k in range(1, 5)]
            limits = [_HUMAN_LIMITS[n] for n in names]
        else:
            alphas = (-90 * DEG, 0.0, 0.0, 0.0)
            kinds = ("abd", "mcp", "pip", "dip")
            names = [f"{finger}_{kind}" for kind in kinds]
            limits = [_HUMAN_LIMITS[kind] for kind in kinds]
        rows = tuple(
            DhJoint(
                name=names[k],
                a=lengths[k] * MM,
                alpha=alphas[k],
                d=0.0,
                theta=0.0,
                lower=limits[k][0],
                upper=limits[k][1],
                effort=1.0,
                mass=0.02 if lengths[k] else 0.005,
            )
            for k in range(4)
        )
        X_PB = translation(*(np.array(base_mm[finger]) * MM)) @ rot_z(90 * DEG)
        fingers.append(
            DhFinger(
                finger,
                X_PB,
                rows,
                radius=0.008,
                tip_radius=TIP_RADII["paradigmatic_hand"],
            )
        )
    palm = LinkDef(
        name="palm", mass=0.3, box=((-0.005, 0.035, 0.0), (0.075, 0.09, 0.02))
    )
    return _dh_hand(
        "paradigmatic_hand",
        palm,
        fingers,
        "Generated by drake_synergy.hand_definitions; see README.md.",
        damping=0.01,
        color="0.93 0.76 0.65 1",
    )


# --- SCHUNK S5FH (Ficuciello et al., Table I, base transforms and S_m of eq. (1)) ----

# Rows: thumb_opposition ... little_dip; columns: motors m1..m9.
S5FH_S_M = np.zeros((20, 9))
for _row, _col, _value in [
    (0, 0, 0.5),
    (1, 1, 0.29),
    (2, 1, 0.29),
    (3, 1, 0.42),
    (4, 8, 0.25),
    (5, 2, 1.0),
    (6, 3, 0.49),
    (7, 3, 0.51),
    (8, 4, 1.0),
    (9, 5, 0.49),
    (10, 5, 0.51),
    (11, 0, 0.5),
    (12, 8, 0.25),
    (13, 6, 0.26),
    (14, 6, 0.36),
    (15, 6, 0.38),
    (16, 8, 0.5),
    (17, 7, 0.26),
    (18, 7, 0.36),
    (19, 7, 0.38),
]:
    S5FH_S_M[_row, _col] = _value

S5FH_JOINTS = (
    "thumb_opposition",
    "thumb_cmc",
    "thumb_mcp",
    "thumb_dip",
    "index_spread",
    "index_mcp",
    "index_pip",
    "index_dip",
    "middle_mcp",
    "middle_pip",
    "middle_dip",
    "palm",
    "ring_spread",
    "ring_mcp",
    "ring_pip",
    "ring_dip",
    "little_spread",
    "little_mcp",
    "little_pip",
    "little_dip",
)
# The joint that carries each motor's actuator; the others follow by <mimic>.
S5FH_LEADERS = (
    "thumb_opposition",
    "thumb_cmc",
    "index_mcp",
    "index_pip",
    "middle_mcp",
    "middle_pip",
    "ring_mcp",
    "little_mcp",
    "index_spread",
)
# Upper joint limits of the real hand (rad); every lower limit is 0.
_S5FH_UPPER = {
    "thumb_opposition": 0.99,
    "palm": 0.99,
    "thumb_cmc": 0.97,
    "thumb_mcp": 0.97,
    "thumb_dip": 1.41,
    "index_mcp": 0.80,
    "middle_mcp": 0.80,
    "index_pip": 1.33,
    "middle_pip": 1.33,
    "index_dip": 1.39,
    "middle_dip": 1.39,
    "ring_mcp": 0.98,
    "little_mcp": 0.98,
    "ring_pip": 1.36,
    "little_pip": 1.36,
    "ring_dip": 1.44,
    "little_dip": 1.44,
    "little_spread": 0.58,
    "index_spread": 0.29,
    "ring_spread": 0.29,
}
# Leader joint effort limits (N m): about 10 N at the fingertip of each chain.
_S5FH_EFFORT = {
    "thumb_opposition": 1.0,
    "thumb_cmc": 1.0,
    "index_mcp": 0.9,
    "index_pip": 0.45,
    "middle_mcp": 1.0,
    "middle_pip": 0.5,
    "ring_mcp": 1.0,
    "little_mcp": 0.8,
    "index_spread": 0.5,
}
# Link masses (kg): the real hand weighs 1.3 kg, most of it in the palm.
_S5FH_LINK_MASS = 0.02


def _s5fh_homogeneous(rows) -> np.ndarray:
    X = np.array(rows, dtype=float)
    X[:3, 3] *= MM
    return X


def s5fh_base_transforms() -> dict[str, np.ndarray]:
    """T_t, T_i, T_m, T_r = T_l of Ficuciello et al. §II-B (palm base frame, m)."""
    c, s = np.cos(15 * DEG), np.sin(15 * DEG)
    T_t = _s5fh_homogeneous(
        [[1, 0, 0, 16.90], [0, s, c, 45.96 * c], [0, -c, s, 20.26 + 45.96 * s]]
        + [[0, 0, 0, 1]]
    )
    T_i = _s5fh_homogeneous(
        [[0, -1, 0, 25], [1, 0, 0, 110], [0, 0, 1, 6], [0, 0, 0, 1]]
    )
    T_m = _s5fh_homogeneous([[0, 0, 1, 0], [1, 0, 0, 110], [0, 1, 0, -6], [0, 0, 0, 1]])
    T_r = _s5fh_homogeneous(
        [[1, 0, 0, -18.40], [0, 0, -1, 44.394], [0, 1, 0, 0], [0, 0, 0, 1]]
    )
    return {"thumb": T_t, "index": T_i, "middle": T_m, "ring": T_r, "little": T_r}


def s5fh_dh_table() -> dict[str, list[tuple[str, float, float, float, float]]]:
    """Table I of Ficuciello et al.: per finger (joint, a [m], alpha, d [m],
    theta offset)."""
    return {
        "thumb": [
            ("thumb_opposition", 0.0, 90 * DEG, 0.0, 0.0),
            ("thumb_cmc", 48.50 * MM, 0.0, 0.0, 0.0),
            ("thumb_mcp", 30 * MM, 0.0, 0.0, 0.0),
            ("thumb_dip", 20 * MM, 0.0, 0.0, 0.0),
        ],
        "index": [
            ("index_spread", 0.0, 90 * DEG, 0.0, 0.0),
            ("index_mcp", 48.04 * MM, 0.0, 0.0, 0.0),
            ("index_pip", 26 * MM, 0.0, 0.0, 0.0),
            ("index_dip", 15 * MM, 0.0, 0.0, 0.0),
        ],
        "middle": [
            ("middle_mcp", 50.04 * MM, 0.0, 0.0, 0.0),
            ("middle_pip", 32 * MM, 0.0, 0.0, 0.0),
            ("middle_dip", 15 * MM, 0.0, 0.0, 0.0),
        ],
        "ring": [
            ("palm", 0.0, 90 * DEG, (-103 + 44.394) * MM, 0.0),
            ("ring_spread", 0.0, -90 * DEG, 6 * MM, -90 * DEG),
            ("ring_mcp", 50.04 * MM, 0.0, 0.0, 0.0),
            ("ring_pip", 32 * MM, 0.0, 0.0, 0.0),
            ("ring_dip", 15 * MM, 0.0, 0.0, 0.0),
        ],
        "little": [
            ("palm", -21.5 * MM, 90 * DEG, (-103 + 44.394 + 9.5) * MM, 0.0),
            ("little_spread", 0.0, -90 * DEG, 0.0, -90 * DEG),
            ("little_mcp", 44.54 * MM, 0.0, 0.0, 0.0),
            ("little_pip", 22 * MM, 0.0, 0.0, 0.0),
            ("little_dip", 15 * MM, 0.0, 0.0, 0.0),
        ],
    }


def s5fh_mimic(joint: str) -> tuple[str, float] | None:
    """(leader, S_m[j,k] / S_m[leader,k]) for a follower joint, else None."""
    j = S5FH_JOINTS.index(joint)
    k = int(np.flatnonzero(S5FH_S_M[j])[0])
    leader = S5FH_LEADERS[k]
    if leader == joint:
        return None
    ratio = S5FH_S_M[j, k] / S5FH_S_M[S5FH_JOINTS.index(leader), k]
    return leader, float(ratio)


def _s5fh_limits(joint: str) -> tuple[float, float]:
    """Followers' ranges are the leader's scaled by the coupling ratio.

    That keeps q = S_m m consistent at the limits; the ratios of S_m make these
    equal to (or within 0.01 rad of) the real hand's ranges.
    """
    mimic = s5fh_mimic(joint)
    if mimic is None:
        return 0.0, _S5FH_UPPER[joint]
    leader, ratio = mimic
    return 0.0, ratio * _S5FH_UPPER[leader]


def s5fh_urdf() -> str:
    bases = s5fh_base_transforms()
    fingers = []
    for finger, table in s5fh_dh_table().items():
        rows = []
        for name, a, alpha, d, theta in table:
            lower, upper = _s5fh_limits(name)
            mimic = s5fh_mimic(name)
            rows.append(
                DhJoint(
                    name=name,
                    a=a,
                    alpha=alpha,
                    d=d,
                    theta=theta,
                    lower=lower,
                    upper=upper,
                    effort=_S5FH_EFFORT.get(name, 0.0),
                    mass=_S5FH_LINK_MASS,
                    mimic=mimic,
                )
            )
        fingers.append(
            DhFinger(
                finger,
                bases[finger],
                tuple(rows),
                radius=0.008,
                tip_radius=TIP_RADII["schunk_s5fh"],
                shares_first_joint=(finger == "little"),
            )
        )
    palm = LinkDef(name="palm", mass=0.9, box=((0.0, 0.05, 0.0), (0.085, 0.1, 0.03)))
    return _dh_hand(
        "schunk_s5fh",
        palm,
        fingers,
        "Generated by drake_synergy.hand_definitions; see README.md.",
        damping=0.02,
        color="0.25 0.25 0.28 1",
    )


# --- DLR Hand II (4 identical 3-DoF fingers, distal coupled 1:1 to medial) ---

DLR_FINGERS = ("thumb", "index", "middle", "ring")
DLR_PROXIMAL, DLR_MEDIAL, DLR_DISTAL = 0.075, 0.040, 0.040
DLR_TIP_RADIUS = TIP_RADII["dlr_hand_ii"]
# Finger base frames in the palm frame: z along the stretched finger, y the
# flexion side (towards the grasped object), x the flexion axis.
DLR_FINGER_SPACING = 0.042
# The thumb is the middle finger mirrored through a plane tilted by 30 deg
# from the palm plane through a ball of radius 35 mm touched by the middle
# fingertip at proximal 10 deg, medial 30 deg: it opposes the fingers with the
# same joint angles (translation(b) Rz(pi) Rx(2 * 30 deg), b from the mirror).
DLR_THUMB_BASE = (0.0, 0.074, -0.043)
DLR_THUMB_TILT = 60 * DEG
# Effort limits (N m): 30 N at the fingertip centre with the finger stretched.
DLR_EFFORT = {"abd": 2.0, "prox": 4.65, "med": 2.4}
# Link masses (kg), 0.375 kg per finger including its base and motors.
DLR_MASS = {"abd": 0.12, "prox": 0.14, "med": 0.07, "dist": 0.045}


def dlr_finger_bases() -> dict[str, np.ndarray]:
    """X_PF of each finger base.

    Index, middle and ring stand in a row along x; the thumb stands in front
    of the palm, turned 180 deg about z so that it flexes towards the fingers,
    and leans forward by DLR_THUMB_TILT.
    """
    s = DLR_FINGER_SPACING
    bases = {
        "index": translation(s, 0, 0),
        "middle": translation(0, 0, 0),
        "ring": translation(-s, 0, 0),
    }
    bases["thumb"] = translation(*DLR_THUMB_BASE) @ rot_z(np.pi) @ rot_x(DLR_THUMB_TILT)
    return {f: bases[f] for f in DLR_FINGERS}


def dlr_urdf() -> str:
    links = [
        LinkDef(name="palm", mass=0.5, box=((0.0, 0.03, -0.05), (0.12, 0.1, 0.08)))
    ]
    joints, frames = [], []
    flex_axis = (-1.0, 0.0, 0.0)
    for finger, X_PF in dlr_finger_bases().items():
        chain = [
            ("abd", "palm", X_PF, (0.0, 1.0, 0.0), (-30 * DEG, 30 * DEG), None, 0.0),
            ("prox", "abd", np.eye(4), flex_axis, (-20 * DEG, 86 * DEG), None, 0.0),
            ("med", "prox", translation(0, 0, DLR_PROXIMAL), flex_axis,
             (-10 * DEG, 105 * DEG), None, DLR_PROXIMAL),
            ("dist", "med", translation(0, 0, DLR_MEDIAL), flex_axis,
             (-10 * DEG, 105 * DEG), (f"{finger}_med", 1.0), DLR_MEDIAL),
        ]  # fmt: skip
        lengths = {"abd": 0.0, "prox": DLR_PROXIMAL, "med": DLR_MEDIAL}
        lengths["dist"] = DLR_DISTAL
        for kind, parent, X_PC, axis, (lower, upper), mimic, _ in chain:
            name = f"{finger}_{kind}"
            parent_link = "palm" if parent == "palm" else f"{finger}_{parent}_link"
            joints.append(
                JointDef(
                    name=name,
                    parent=parent_link,
                    child=f"{name}_link",
                    X_PC=X_PC,
                    lower=lower,
                    upper=upper,
                    effort=DLR_EFFORT.get(kind, 0.0),
                    damping=0.01,
                    axis=axis,
                    mimic=mimic,
                )
            )
            length = lengths[kind]
            segments = (Segment((0, 0, 0), (0, 0, length), 0.011),) if length else ()
            is_tip = kind == "dist"
            links.append(
                LinkDef(
                    name=f"{name}_link",
                    mass=DLR_MASS[kind],
                    segments=segments,
                    tip_sphere=((0, 0, length), DLR_TIP_RADIUS) if is_tip else None,
                )
            )
        frames.append(
            FrameDef(
                f"{finger}_tip", f"{finger}_dist_link", translation(0, 0, DLR_DISTAL)
            )
        )
    return write_urdf(
        name="dlr_hand_ii",
        links=links,
        joints=joints,
        frames=frames,
        comment="Generated by drake_synergy.hand_definitions; see README.md.",
        color="0.55 0.6 0.68 1",
    )


GENERATORS = {
    "paradigmatic_hand": paradigmatic_urdf,
    "dlr_hand_ii": dlr_urdf,
    "schunk_s5fh": s5fh_urdf,
}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m drake_synergy.hand_definitions URDF_DIR")
        return 2
    out = Path(argv[0])
    for name, generate in GENERATORS.items():
        path = out / name / f"{name}.urdf"
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".urdf.tmp")
        tmp.write_text(generate())
        tmp.replace(path)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
