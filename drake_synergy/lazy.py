"""Modules imported on first use: a command module that needs pydrake or
scipy only in its run can still be imported at once, for its options (so
that --help and a mistyped option answer at once)."""

from __future__ import annotations

import importlib.util
import sys


def lazy_module(name: str):
    """The module ``name``: the imported one, or one that is imported when
    an attribute of it is first read (importlib.util.LazyLoader)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    if spec is None:
        raise ModuleNotFoundError(f"No module named {name!r}", name=name)
    spec.loader = importlib.util.LazyLoader(spec.loader)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    # What an import does too: the package's attribute, so that dotted
    # access (package.module.x) finds it.
    parent, _, child = name.rpartition(".")
    if parent:
        setattr(sys.modules[parent], child, module)
    return module
