"""An external force that pulls fingertips off the grasped object: a finger
that is still controlled but loses its contact (Salvietti et al. §I, §IV)."""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import BasicVector, LeafSystem


@dataclasses.dataclass(frozen=True)
class Pull:
    """One pull: ``force`` (N) on the tip point ``p_BT`` of body ``tip_body``
    (a BodyIndex), directed from the object's centre to that point, for
    ``start`` <= t < ``end``."""

    tip_body: object
    p_BT: np.ndarray
    force: float
    start: float
    end: float


class FingertipPull(LeafSystem):
    """Adds pulls on fingertips to a list of applied spatial forces.

    .. pydrake_system::

        name: FingertipPull
        input_ports:
        - body_poses
        - spatial_forces_in
        output_ports:
        - spatial_forces
        - applied_forces

    Each pull's force has magnitude ``force`` and points from the object
    body's origin (its centre) to the fingertip point, recomputed from
    ``body_poses`` (plant.get_body_poses_output_port()) whenever it is
    evaluated, so it keeps pulling straight off the object while the tip
    moves. ``spatial_forces`` is ``spatial_forces_in`` (e.g. ObjectSupport's)
    with the pulls appended: connect it to the plant's applied spatial force
    input. ``applied_forces`` is each pull's force in world (3 per pull,
    zero outside its window), for an energy balance (its work is
    F · Δp_tip).

    Args:
        object_body: the object's BodyIndex.
        pulls: the Pulls.
    """

    def __init__(self, *, object_body, pulls):
        super().__init__()
        self._object = object_body
        self._pulls = list(pulls)
        for pull in self._pulls:
            if not (np.isfinite(pull.force) and pull.force >= 0):
                raise ValueError(f"a pull's force must be >= 0 (N), got {pull.force}")
            if not pull.end >= pull.start:
                raise ValueError(
                    f"a pull's end must be >= its start, got [{pull.start}, {pull.end})"
                )
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        self._forces_in = self.DeclareAbstractInputPort(
            "spatial_forces_in", AbstractValue.Make([ExternallyAppliedSpatialForce()])
        )
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_spatial_forces,
        )
        self.DeclareVectorOutputPort(
            "applied_forces", BasicVector(3 * len(self._pulls)), self._calc_applied
        )

    def forces_W(self, context) -> np.ndarray:
        """(n_pulls, 3): each pull's force in world now."""
        t = context.get_time()
        out = np.zeros((len(self._pulls), 3))
        if not any(p.start <= t < p.end for p in self._pulls):
            return out
        poses = self._poses.Eval(context)
        p_WO = poses[int(self._object)].translation()
        for k, pull in enumerate(self._pulls):
            if pull.start <= t < pull.end:
                p_WT = poses[int(pull.tip_body)].multiply(pull.p_BT)
                away = p_WT - p_WO
                out[k] = pull.force * away / max(np.linalg.norm(away), 1e-9)
        return out

    def _calc_spatial_forces(self, context, output):
        forces = list(self._forces_in.Eval(context))
        for pull, f_W in zip(self._pulls, self.forces_W(context), strict=True):
            if not f_W.any():
                continue
            applied = ExternallyAppliedSpatialForce()
            applied.body_index = pull.tip_body
            applied.p_BoBq_B = pull.p_BT
            applied.F_Bq_W = SpatialForce(np.zeros(3), f_W)
            forces.append(applied)
        output.set_value(forces)

    def _calc_applied(self, context, output):
        output.SetFromVector(self.forces_W(context).ravel())
