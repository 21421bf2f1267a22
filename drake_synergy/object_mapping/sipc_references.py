"""The s-IPC's references at rest: what SphereToSipcReference starts from.

``references_from_tips(tips, preload)`` gives the ``X_WO_desired`` and
``rest_lengths`` that hold a hand where it is (the virtual object frame of
the current fingertips, eqs. (6)-(7), and their distances to its origin),
with every rest length shortened by ``preload`` so that the connecting
springs squeeze the object (Salvietti et al. §IV; 0 leaves them relaxed).
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform

from drake_synergy.object_mapping.sipc_frame import virtual_object_frame


def references_from_tips(
    tips: np.ndarray, preload: float = 0.0
) -> tuple[RigidTransform, np.ndarray]:
    """(X_WO_desired, rest_lengths) for fingertips ``tips`` (n, 3), n >= 3.

    X_WO_desired is the virtual object frame H_ho of the tips (its origin
    their centroid); rest_lengths are the tip-to-centroid distances l_off
    minus ``preload`` (m, >= 0), clipped at 0.
    """
    tips = np.asarray(tips, dtype=float)
    if tips.ndim != 2 or tips.shape[1] != 3 or tips.shape[0] < 3:
        raise ValueError(f"tips must have shape (n >= 3, 3), got {tips.shape}")
    if not (np.isfinite(preload) and preload >= 0):
        raise ValueError(f"preload must be finite and >= 0 (m), got {preload}")
    X_WO, _ = virtual_object_frame(tips)
    l_off = np.linalg.norm(tips - X_WO.translation(), axis=1)
    return X_WO, np.maximum(l_off - preload, 0.0)
