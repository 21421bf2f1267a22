"""What the experiments' scenario files share: the named scenarios of a file,
their one-line descriptions, a user's own file given as ``FILE.yaml[:NAME]``,
and loading with ``yaml_load_typed`` whose errors name the file (a YAML
syntax error its line and column too) in one line."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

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
    that does not exist."""
    path, name = argument, None
    if not argument.endswith(_SUFFIXES) and ":" in argument:
        path, name = argument.rsplit(":", 1)
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"scenario file {path} does not exist")
    return path, (name or None)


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
    where = str(filename) if filename is not None else "scenario text"
    source = {"filename": str(filename)} if filename is not None else {"data": text}
    try:
        return yaml_load_typed(
            schema=schema, child_name=name, defaults=schema(), **source
        )
    except yaml.MarkedYAMLError as error:
        raise _yaml_error(where, error) from None
    except yaml.YAMLError as error:
        raise ValueError(f"{where}: YAML error: {error}") from None
    except RuntimeError as error:
        label = f" scenario {name!r}" if name else ""
        message = " ".join(str(error).split())
        raise ValueError(f"{where}{label}: {message}") from None


def resolve_name(path: Path, name: str | None, schema) -> str | None:
    """The scenario of file ``path`` to load: ``name`` if the file has it;
    without a name, the file's only scenario, or None for a file that is one
    bare scenario (its top-level keys are fields of ``schema``). Keys
    starting with "_" hold shared settings (YAML anchors), not scenarios."""
    try:
        keys = top_level_keys(path)
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"scenario file {path}: cannot read it ({error})") from None
    named = [k for k in keys if not k.startswith("_")]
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
