"""Writing the hand description as YAML with comments: the steps, guesses and
approximations of the import at the top (so that whoever edits the file sees
why each value is what it is), and a comment on each field.

Written by hand rather than by yaml.dump because PyYAML drops comments;
strings are JSON-quoted (valid YAML) so names with colons stay intact."""

from __future__ import annotations

import json
import textwrap

FIELD_COMMENTS = {
    "name": "the hand's name",
    "model": "the converted model, relative to this file",
    "packages": "package.xml files (relative to this file) for package:// URLs",
    "palm": "the body or frame welded to the world",
    "palm_normal": "palm frame: unit axis out of the palm's inner face",
    "finger_direction": "palm frame: unit axis from the palm along the fingers",
    "fingers": "in order, thumb first",
    "joints": "every moving (1-dof) joint of the hand, in the order of q",
    "actuated": "the joints with an actuator in the converted model",
    "couplings": "q_follower = multiplier * q_leader + offset (not chain-resolved)",
    "flexion_joints": "joints whose axis is within 45 deg of the palm's lateral axis",
    "default_positions": "independent joints (rad or m): the initial posture",
    "open_positions": "independent joints (rad or m): the open hand",
    "self_collisions": "false: the diagrams filter contacts between the hand's own "
    "links (an imported model's collision hulls often overlap)",
}


def _q(text: str) -> str:
    return json.dumps(text)


def _num(value: float) -> str:
    text = f"{float(value):.12g}"
    text = "0" if text == "-0" else text  # no negative zero
    return text if any(c in text for c in ".e") else text + ".0"


def _vec(values) -> str:
    return "[" + ", ".join(_num(v) for v in values) + "]"


def _comment_block(title: str, lines: list[str]) -> list[str]:
    out = [f"# {title}:"] if lines else []
    for line in lines:
        wrapped = textwrap.wrap(line, 84, subsequent_indent="    ")
        out.append("#  - " + wrapped[0])
        out.extend("#  " + w for w in wrapped[1:])
    return out


def render(description: dict, header: list[str], sections: dict[str, list[str]]):
    """The YAML text: ``header`` lines and ``sections`` (title -> lines) as
    comments, then the fields of ``description``."""
    lines = ["# " + h if h else "#" for h in header]
    for title, items in sections.items():
        if items:
            lines.append("#")
            lines.extend(_comment_block(title, items))
    lines.append("")
    d = description

    def field(key: str, value: str) -> None:
        lines.append(f"{key}: {value}  # {FIELD_COMMENTS[key]}")

    field("name", _q(d["name"]))
    field("model", _q(d["model"]))
    field("packages", "[" + ", ".join(_q(p) for p in d["packages"]) + "]")
    field("palm", _q(d["palm"]))
    field("palm_normal", _vec(d["palm_normal"]))
    field("finger_direction", _vec(d["finger_direction"]))
    lines.append(f"fingers:  # {FIELD_COMMENTS['fingers']}")
    for finger in d["fingers"]:
        lines.append(f"  - name: {_q(finger['name'])}")
        lines.append(
            f"    tip_body: {_q(finger['tip_body'])}  # the body carrying the tip"
        )
        lines.append(
            f"    tip_offset: {_vec(finger['tip_offset'])}  # in tip_body's frame "
            f"(m); {finger['tip_rule']}"
        )
        lines.append(
            f"    contact_radius: {_num(finger['contact_radius'])}  # m; "
            f"{finger['radius_rule']}"
        )
    for key in ("joints", "actuated"):
        lines.append(f"{key}:  # {FIELD_COMMENTS[key]}")
        lines.extend(f"  - {_q(j)}" for j in d[key])
    if d["couplings"]:
        lines.append(f"couplings:  # {FIELD_COMMENTS['couplings']}")
        for c in d["couplings"]:
            lines.append(
                f"  - {{follower: {_q(c['follower'])}, leader: {_q(c['leader'])}, "
                f"multiplier: {_num(c['multiplier'])}, offset: {_num(c['offset'])}}}"
                f"  # {c['source']}"
            )
    else:
        field("couplings", "[]")
    if d["flexion_joints"]:
        lines.append(f"flexion_joints:  # {FIELD_COMMENTS['flexion_joints']}")
        lines.extend(f"  - {_q(j)}" for j in d["flexion_joints"])
    else:
        field("flexion_joints", "[]")
    for key in ("default_positions", "open_positions"):
        if not d[key]:
            field(key, "{}")
            continue
        lines.append(f"{key}:  # {FIELD_COMMENTS[key]}")
        for joint, value in d[key].items():
            lines.append(f"  {_q(joint)}: {_num(value)}")
    field("self_collisions", "false")
    return "\n".join(lines) + "\n"
