"""The SCHUNK S5FH: Ficuciello et al.'s Table I, base transforms and S_m of eq. (1).

20 joints in the paper's order, 9 motors (the columns of S_m); one leader
joint per motor, the others ``<mimic>`` with multiplier S_m[j,k]/S_m[l_k,k].
Every number is explained in urdf/schunk_s5fh/README.md.
"""

from __future__ import annotations

import numpy as np

from drake_synergy.hands.dh_chains import (
    DEG,
    MM,
    TIP_RADII,
    DhFinger,
    DhJoint,
    _dh_model,
)
from drake_synergy.hands.urdf_writer import LinkDef, write_urdf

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
    return write_urdf(**s5fh_model())


def s5fh_model() -> dict:
    """The keyword arguments of write_urdf for the S5FH (Table I)."""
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
    return _dh_model(
        "schunk_s5fh",
        palm,
        fingers,
        "Generated by drake_synergy.hands.hand_definitions; see README.md.",
        damping=0.02,
        color="0.25 0.25 0.28 1",
    )
