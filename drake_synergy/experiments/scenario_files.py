"""What the experiments' scenario files share: the named scenarios of a file,
their one-line descriptions, a user's own file given as ``FILE.yaml[:NAME]``,
and loading with ``yaml_load_typed`` whose errors name the file (a YAML
syntax error its line and column too) in one line. A duplicate key, an empty
file or a directory is refused before loading, and the checks of a loaded
scenario name where it came from (``set_origin``, ``errors_from``)."""

from __future__ import annotations

import contextlib
import dataclasses
import math
import numbers
import re
from pathlib import Path

import yaml

_SUFFIXES = (".yaml", ".yml")


def top_level_keys(path: Path) -> list[str]:
    """The named scenarios of a file (its top-level keys)."""
    keys = []
    for line in Path(path).read_text().splitlines():
        if line and not line[0].isspace() and not line.startswith("#") and ":" in line:
            keys.append(line.split(":", 1)[0].strip())
    return keys


def _first_sentence(text: str) -> str:
    """Up to the first full stop followed by a capital (so "Fig. 6" and
    "e.g. x" do not end it), or all of ``text``."""
    match = re.search(r"\.\s+(?=[A-Z])", text)
    return text[: match.start() + 1] if match else text


def descriptions(path: Path) -> dict[str, str]:
    """{top-level key: first sentence of the comment block right above it}
    ("" for a key without one)."""
    found, comment = {}, []
    for line in Path(path).read_text().splitlines():
        if line.startswith("#"):
            comment.append(line.lstrip("#").strip())
        elif line and not line[0].isspace() and ":" in line:
            key = line.split(":", 1)[0].strip()
            found[key] = _first_sentence(" ".join(c for c in comment if c))
            comment = []
        elif not line.strip():
            comment = []
    return found


def is_file_reference(argument: str) -> bool:
    """True for ``FILE.yaml`` or ``FILE.yaml:NAME`` (also .yml)."""
    path = argument.rsplit(":", 1)[0] if ":" in argument else argument
    return path.endswith(_SUFFIXES) or argument.endswith(_SUFFIXES)


def split_file_reference(argument: str) -> tuple[Path, str | None]:
    """``FILE.yaml[:NAME]`` as (path, NAME or None); ValueError for a file
    that does not exist or is a directory."""
    path, name = argument, None
    if not argument.endswith(_SUFFIXES) and ":" in argument:
        path, name = argument.rsplit(":", 1)
    path = Path(path)
    check_is_file(path)
    return path, (name or None)


def check_is_file(path: Path) -> None:
    """ValueError unless ``path`` is a file: a directory is named as one
    (with the scenario files in it), anything else as missing."""
    path = Path(path)
    if path.is_dir():
        inside = sorted(p.name for p in path.iterdir() if p.name.endswith(_SUFFIXES))
        hint = f"; the YAML files in it: {', '.join(inside)}" if inside else ""
        raise ValueError(f"scenario file {path} is a directory, not a file{hint}")
    if not path.is_file():
        raise ValueError(f"scenario file {path} does not exist")


def shown(path: Path) -> str:
    """``path`` as errors show it: relative to the working directory when it
    lies under it (a shipped file of a source checkout), else unchanged."""
    path = Path(path)
    try:
        here = Path.cwd()
    except OSError:  # the working directory was removed
        return str(path)
    if path.is_absolute() and path.is_relative_to(here):
        return str(path.relative_to(here))
    return str(path)


def _field_names(schema) -> list[str]:
    """Field names of a dataclass (class or instance) or of a bound Drake
    struct (its ``__fields__``, as used by yaml_load_typed); [] for anything
    else."""
    if dataclasses.is_dataclass(schema):
        return [f.name for f in dataclasses.fields(schema)]
    cls = schema if isinstance(schema, type) else type(schema)
    return [f.name for f in getattr(cls, "__fields__", ())]


def _yaml_error(where: str, error: yaml.MarkedYAMLError) -> ValueError:
    mark = error.problem_mark or error.context_mark
    position = f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""
    problem = error.problem or error.context or "invalid YAML"
    return ValueError(f"{where}{position}: YAML syntax error: {problem}")


def check_text(text: str, where: str) -> None:
    """ValueError, one line naming ``where``, for YAML text that holds
    nothing or repeats a key within one mapping: PyYAML keeps the last
    of two equal keys silently, so a scenario would quietly lose a setting.
    Merge keys (``<<: *anchor``) are YAML's way to override and are not
    counted."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as error:
        raise _yaml_error(where, error) from None
    except yaml.YAMLError as error:
        raise ValueError(f"{where}: YAML error: {error}") from None
    if root is None:
        raise ValueError(
            f"{where} is empty: a scenario file holds named scenarios (NAME: "
            "with the scenario's fields indented below it)"
        )
    duplicate = _first_duplicate_key(root, "", set())
    if duplicate is not None:
        key, first, again = duplicate
        raise ValueError(
            f"{where}:{again}: duplicate key {key} (first at line {first}); "
            "YAML would keep only the last one, remove one of the two"
        )


def _first_duplicate_key(node, where: str, seen: set[int]):
    """(dotted key, first line, repeated line) of the first key given twice in
    one mapping of the node tree below ``where`` (its dotted key), or None.
    ``seen`` holds the nodes walked already: an anchored node is reached
    again through each of its aliases."""
    if id(node) in seen:
        return None
    seen.add(id(node))
    if isinstance(node, yaml.SequenceNode):
        children = [(f"{where}[{k}]", item) for k, item in enumerate(node.value)]
    elif isinstance(node, yaml.MappingNode):
        lines: dict[str, int] = {}
        children = []
        for key_node, value_node in node.value:
            key = str(key_node.value) if isinstance(key_node, yaml.ScalarNode) else "?"
            dotted = f"{where}.{key}" if where else key
            line = key_node.start_mark.line + 1
            if key in lines and key != "<<":
                return dotted, lines[key], line
            lines[key] = line
            children.append((dotted, value_node))
    else:
        return None
    for dotted, child in children:
        found = _first_duplicate_key(child, dotted, seen)
        if found:
            return found
    return None


def load_typed(
    schema,
    *,
    name: str | None,
    filename: Path | None = None,
    text: str | None = None,
):
    """``yaml_load_typed(schema, filename or data, child_name=name)`` over
    the schema's defaults; every error is one ValueError line naming the file
    (or "scenario text"), with the line and column of a YAML syntax error."""
    # pydrake on demand: drake-synergy list reads this module's names and
    # descriptions without it (and answers at once).
    from pydrake.common.yaml import yaml_load_typed

    where = str(filename) if filename is not None else "scenario text"
    if filename is not None:
        text = _read(Path(filename))
    check_text(text, where)
    try:
        return yaml_load_typed(
            schema=schema, child_name=name, defaults=schema(), data=text
        )
    except yaml.MarkedYAMLError as error:
        raise _yaml_error(where, error) from None
    except yaml.YAMLError as error:
        raise ValueError(f"{where}: YAML error: {error}") from None
    except RuntimeError as error:
        message = " ".join(str(error).split())
        raise ValueError(f"{origin(where, name)}: {message}") from None


def _read(path: Path) -> str:
    check_is_file(path)
    try:
        return path.read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"scenario file {path}: cannot read it ({error})") from None


def origin(where: str, name: str | None) -> str:
    """How an error names a scenario: ``FILE: scenario 'NAME'`` (``FILE``
    for a file that is one bare scenario)."""
    return f"{where}: scenario {name!r}" if name else where


# The attribute of a loaded scenario that holds its origin (set_origin).
_ORIGIN = "_scenario_origin"


def set_origin(scenario, where: str, name: str | None) -> None:
    """Records on a loaded scenario where it came from, so that its checks
    (run again after --set and the like) name the file and the scenario."""
    setattr(scenario, _ORIGIN, origin(where, name))


def origin_of(scenario) -> str | None:
    """The origin recorded by set_origin (None for a scenario built in code,
    or one copied with dataclasses.replace)."""
    return getattr(scenario, _ORIGIN, None)


@contextlib.contextmanager
def errors_from(where: str | None):
    """Prefixes the one-line ValueError raised in the block with ``where``
    (a file and scenario: "x.yaml: scenario 'foo': scenario field ..."),
    unless it names it already."""
    try:
        yield
    except ValueError as error:
        message = str(error)
        if where is None or message.startswith(f"{where}:"):
            raise
        raise ValueError(f"{where}: {message}") from None


def non_finite_field(value, field: str = "") -> tuple[str, float] | None:
    """(field path, value) of the first NaN or infinite number in a scenario
    (a dataclass or a Drake schema struct, with the lists, arrays and nested
    structs in it), or None when every number is finite. Drake's SceneGraph
    would otherwise stop the run with a traceback at the first pose."""
    if isinstance(value, numbers.Real):
        return None if math.isfinite(value) else (field, float(value))
    if hasattr(value, "tolist"):  # a numpy array (Drake's vector fields)
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        for k, item in enumerate(value):
            found = non_finite_field(item, f"{field}[{k}]")
            if found:
                return found
        return None
    names = _field_names(value)
    # A Drake variant holder (schema Rotation) keeps its choice in "value",
    # which its YAML does not spell out (rotation: !Rpy {deg: ...}).
    hidden = names == ["value"]
    for name in names:
        path = field if hidden else (f"{field}.{name}" if field else name)
        found = non_finite_field(getattr(value, name), path)
        if found:
            return found
    return None


def resolve_name(path: Path, name: str | None, schema) -> str | None:
    """The scenario of file ``path`` to load: ``name`` if the file has it;
    without a name, the file's only scenario, or None for a file that is one
    bare scenario (its top-level keys are fields of ``schema``). Keys
    starting with "_" hold shared settings (YAML anchors), not scenarios.
    A file that cannot be read, is empty or repeats a key is refused first
    (check_text)."""
    check_text(_read(Path(path)), str(path))
    keys = top_level_keys(path)
    named = [k for k in keys if not k.startswith("_")]
    if keys and not named and name is None:
        raise ValueError(
            f"{path} holds no scenario, only shared settings ({', '.join(keys)}: "
            "keys starting with '_'); add NAME: with a scenario's fields"
        )
    if name is not None:
        if name not in named:
            raise ValueError(
                f"{path} has no scenario {name!r}; its scenarios are: "
                f"{', '.join(named) or '(none)'}"
            )
        return name
    if keys and set(keys) <= set(_field_names(schema)):
        return None
    if len(named) == 1:
        return named[0]
    raise ValueError(
        f"{path} holds {len(named)} scenarios ({', '.join(named) or 'none'}); "
        f"name one as {path}:NAME"
    )


def apply_override(scenario, assignment: str) -> None:
    """Applies ``key.sub=value`` (value in YAML syntax) to ``scenario`` (a
    scenario dataclass of any experiment: the ``--set`` of the commands).

    Raises ValueError for an unknown key (listing the valid ones) or a value
    of the wrong type; call ``validate`` afterwards for the ranges.
    """
    if "=" not in assignment:
        raise ValueError(f"--set takes key=value, got {assignment!r}")
    key, text = assignment.split("=", 1)
    path = key.strip().split(".")
    target = scenario
    for depth, part in enumerate(path):
        valid = _field_names(target)
        if part not in valid:
            where = ".".join(path[:depth]) or "scenario"
            raise ValueError(
                f"unknown key {key!r}: {where} has the fields {', '.join(valid)}"
            )
        if depth < len(path) - 1:
            target = getattr(target, part)
    value = yaml.safe_load(text)
    current = getattr(target, path[-1])
    if isinstance(current, bool) != isinstance(value, bool) or (
        isinstance(current, (int, float))
        and not isinstance(current, bool)
        and not isinstance(value, (int, float))
    ):
        raise ValueError(
            f"--set {key}: expected a value like {current!r}, got {text!r}"
        )
    if isinstance(current, float) and isinstance(value, int):
        value = float(value)
    if isinstance(current, list) and not isinstance(value, list):
        raise ValueError(f"--set {key}: expected a list like {current!r}, got {text!r}")
    if isinstance(current, str) and not isinstance(value, str):
        value = str(value)
    setattr(target, path[-1], value)
