"""The package's architecture: layers with imports one way, no import cycle,
each paper's code independent of the other's, every system re-exported."""

import ast
import importlib
import inspect
from pathlib import Path

from pydrake.systems.framework import Diagram, LeafSystem

import drake_synergy
import drake_synergy.systems

PACKAGE = Path(drake_synergy.__file__).parent
# Maths (plain functions) → systems → experiments → apps and benchmarks.
LAYERS = {
    "hands": 1,
    "synergies": 1,
    "grasp": 1,
    "object_mapping": 1,
    "s5fh": 1,
    "systems": 2,
    "experiments": 3,
    "apps": 4,
    "benchmarks": 4,
}
# Each paper's wing must be readable without the other's.
PAPERS = (
    ("drake_synergy.object_mapping", "drake_synergy.s5fh"),
    ("drake_synergy.experiments.salvietti", "drake_synergy.experiments.ficuciello"),
)


def _modules() -> dict[str, Path]:
    """Every module of the installed package, by dotted name."""
    modules = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(("drake_synergy",) + parts)] = path
    return modules


def _imports(path: Path, name: str, modules) -> set[str]:
    """The package modules that a module imports, anywhere in its body."""
    found = set()
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: 1 - node.level or None] + [base])
            targets = [base] + [f"{base}.{alias.name}" for alias in node.names]
        else:
            continue
        found |= {t for t in targets if t in modules and t != name}
    return found


def _layer(name: str) -> int:
    parts = name.split(".")
    return LAYERS.get(parts[1], 0) if len(parts) > 1 else 0


def test_imports_go_one_way_and_papers_stay_apart():
    modules = _modules()
    wrong = []
    for name, path in modules.items():
        for target in _imports(path, name, modules):
            if name == "drake_synergy.systems" and target.startswith(name):
                continue  # the package re-exports its own systems
            if _layer(target) > _layer(name):
                wrong.append(f"{name} imports {target} (a layer above)")
            for a, b in PAPERS:
                for mine, theirs in ((a, b), (b, a)):
                    if name.startswith(mine) and target.startswith(theirs):
                        wrong.append(f"{name} imports the other paper's {target}")
    assert not wrong, "\n".join(wrong)


def test_no_import_cycle():
    modules = _modules()
    graph = {name: _imports(path, name, modules) for name, path in modules.items()}
    # A package __init__ that re-exports its children is not a cycle with them.
    for name in graph:
        graph[name] = {t for t in graph[name] if not name.startswith(t + ".")}
    state, cycles = {}, []

    def visit(node, stack):
        state[node] = "open"
        for target in sorted(graph[node]):
            if state.get(target) == "open":
                cycles.append(stack[stack.index(target) :] + [target])
            elif target not in state:
                visit(target, stack + [target])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles)


def test_every_module_imports():
    for name in _modules():
        importlib.import_module(name)


def test_systems_package_re_exports_every_system():
    from drake_synergy.systems import (  # noqa: F401  (the documented import)
        S5fhSynergyClik,
        SipcController,
        VirtualSphereMapper,
    )

    defined = set()
    for name in _modules():
        if name.startswith("drake_synergy.systems."):
            module = importlib.import_module(name)
            for attr, value in vars(module).items():
                if (
                    inspect.isclass(value)
                    and value.__module__ == name
                    and issubclass(value, (LeafSystem, Diagram))
                    and not attr.startswith("_")
                ):
                    defined.add(attr)
    assert defined, "no systems found"
    missing = defined - set(drake_synergy.systems.__all__)
    assert not missing, f"not re-exported by drake_synergy.systems: {missing}"
    for attr in drake_synergy.systems.__all__:
        assert hasattr(drake_synergy.systems, attr)
