"""The guesses made when the palm or the fingertips are not given, from the
model's body tree (before conversion, so that a bad name fails before any
file is written).

Palm: the lowest common ancestor of the fingertip bodies (for a hand on a
forearm and wrist, the palm rather than the mount); with no fingertips given,
the first body below the root where the tree branches into moving chains.
Fingertips: the leaf bodies of the moving chains below the palm, one per
chain (a leaf whose name contains "tip" first)."""

from __future__ import annotations

from drake_synergy.hands.importer.common import BodyTree, Record, candidates


def _check_body(name: str, names: list[str], what: str) -> None:
    if name not in names:
        raise ValueError(
            f"{what} {name!r} is not a body of the model; candidates: "
            f"{candidates(name, names)}"
        )


def first_branching_body(tree: BodyTree) -> str:
    """Below the root with the most moving joints, the first body with two or
    more children that lead to moving joints."""
    roots = [b for b in tree.order if tree.parent[b] is None]

    def joint_count(body: str) -> int:
        return sum(len(tree.moving_joints(b)) for b in tree.subtree(body))

    node = max(roots, key=joint_count)
    while True:
        moving = [
            c
            for c in tree.children(node)
            if tree.moving_joints(c) or tree.has_moving_joint_below(c)
        ]
        if len(moving) != 1:
            return node
        node = moving[0]


def leaf_tips(tree: BodyTree, palm: str) -> list[str]:
    """One leaf body per moving chain below ``palm``, in model order."""
    chains: dict[str, list[str]] = {}
    for body in tree.subtree(palm):
        if body == palm or tree.children(body):
            continue
        path = tree.path(body)
        below = path[path.index(palm) + 1 :]
        moving = [b for b in below if tree.moving_joints(b)]
        if moving:
            chains.setdefault(moving[-1], []).append(body)
    tips = []
    for leaves in chains.values():
        named = [b for b in leaves if "tip" in b.lower()]
        tips.append((named or leaves)[0])
    return [b for b in tree.order if b in tips]


def palm_and_tips(
    tree: BodyTree,
    frames: dict[str, str],
    palm: str | None,
    fingertips: list[str] | None,
    record: Record,
) -> tuple[str, str, list[str]]:
    """(palm name for the description, palm body, fingertip bodies)."""
    bodies = list(tree.order)
    for tip in fingertips or []:
        _check_body(tip, bodies, "fingertip")
    if palm is not None:
        if palm not in bodies and palm not in frames:
            raise ValueError(
                f"palm {palm!r} is not a body or frame of the model; candidates: "
                f"{candidates(palm, bodies + list(frames))}"
            )
        palm_body = frames.get(palm, palm)
    elif fingertips:
        palm = palm_body = tree.lowest_common_ancestor(fingertips)
        record.guess(
            f"palm = {palm} (the lowest common ancestor of the given fingertips)"
        )
    else:
        palm = palm_body = first_branching_body(tree)
        record.guess(
            f"palm = {palm} (the first body below the root where the tree "
            "branches into moving chains)"
        )
    below = set(tree.subtree(palm_body)) - {palm_body}
    if fingertips:
        outside = [t for t in fingertips if t not in below]
        if outside:
            raise ValueError(
                f"fingertips {outside} are not below the palm {palm!r}; candidates: "
                f"{candidates(outside[0], sorted(below))}"
            )
        return palm, palm_body, list(fingertips)
    tips = leaf_tips(tree, palm_body)
    if len(tips) < 3:
        raise ValueError(
            f"found {len(tips)} finger chains below the palm {palm!r} "
            f"({', '.join(tips) or 'none'}); a hand needs 3 or more: give "
            "--palm or --fingertips"
        )
    record.guess(
        f"fingertips = {', '.join(tips)} (the leaf body of each moving chain "
        "below the palm)"
    )
    return palm, palm_body, tips
