"""Data shared by the MJCF and URDF/SDF converters: the body tree of a model,
the couplings found in it, and the record of steps and guesses.

The converters read the model's XML directly (not through Drake) because the
palm cut, the couplings and the actuators must be settled before Drake ever
sees the file: Drake drops tendons, equalities and sites silently or with a
warning, so what they meant is only recoverable from the source."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

# The joint types that add one coordinate to q.
MOVING_JOINT_TYPES = ("hinge", "slide", "revolute", "prismatic", "continuous")

# A body that Drake refuses (zero mass on a joint) gets this mass and a
# diagonal rotational inertia; small enough not to change the hand's dynamics.
SMALL_MASS = 1e-3  # kg
SMALL_INERTIA = 1e-9  # kg m^2

# Effort limit of an actuator whose model states none.
DEFAULT_EFFORT = 1.0  # N m (or N for a prismatic joint)


@dataclass
class Coupling:
    """q_follower = multiplier * q_leader + offset, as written in the model."""

    follower: str
    leader: str
    multiplier: float
    offset: float
    source: str  # where it came from, e.g. "tendon robot0:T_FFJ1c"


@dataclass
class BodyTree:
    """The kinematic tree of a model: each body's parent and the joints that
    connect it to its parent (name, type), bodies in document order."""

    parent: dict[str, str | None] = field(default_factory=dict)
    joints: dict[str, list[tuple[str, str]]] = field(default_factory=dict)
    order: list[str] = field(default_factory=list)

    def add(self, body: str, parent: str | None, joints: list[tuple[str, str]]):
        self.parent[body] = parent
        self.joints[body] = joints
        self.order.append(body)

    def children(self, body: str | None) -> list[str]:
        return [b for b in self.order if self.parent[b] == body]

    def path(self, body: str) -> list[str]:
        """The bodies from the root down to ``body`` (inclusive)."""
        out = []
        node: str | None = body
        while node is not None:
            out.append(node)
            node = self.parent[node]
        return out[::-1]

    def subtree(self, body: str) -> list[str]:
        return [b for b in self.order if body in self.path(b)]

    def moving_joints(self, body: str) -> list[str]:
        return [n for n, t in self.joints[body] if t in MOVING_JOINT_TYPES]

    def has_moving_joint_below(self, body: str) -> bool:
        return any(self.moving_joints(b) for b in self.subtree(body) if b != body)

    def lowest_common_ancestor(self, bodies: list[str]) -> str:
        paths = [self.path(b) for b in bodies]
        common = None
        for level in zip(*paths, strict=False):
            if all(node == level[0] for node in level):
                common = level[0]
            else:
                break
        if common is None:
            raise ValueError(f"bodies {bodies} share no common ancestor")
        return common


@dataclass
class Record:
    """Every step taken and every guess made, printed as they happen and kept
    for the comments at the top of the hand description."""

    log: Callable[[str], None] = print
    steps: list[str] = field(default_factory=list)
    guesses: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    def step(self, text: str) -> None:
        self.steps.append(text)
        self.log(f"step: {text}")

    def guess(self, text: str) -> None:
        self.guesses.append(text)
        self.log(f"guess: {text}")

    def warn(self, text: str) -> None:
        self.warnings.append(text)
        self.log(f"warning: {text}")


def physical_inertia(matrix) -> tuple[list[list[float]], bool]:
    """(a rotational inertia Drake accepts, whether it had to change): the
    principal moments made positive and the smallest raised until the
    triangle inequality (I1 + I2 >= I3) holds, about the same axes."""
    import numpy as np

    I = np.asarray(matrix, dtype=float)
    moments, axes = np.linalg.eigh((I + I.T) / 2)
    fixed = np.maximum(moments, SMALL_INERTIA)
    fixed.sort()
    order = np.argsort(np.maximum(moments, SMALL_INERTIA))
    axes = axes[:, order]
    if fixed[0] + fixed[1] < fixed[2] * (1 + 1e-9):
        fixed[0] = fixed[2] * (1 + 1e-6) - fixed[1]
    changed = not np.allclose(np.sort(moments), fixed, rtol=1e-9, atol=0)
    return (axes @ np.diag(fixed) @ axes.T).tolist(), changed


def candidates(name: str, names: list[str], count: int = 5) -> str:
    """A few of ``names`` that look like ``name`` (for an error message)."""
    import difflib

    close = difflib.get_close_matches(name, names, n=count, cutoff=0.3)
    rest = [n for n in names if n not in close]
    return ", ".join((close + rest)[:count])


def parse_floats(text: str | None, count: int | None = None) -> list[float] | None:
    if text is None:
        return None
    values = [float(v) for v in text.split()]
    if count is not None and len(values) == 1 and count > 1:
        values = values * count
    return values


def format_float(value: float) -> str:
    text = f"{value:.6g}"
    return "0" if text == "-0" else text


def choose_follower(
    first: str, second: str, followers: set[str], actuated: set[str]
) -> tuple[str, str] | None:
    """(follower, leader) for a coupling of two joints: the follower is a
    joint without an actuator if one is, else ``first``; a joint is never a
    follower twice and the chain of couplings never loops."""
    options = [(first, second), (second, first)]
    options.sort(key=lambda fl: (fl[0] in actuated, fl != (first, second)))
    for follower, leader in options:
        if follower not in followers and follower != leader:
            return follower, leader
    return None


def creates_loop(couplings: list[Coupling], follower: str, leader: str) -> bool:
    leaders = {c.follower: c.leader for c in couplings}
    node = leader
    seen = set()
    while node in leaders and node not in seen:
        seen.add(node)
        node = leaders[node]
    return node == follower or follower in seen
