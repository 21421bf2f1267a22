"""The shipped scenarios' names and one-line descriptions, read from their
YAML files alone (no pydrake, no yaml_load_typed), so that ``drake-synergy
list`` answers at once. The experiments' own ``scenario_descriptions()``
say the same (tests/test_cli_startup.py holds them to it)."""

from __future__ import annotations

import yaml

from drake_synergy.experiments import scenario_files
from drake_synergy.hands import packages

# The S5FH grasps of Table II have their own schema
# (experiments.ficuciello.scenarios); every other shipped *.scenarios.yaml
# holds Salvietti et al.'s Scenario.
S5FH_FILE = "s5fh.scenarios.yaml"
# experiments.ficuciello.scenarios.LAWS, which imports pydrake.
S5FH_LAWS = ("centroid", "centroid_quality")


def salvietti_descriptions() -> dict[str, str]:
    """{name: the first sentence of the comment above it} of the shipped
    Scenario files, in file order."""
    folder = packages.data_folder("diagrams")
    paths = sorted(p for p in folder.glob("*.scenarios.yaml") if p.name != S5FH_FILE)
    found, names = {}, []
    for path in paths:
        found.update(scenario_files.descriptions(path))
        names += scenario_files.top_level_keys(path)
    return {name: found.get(name, "") for name in names}


def s5fh_descriptions() -> dict[str, str]:
    """{name: grasp type, object, scale and laws} of the shipped Table II
    grasps; loads them with their schema (pydrake) only when the file
    leaves one of those to the defaults."""
    path = packages.data_folder("diagrams") / S5FH_FILE
    data = yaml.safe_load(path.read_text()) or {}
    found = {}
    for name in scenario_files.top_level_keys(path):
        if name.startswith("_"):
            continue
        entry = data.get(name) or {}
        obj = entry.get("object") or {}
        fields = (entry.get("grasp_type"), obj.get("name"), obj.get("scale"))
        if None in fields:
            from drake_synergy.experiments.ficuciello import scenarios

            return scenarios.scenario_descriptions()
        grasp_type, object_name, scale = fields
        found[name] = (
            f"Table II: {grasp_type.replace('_', ' ')} grasp of the "
            f"{object_name.replace('_', ' ')} (scale {float(scale):g}), laws "
            f"{' and '.join(S5FH_LAWS)}"
        )
    return found
