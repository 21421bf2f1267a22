"""The project's ROS-style packages: its models (``urdf/``, package
``drake_synergy``) and scenes (``diagrams/``, package
``drake_synergy_diagrams``), and parsers that know them."""

from __future__ import annotations

import importlib.resources
from pathlib import Path
from typing import TYPE_CHECKING

# pydrake on demand: data_folder serves drake-synergy list, which needs none.
if TYPE_CHECKING:
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

PACKAGE_NAME = "drake_synergy"
# The shipped scenes (diagrams/*.dmd.yaml) are a second package, so that
# package://drake_synergy_diagrams/<scene>.dmd.yaml finds them (the models'
# package, drake_synergy, is the urdf/ folder).
SCENES_PACKAGE_NAME = "drake_synergy_diagrams"


def data_folder(name: str) -> Path:
    """An installed data folder of the package (``urdf`` or ``diagrams``)."""
    installed = Path(str(importlib.resources.files("drake_synergy"))) / name
    if installed.is_dir():
        return installed
    # A source checkout on PYTHONPATH, or an editable install: the top-level
    # folders that the wheel maps into the package.
    return Path(__file__).resolve().parents[2] / name


def _urdf_root() -> Path:
    return data_folder("urdf")


def package_xml() -> str:
    """Path of the shipped ``urdf/package.xml`` (package ``drake_synergy``)."""
    path = _urdf_root() / "package.xml"
    if not path.exists():
        raise FileNotFoundError(f"the installed package lacks {path}")
    return str(path)


def model_path(name: str) -> Path:
    """File path of a shipped hand (URDF) or object (SDF) model."""
    from drake_synergy.hands.hand_spec import HAND_NAMES
    from drake_synergy.hands.object_definitions import OBJECTS

    if name in HAND_NAMES:
        return _urdf_root() / name / f"{name}.urdf"
    if name in OBJECTS:
        return _urdf_root() / "objects" / f"{name}.sdf"
    raise ValueError(
        f"model name must be one of {list(HAND_NAMES + tuple(OBJECTS))}, got {name!r}"
    )


def make_parser(
    plant: MultibodyPlant, package_xmls=(), model_name_prefix: str | None = None
) -> Parser:
    """A Parser whose package map knows ``drake_synergy`` (the models),
    ``drake_synergy_diagrams`` (the scenes) and the packages of
    ``package_xmls`` (a hand description's)."""
    from pydrake.multibody.parsing import Parser

    parser = (
        Parser(plant)
        if model_name_prefix is None
        else Parser(plant=plant, model_name_prefix=model_name_prefix)
    )
    package_map = parser.package_map()
    for xml in package_xmls:
        package_map.AddPackageXml(str(xml))
    if not package_map.Contains(PACKAGE_NAME):
        package_map.AddPackageXml(package_xml())
    if not package_map.Contains(SCENES_PACKAGE_NAME):
        package_map.Add(SCENES_PACKAGE_NAME, str(data_folder("diagrams")))
    return parser
