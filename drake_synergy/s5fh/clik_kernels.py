"""The synergy CLIK's per-tick maths as compiled kernels (Ficuciello et al.
§IV): the centroid correction of eq. (3), the quality correction of
eqs. (7)-(8), the law sigma_dot = J_hms^T K (x_r - x) and one whole tick of
S5fhSynergyClik (freeze-aware J_hms, the law, the freeze and the motor range).

Plain functions on contiguous float64 arrays (jit.kernel); the checked
public entry points are in s5fh.synergy_clik, the system in
systems.s5fh_synergy_clik.
"""

from __future__ import annotations

import math

import numpy as np

from drake_synergy.jit import kernel

# Below this norm (m) a direction of eq. (3) or eq. (8) is undefined and
# the correction is zero.
DIRECTION_EPSILON = 1e-12


@kernel
def centroid_correction_kernel(x, mask, alpha_c, out):
    """Eq. (3): out_f = alpha_c (obj_c - x_f) / |obj_c - x_f| for the fingers
    with mask_f = 1 (obj_c their mean), 0 for the others and where the
    direction is undefined; x and out stacked (3 n_f,)."""
    n = mask.shape[0]
    count = 0.0
    c0, c1, c2 = 0.0, 0.0, 0.0
    for f in range(n):
        count += mask[f]
        c0 += mask[f] * x[3 * f]
        c1 += mask[f] * x[3 * f + 1]
        c2 += mask[f] * x[3 * f + 2]
    for i in range(3 * n):
        out[i] = 0.0
    if count == 0.0:
        return
    c0, c1, c2 = c0 / count, c1 / count, c2 / count
    for f in range(n):
        if mask[f] == 0.0:
            continue
        d0 = c0 - x[3 * f]
        d1 = c1 - x[3 * f + 1]
        d2 = c2 - x[3 * f + 2]
        length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if length > DIRECTION_EPSILON:
            scale = alpha_c * mask[f] / length
            out[3 * f] = d0 * scale
            out[3 * f + 1] = d1 * scale
            out[3 * f + 2] = d2 * scale


@kernel
def quality_correction_kernel(J_hms, grad_sigma_V, alpha_q, out):
    """Eqs. (7)-(8): dx = J_hms ∇_sigma V, out = -|alpha_q| dx / |dx| (zero
    where |dx| is not finite or below DIRECTION_EPSILON); out (n_x,)."""
    total = 0.0
    for r in range(J_hms.shape[0]):
        value = 0.0
        for j in range(J_hms.shape[1]):
            value += J_hms[r, j] * grad_sigma_V[j]
        out[r] = value
        total += value * value
    norm = math.sqrt(total)
    scale = (
        -abs(alpha_q) / norm
        if (math.isfinite(norm) and norm > DIRECTION_EPSILON)
        else 0.0
    )
    for r in range(J_hms.shape[0]):
        out[r] *= scale


@kernel
def sigma_rate_kernel(J_hms, K_gain, x_r, x, out):
    """§IV-B: out = k J_hms^T (x_r - x) (K = k I); out (n_s,)."""
    for j in range(J_hms.shape[1]):
        out[j] = 0.0
    for r in range(J_hms.shape[0]):
        error = K_gain * (x_r[r] - x[r])
        for j in range(J_hms.shape[1]):
            out[j] += J_hms[r, j] * error


@kernel
def _follow_synergies(J_hm, S_s, follows, J_hms):
    """J_hms = J_hm diag(follows) S_s (follows 0/1 per motor)."""
    for r in range(J_hm.shape[0]):
        for j in range(S_s.shape[1]):
            total = 0.0
            for k in range(S_s.shape[0]):
                total += J_hm[r, k] * follows[k] * S_s[k, j]
            J_hms[r, j] = total


@kernel
def clik_tick_kernel(
    x, J_hm, S_s, m_bar, lower, upper, sigma, frozen, currents, c_d,
    x_d, mask, alpha_c, alpha_q, gradient, k, T, m_d_previous,
    use_quality, freeze_aware, exclude_saturated,
    sigma_new, m_d, x_r, dx_q,
):  # fmt: skip
    """One tick of S5fhSynergyClik (see that system for the rules).

    follows = not frozen [and m_sigma = S_s sigma + m̄ inside the range];
    J_hms = J_hm diag(follows) S_s (``freeze_aware``, else J_hm S_s);
    x_r = x_d + dx_c (eq. 3) + dx_q (eqs. 7-8, if ``use_quality``); rate =
    k J_hms^T (x_r - x), recomputed without the motors on a bound that it
    pushes outwards (``exclude_saturated``); sigma_new = sigma + T rate;
    frozen |= |c| > c_d (in place); m_d = clip(S_s sigma_new + m̄) on the
    motors not frozen, m_d_previous on the frozen; sigma held when every
    motor is frozen or outside the range. x (3 n_f,) the tips.
    """
    n_m, n_s = S_s.shape
    n_x = x.shape[0]
    follows = np.ones(n_m)
    m_sigma = np.empty(n_m)
    for i in range(n_m):
        total = m_bar[i]
        for j in range(n_s):
            total += S_s[i, j] * sigma[j]
        m_sigma[i] = total
        if freeze_aware:
            free = frozen[i] < 0.5
            if exclude_saturated:
                free = free and lower[i] <= total <= upper[i]
            follows[i] = 1.0 if free else 0.0
    J_hms = np.empty((n_x, n_s))
    _follow_synergies(J_hm, S_s, follows, J_hms)
    if use_quality:
        quality_correction_kernel(J_hms, gradient, alpha_q, dx_q)
    centroid_correction_kernel(x, mask, alpha_c, x_r)
    for r in range(n_x):
        x_r[r] += x_d[r] + (dx_q[r] if use_quality else 0.0)
    rate = np.empty(n_s)
    sigma_rate_kernel(J_hms, k, x_r, x, rate)
    if freeze_aware and exclude_saturated:
        # A reference on a bound follows sigma only while sigma moves it
        # inwards (the open hand m = 0 lies on every lower bound).
        outwards = False
        for i in range(n_m):
            if follows[i] == 0.0:
                continue
            motion = 0.0
            for j in range(n_s):
                motion += S_s[i, j] * rate[j]
            if (m_sigma[i] <= lower[i] and motion < 0.0) or (
                m_sigma[i] >= upper[i] and motion > 0.0
            ):
                follows[i] = 0.0
                outwards = True
        if outwards:
            _follow_synergies(J_hm, S_s, follows, J_hms)
            sigma_rate_kernel(J_hms, k, x_r, x, rate)
    for j in range(n_s):
        sigma_new[j] = sigma[j] + T * rate[j]
    blocked = True
    for i in range(n_m):
        if abs(currents[i]) > c_d[i]:
            frozen[i] = 1.0
        total = m_bar[i]
        for j in range(n_s):
            total += S_s[i, j] * sigma_new[j]
        m_d[i] = total
        if not (frozen[i] > 0.5 or total < lower[i] or total > upper[i]):
            blocked = False
    if blocked:
        for j in range(n_s):
            sigma_new[j] = sigma[j]
        for i in range(n_m):
            m_d[i] = m_sigma[i]
    for i in range(n_m):
        if frozen[i] > 0.5:
            m_d[i] = m_d_previous[i]
        else:
            m_d[i] = min(max(m_d[i], lower[i]), upper[i])


@kernel
def set_point_step_kernel(m, references, frozen, max_step, out):
    """One tick of the set-point ramp (systems.ReferenceRamp): out = m +
    clip(references - m, -max_step, max_step), and out = m + 0 for a motor
    with frozen > 0.5 (its set point held)."""
    for i in range(m.shape[0]):
        step = references[i] - m[i]
        if step < -max_step[i]:
            step = -max_step[i]
        elif step > max_step[i]:
            step = max_step[i]
        if frozen[i] > 0.5:
            step = 0.0
        out[i] = m[i] + step
