"""Fingertip kinematics and joint coupling of a hand instance in a plant."""

from __future__ import annotations

import functools

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable, ModelInstanceIndex
from pydrake.systems.framework import Context

from drake_synergy.hands.models import HandSpec


def tip_frames(
    plant: MultibodyPlant, spec: HandSpec, instance: ModelInstanceIndex
) -> list[Frame]:
    """The fingertip frames of ``spec`` in ``instance`` (a clear error when
    the model has no such frame)."""
    frames = []
    for name in spec.tip_frames:
        if not plant.HasFrameNamed(name, instance):
            available = sorted(
                plant.get_frame(i).name()
                for i in plant.GetFrameIndices(instance)
                if plant.get_frame(i).name().endswith("_tip")
            )
            raise ValueError(
                f"tip frame {name!r} of {spec.name} is not in the model instance "
                f"{plant.GetModelInstanceName(instance)!r}; its tip frames are "
                f"{available}"
            )
        frames.append(plant.GetFrameByName(name, instance))
    return frames


def fingertip_positions(
    plant: MultibodyPlant,
    context: Context,
    spec: HandSpec,
    instance: ModelInstanceIndex,
    expressed_in: Frame | None = None,
) -> np.ndarray:
    """Positions (n_fingers, 3) of the ``<finger>_tip`` frames, in world or
    in ``expressed_in`` (e.g. the palm frame). For per-step use, keep a
    FingertipKinematics instead (it looks the frames up once)."""
    return FingertipKinematics(plant, spec, instance, expressed_in).positions(context)


def hand_velocity_columns(
    plant: MultibodyPlant, spec: HandSpec, instance: ModelInstanceIndex
) -> np.ndarray:
    """Indices in the plant's v of the hand's joints, in ``spec.joint_names``
    order."""
    return np.array(
        [
            plant.GetJointByName(name, instance).velocity_start()
            for name in spec.joint_names
        ]
    )


def fingertip_jacobian(
    plant: MultibodyPlant,
    context: Context,
    spec: HandSpec,
    instance: ModelInstanceIndex,
    expressed_in: Frame | None = None,
) -> np.ndarray:
    """Stacked translational Jacobian (3 n_fingers x n_joints) of the tips
    w.r.t. the hand's joint velocities (columns in ``spec.joint_names``
    order), expressed in world or ``expressed_in``."""
    return FingertipKinematics(plant, spec, instance, expressed_in).jacobian(context)


class FingertipKinematics:
    """Fingertip positions and Jacobians of one hand, with the frames and
    the hand's velocity columns looked up once (for per-step use)."""

    def __init__(
        self,
        plant: MultibodyPlant,
        spec: HandSpec,
        instance: ModelInstanceIndex,
        expressed_in: Frame | None = None,
    ):
        self._plant = plant
        self._frames = tip_frames(plant, spec, instance)
        self._world = plant.world_frame()
        self._frame_E = expressed_in if expressed_in is not None else self._world
        columns = hand_velocity_columns(plant, spec, instance)
        # None: the hand's joints are all of the plant's, in order.
        same = np.array_equal(columns, np.arange(plant.num_velocities()))
        self._columns = None if same else columns
        self._n_joints = len(columns)
        self._origin = np.zeros(3)

    def positions(self, context: Context) -> np.ndarray:
        """(n_fingers, 3) tip positions."""
        out = np.empty((len(self._frames), 3))
        for i, frame in enumerate(self._frames):
            out[i] = self._plant.CalcPointsPositions(
                context, frame, self._origin, self._frame_E
            )[:, 0]
        return out

    def jacobian(self, context: Context) -> np.ndarray:
        """(3 n_fingers, n_joints) stacked translational Jacobian."""
        out = np.empty((3 * len(self._frames), self._n_joints))
        for i, frame in enumerate(self._frames):
            J = self._plant.CalcJacobianTranslationalVelocity(
                context,
                JacobianWrtVariable.kV,
                frame,
                self._origin,
                self._world,
                self._frame_E,
            )
            out[3 * i : 3 * i + 3] = J if self._columns is None else J[:, self._columns]
        return out


def coupling_matrix(spec: HandSpec) -> np.ndarray:
    """C with q = C q_ind + q_0 (n_joints x n_independent; q_0:
    coupling_offsets), from the hand's couplings (its ``<mimic>`` elements,
    tendons or equalities, which add_hand makes the plant's coupler
    constraints), chains resolved to independent leaders."""
    return _coupling(_resolve(spec))[0].copy()


@functools.lru_cache(maxsize=64)
def _coupling(spec: HandSpec) -> tuple[np.ndarray, np.ndarray]:
    """(C, q_0) of a hand, computed once (a HandSpec hashes by identity);
    read-only."""
    independent = spec.independent_joint_names
    C = np.zeros((len(spec.joint_names), len(independent)))
    for j, name in enumerate(spec.joint_names):
        if name in independent:
            C[j, independent.index(name)] = 1.0
    q0 = np.zeros(len(spec.joint_names))
    for mimic in spec.mimics:
        row = spec.joint_names.index(mimic.follower)
        C[row, independent.index(mimic.leader)] = mimic.multiplier
        q0[row] = mimic.offset
    C.setflags(write=False)
    q0.setflags(write=False)
    return C, q0


def coupling_offsets(spec: HandSpec) -> np.ndarray:
    """q_0 of q = C q_ind + q_0 (n_joints,): each follower's offset (a chain's
    composed), 0 for the independent joints."""
    return _coupling(_resolve(spec))[1].copy()


def all_positions(spec: HandSpec, q_independent) -> np.ndarray:
    """Every joint's position (``spec.joint_names`` order) from the
    independent joints', the followers by their couplings."""
    C, q0 = _coupling(_resolve(spec))
    return C @ np.asarray(q_independent, dtype=float) + q0


def _resolve(hand) -> HandSpec:
    from drake_synergy.hands import models

    return models.resolve_hand(hand)


def set_hand_positions(
    plant: MultibodyPlant,
    context: Context,
    spec: HandSpec,
    instance: ModelInstanceIndex,
    q_independent: np.ndarray,
) -> np.ndarray:
    """Sets every joint of the hand from its independent joints (q = C q_ind),
    so that coupled joints start consistent; returns the full q."""
    spec = _resolve(spec)
    q_ind = np.asarray(q_independent, dtype=float)
    n_ind = len(spec.independent_joint_names)
    if q_ind.shape != (n_ind,):
        raise ValueError(
            f"q_independent must have shape ({n_ind},) for {spec.name}, "
            f"got {q_ind.shape}"
        )
    q = all_positions(spec, q_ind)
    for name, value in zip(spec.joint_names, q, strict=True):
        plant.GetJointByName(name, instance).set_angle(context, value)
    return q


def set_default_hand_positions(
    plant: MultibodyPlant,
    spec: HandSpec,
    instance: ModelInstanceIndex,
    q_independent: np.ndarray,
) -> None:
    """Like set_hand_positions, for the plant's default context."""
    spec = _resolve(spec)
    q = all_positions(spec, q_independent)
    for name, value in zip(spec.joint_names, q, strict=True):
        plant.GetJointByName(name, instance).set_default_angle(value)


def fingertip_positions_at(
    spec: HandSpec, q, X_WP: RigidTransform | None = None
) -> np.ndarray:
    """Fingertip positions (n_fingers, 3) in world of the hand ``spec`` (a
    shipped name, a HandSpec or a hand description file) welded at ``X_WP``
    (identity by default) at joint positions ``q``: every joint
    (``spec.joint_names`` order) or only the independent ones (the
    ``<mimic>`` followers then follow). Builds a private plant of the hand;
    inside a diagram, use FingertipKinematics on the simulation plant."""
    from drake_synergy.hands import models

    spec = _resolve(spec)
    q = np.asarray(q, dtype=float)
    n_ind = len(spec.independent_joint_names)
    if q.shape == (n_ind,) and n_ind != len(spec.joint_names):
        q = all_positions(spec, q)
    if q.shape != (len(spec.joint_names),):
        raise ValueError(
            f"q must have {len(spec.joint_names)} values (every joint of "
            f"{spec.name}) or {n_ind} (its independent joints), got {q.shape}"
        )
    plant = MultibodyPlant(0.0)
    instance = models.add_hand(plant, spec, X_WP)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    for name, value in zip(spec.joint_names, q, strict=True):
        plant.GetJointByName(name, instance).set_angle(context, value)
    return fingertip_positions(plant, context, spec, instance)
