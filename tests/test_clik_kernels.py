"""The S5FH CLIK's kernels against plain-numpy references: the calculator
against its MultibodyPlant, one whole tick against the update's rules."""

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from drake_synergy.hands import models
from drake_synergy.s5fh import clik_kernels, synergy_clik


def test_s5fh_kinematics_is_the_plants():
    kinematics = synergy_clik.S5fhKinematics(models.hand_spec("schunk_s5fh"))
    plant = MultibodyPlant(0.0)
    models.add_hand(plant, "schunk_s5fh")
    plant.Finalize()
    context = plant.CreateDefaultContext()
    world = plant.world_frame()
    rng = np.random.default_rng(1)
    for _ in range(3):
        m = rng.uniform(kinematics.lower, kinematics.upper)
        kinematics.set_motors(m)
        q = kinematics.S_m @ m
        for name, value in zip(kinematics.spec.joint_names, q, strict=True):
            plant.GetJointByName(name).set_angle(context, value)
        columns = [
            plant.GetJointByName(n).velocity_start()
            for n in kinematics.spec.joint_names
        ]
        for f, name in enumerate(kinematics.spec.tip_frames):
            frame = plant.GetFrameByName(name)
            np.testing.assert_allclose(
                kinematics.tips()[f], frame.CalcPoseInWorld(context).translation(),
                atol=1e-12,
            )  # fmt: skip
            J = plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kV, frame, np.zeros(3), world, world
            )[:, columns]
            rows = slice(3 * f, 3 * f + 3)
            np.testing.assert_allclose(kinematics.joint_jacobian()[rows], J, atol=1e-12)
            np.testing.assert_allclose(
                kinematics.motor_jacobian()[rows], J @ kinematics.S_m, atol=1e-12
            )


def _reference_tick(x, J_hm, S_s, m_bar, lower, upper, sigma, frozen, c, c_d,
                    x_d, mask, alpha_c, alpha_q, gradient, k, T, m_d_previous,
                    use_quality):  # fmt: skip
    """The freeze-aware, saturation-excluding update in numpy."""
    m_sigma = S_s @ sigma + m_bar
    follows = (frozen < 0.5) & (m_sigma >= lower) & (m_sigma <= upper)
    J_hms = J_hm @ (follows[:, None] * S_s)
    dx_q = np.zeros_like(x)
    if use_quality:
        dx_q = synergy_clik.quality_correction(J_hms, gradient, alpha_q)
    tips = x.reshape(-1, 3)
    dx_c = synergy_clik.centroid_correction(tips, mask > 0.5, alpha_c)
    x_r = x_d + dx_c + dx_q
    rate = k * (x_r - x) @ J_hms
    motion = S_s @ rate
    outwards = follows & (
        ((m_sigma <= lower) & (motion < 0)) | ((m_sigma >= upper) & (motion > 0))
    )
    if outwards.any():
        J_hms = J_hm @ ((follows & ~outwards)[:, None] * S_s)
        rate = k * (x_r - x) @ J_hms
    sigma_new = sigma + T * rate
    frozen_new = (frozen > 0.5) | (np.abs(c) > c_d)
    m_free = S_s @ sigma_new + m_bar
    if (frozen_new | (m_free < lower) | (m_free > upper)).all():
        sigma_new, m_free = sigma, S_s @ sigma + m_bar
    m_d = np.where(frozen_new, m_d_previous, np.clip(m_free, lower, upper))
    return sigma_new, m_d, frozen_new.astype(float), x_r, dx_q


def test_clik_tick_kernel_is_the_reference():
    spec = models.hand_spec("schunk_s5fh")
    kinematics = synergy_clik.S5fhKinematics(spec)
    lower, upper = kinematics.lower, kinematics.upper
    rng = np.random.default_rng(5)
    S_s = np.linalg.qr(rng.normal(size=(9, 3)))[0]
    m_bar = 0.5 * (lower + upper)
    for trial in range(20):
        m = rng.uniform(lower, upper)
        kinematics.set_motors(m)
        x = kinematics.tips().reshape(-1).copy()
        J_hm = kinematics.motor_jacobian()
        sigma = rng.normal(scale=1.0 if trial % 2 else 0.1, size=3)
        frozen = (rng.uniform(size=9) < 0.3).astype(float)
        c = rng.normal(size=9)
        c_d = np.full(9, 1.0)
        x_d = x + rng.normal(scale=0.01, size=15)
        mask = (rng.uniform(size=5) < 0.7).astype(float)
        gradient = rng.normal(size=3)
        m_d_previous = rng.uniform(lower, upper)
        use_quality = bool(trial % 3)
        arguments = (x, J_hm, S_s, m_bar, lower, upper, sigma)
        more = (c, c_d, x_d, mask, 0.004, 0.005, gradient, 2000.0, 1e-3, m_d_previous)
        expected = _reference_tick(
            *arguments, frozen, *more, use_quality
        )  # fmt: skip
        outputs = (np.empty(3), np.empty(9), np.empty(15), np.zeros(15))
        frozen_out = frozen.copy()
        clik_kernels.clik_tick_kernel(
            *arguments, frozen_out, *more, use_quality, True, True, *outputs
        )
        for got, want in zip(
            (outputs[0], outputs[1], frozen_out, outputs[2], outputs[3]),
            expected,
            strict=True,
        ):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
