"""What the placement of an S5FH grasp needs from its scenario, read once.

``grasp_setup(scenario)`` reads the grasp's fields and asks the object
definitions once for the object's shape and size; every placement function
(``placement``) and the grasp's start (``grasp_plant.grasp_start``) take the
resulting GraspSetup instead of the scenario. Both values are frozen and
hashable: the placement rule caches its poses by them.
"""

import dataclasses

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix

from drake_synergy.experiments.ficuciello.scenarios import (
    S5fhGraspScenario,
    S5fhObject,
)
from drake_synergy.hands.object_definitions import object_def


@dataclasses.dataclass(frozen=True)
class GraspObject:
    """The grasped object as the placement sees it (palm frame, m, deg)."""

    # One of models.OBJECT_NAMES.
    name: str
    # Its shape: "sphere" (size (R,)), "cylinder" (size (R, L), axis the
    # object frame's z) or "box" (the three edges).
    shape: str
    # The object definition's size times scale (m).
    size: tuple
    scale: float
    # Its orientation in the palm frame, roll-pitch-yaw (deg).
    rpy_deg: tuple
    # The placement rule's depth range [low, high] (m).
    depth_range: tuple
    # The scenario's centre in the palm frame; (): the placement rule's.
    position_in_palm: tuple = ()
    # Added to the start position (a perturbed trial).
    position_offset: tuple = (0.0, 0.0, 0.0)

    @property
    def R0(self) -> np.ndarray:
        """R_PO of the scenario's orientation (3, 3)."""
        return RotationMatrix(RollPitchYaw(np.radians(self.rpy_deg))).matrix()

    def unplaced(self) -> "GraspObject":
        """The same object without its start position (what the placement
        rule's pose depends on)."""
        return dataclasses.replace(
            self, position_in_palm=(), position_offset=(0.0, 0.0, 0.0)
        )


@dataclasses.dataclass(frozen=True)
class GraspSetup:
    """The fields of an S5FH grasp scenario that decide where it starts."""

    grasp_type: str
    object: GraspObject
    # A library task to take the pre-shape from ("": by shape and size).
    preshape_task: str = ""
    # "fingertips" (fitted in the subspace) or the library's own.
    preshape_fit: str = "fingertips"
    # "open" (m = 0) or "synergy_home".
    hand_start: str = "open"


def grasp_object(obj: S5fhObject) -> GraspObject:
    """The scenario's object with its definition's shape and scaled size."""
    definition = object_def(obj.name)
    return GraspObject(
        name=obj.name,
        shape=definition.shape,
        size=tuple(float(s) * float(obj.scale) for s in definition.size),
        scale=float(obj.scale),
        rpy_deg=tuple(float(a) for a in obj.rpy_deg),
        depth_range=tuple(float(d) for d in obj.preshape_depth_range),
        position_in_palm=tuple(float(v) for v in obj.position_in_palm),
        position_offset=tuple(float(v) for v in obj.position_offset),
    )


def grasp_setup(scenario: S5fhGraspScenario) -> GraspSetup:
    """The GraspSetup of a scenario."""
    return GraspSetup(
        grasp_type=scenario.grasp_type,
        object=grasp_object(scenario.object),
        preshape_task=scenario.preshape_task,
        preshape_fit=scenario.preshape_fit,
        hand_start=scenario.hand_start,
    )
