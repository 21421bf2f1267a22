"""Pre-shapes that reach their objects: sigma fitted to the fingertips in the subspace.

The library's pre-shape sigma is the joint-space projection
sigma = S_s^+ (m - m̄) of the 9-motor fit m of the mapped human grasp; in the
3-synergy image the fingertips can move far from where the 9-motor fit put
them (tripod_r15mm: the middle tip 37.7 mm). Here sigma is instead fitted in
the subspace to the employed fingertips' positions of the 9-motor fit:

    sigma* = argmin_sigma  sum_f w_f |x_f(clip(S_s sigma + m̄)) - x_f(m)|^2
                           + w_rest sum_(not employed) |...|^2

(a weighted nonlinear least-squares, scipy's trust-region reflective, from
the projection as start). x_d is then the five fingertips at sigma*.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.optimize

from drake_synergy.hands import models
from drake_synergy.hands.dh_chains import TIP_RADII
from drake_synergy.s5fh.object_geometry import object_closest_points
from drake_synergy.s5fh.synergy_clik import S5fhKinematics

# Weight of an employed fingertip's residual, of the thumb's, and of a
# fingertip not employed in the grasp (kept loosely where the 9-motor fit
# put it, so that it stays out of the object's way).
EMPLOYED_WEIGHT = 1.0
THUMB_WEIGHT = 1.0
REST_WEIGHT = 0.1


def fit_preshape_sigma(entry, S_s, m_bar, kinematics=None, weights=None):
    """(sigma*, x_d (15,), per-finger residual (5,) m) of a library entry."""
    kinematics = kinematics or S5fhKinematics()
    spec = kinematics.spec
    S_s = np.asarray(S_s, dtype=float)
    kinematics.set_motors(np.asarray(entry.motor_vector, dtype=float))
    target = kinematics.tips().copy()
    if weights is None:
        weights = np.array(
            [
                (THUMB_WEIGHT if f == "thumb" else EMPLOYED_WEIGHT)
                if f in entry.fingers
                else REST_WEIGHT
                for f in spec.fingers
            ]
        )
    lower, upper = kinematics.lower, kinematics.upper

    def tips(sigma):
        kinematics.set_motors(np.clip(S_s @ sigma + m_bar, lower, upper))
        return kinematics.tips().copy()

    def residuals(sigma):
        return (weights[:, None] * (tips(sigma) - target)).ravel()

    start = np.asarray(entry.sigma, dtype=float)
    sigma = scipy.optimize.least_squares(residuals, start, xtol=1e-12, diff_step=1e-6).x
    x = tips(sigma)
    return sigma, x.ravel(), np.linalg.norm(x - target, axis=1)


def fitted_entry(entry, S_s, m_bar, kinematics=None):
    """The library entry with sigma and x_d replaced by the subspace fit."""
    sigma, x_d, _ = fit_preshape_sigma(entry, S_s, m_bar, kinematics)
    return dataclasses.replace(entry, sigma=sigma, x_d=x_d)


def employed_tip_gaps(entry, obj_model) -> dict[str, float]:
    """Signed distance (m) of each employed fingertip sphere of x_d to the
    object model's surface ({finger: gap}; < 0: inside)."""
    spec = models.hand_spec("schunk_s5fh")
    tips = np.asarray(entry.x_d).reshape(-1, 3)
    _, _, d = object_closest_points(obj_model, tips)
    return {
        f: float(d[spec.finger_index(f)] - TIP_RADII["schunk_s5fh"])
        for f in entry.fingers
    }
