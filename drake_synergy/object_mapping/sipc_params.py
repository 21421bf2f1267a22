"""The s-IPC gains (SipcParams), loadable with yaml_load_typed."""

import dataclasses
import math

import numpy as np


@dataclasses.dataclass
class SipcParams:
    """Gains of the s-IPC, loadable with pydrake.common.yaml.yaml_load_typed.

    For example, in a scenario file::

        K_t: [1000, 1000, 1000]
        K_r: [0.05, 0.05, 0.05]
        K_hc: [250, 300, 300, 300]
        xi: 0.7
    """

    # Diagonal of the translational object stiffness K_t in the desired
    # object frame, 3 entries, N/m.
    # The default is stiff relative to K_hc: the virtual object is the tip
    # centroid, so when a finger loses contact its tip drags the centroid;
    # the other fingers keep the object still when K_t is about
    # (1 + (n-1)^2)/(n-1) K_hc (3.3 K_hc for 4 fingers).
    K_t: list[float] = dataclasses.field(default_factory=lambda: [1000.0] * 3)

    # Diagonal of the rotational object stiffness K_r in the desired object
    # frame, 3 entries, N·m/rad (per radian of small rotations).
    # Soft by default: a finger that loses contact rotates the frame of
    # eq. (7), and a stiff K_r then twists the object out of the grasp.
    K_r: list[float] = dataclasses.field(default_factory=lambda: [0.05] * 3)

    # Connecting stiffness K_hc,i per finger in the hand's order, N/m; a
    # single entry is used for every finger (the default, so it fits any
    # hand), otherwise one entry per finger.
    K_hc: list[float] = dataclasses.field(default_factory=lambda: [300.0])

    # Damping ratio of every task mode (double diagonalisation), > 0.
    xi: float = 0.7

    # Extra diagonal joint damping added to D, N·m·s/rad, >= 0.
    joint_damping: float = 0.01

    # How often the damping matrix D is recomputed, s; 0 = every step.
    damping_period: float = 0.005

    def validate(self, n_fingers):
        """Raises ValueError naming the first invalid field.

        Args:
            n_fingers: Number of fingers of the hand (>= 3).
        """
        if n_fingers < 3:
            raise ValueError(f"n_fingers must be >= 3, got {n_fingers}")
        for name in ("K_t", "K_r"):
            values = getattr(self, name)
            if len(values) != 3:
                raise ValueError(f"{name} must have 3 entries, got {len(values)}")
            _check_positive(name, values)
        if len(self.K_hc) not in (1, n_fingers):
            raise ValueError(
                f"K_hc must have 1 or {n_fingers} entries (one per finger), "
                f"got {len(self.K_hc)}"
            )
        _check_positive("K_hc", self.K_hc)
        if not (math.isfinite(self.xi) and self.xi > 0.0):
            raise ValueError(f"xi must be finite and > 0, got {self.xi}")
        if not (math.isfinite(self.joint_damping) and self.joint_damping >= 0.0):
            raise ValueError(
                f"joint_damping must be finite and >= 0, got {self.joint_damping}"
            )
        if not (math.isfinite(self.damping_period) and self.damping_period >= 0.0):
            raise ValueError(
                f"damping_period must be finite and >= 0 s, got {self.damping_period}"
            )

    def K_t_matrix(self):
        """K_t as a (3, 3) diagonal matrix, N/m."""
        return np.diag(np.asarray(self.K_t, dtype=float))

    def K_r_matrix(self):
        """K_r as a (3, 3) diagonal matrix, N·m/rad."""
        return np.diag(np.asarray(self.K_r, dtype=float))

    def K_hc_vector(self, n_fingers):
        """K_hc as an (n_fingers,) array, broadcasting a single entry, N/m."""
        K_hc = np.asarray(self.K_hc, dtype=float)
        if K_hc.shape not in ((1,), (n_fingers,)):
            raise ValueError(
                f"K_hc must have 1 or {n_fingers} entries, got {K_hc.shape[0]}"
            )
        return np.broadcast_to(K_hc, (n_fingers,)).copy()


def _check_positive(name, values):
    for value in values:
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(
                f"{name} entries must be finite and > 0, got {list(values)}"
            )
