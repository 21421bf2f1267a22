"""Synergy CLIK of the SCHUNK S5FH with the centroid and force-closure
corrections and the current-threshold freeze ("Synergy-based Control of
Underactuated Anthropomorphic Hands", Ficuciello et al., §IV)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_synergy.hands import models
from drake_synergy.jit import readonly
from drake_synergy.s5fh import (
    clik_kernels,
    grasp_quality,
    motor_model,
    object_quality,
    pad_quality,
    synergy_clik,
)
from drake_synergy.s5fh.object_geometry import ObjectModel
from drake_synergy.systems.finite_guard import check_finite
from drake_synergy.systems.s5fh_clik_config import S5fhClikConfig
from drake_synergy.systems.s5fh_quality_refresh import QualityRefreshes
from drake_synergy.systems.system_config import validated_copy


class S5fhSynergyClik(QualityRefreshes, LeafSystem):
    """Closed-loop inverse kinematics in the synergy subspace, discrete time.

    .. pydrake_system::

        name: S5fhSynergyClik
        input_ports:
        - motor_positions
        - motor_currents
        - motor_set_points (with set_point_feedback)
        output_ports:
        - motor_references
        - sigma
        - fingertip_reference
        - quality
        - frozen
        - force_synergies

    Every ``period`` T the update (§IV):

    * x = the fingertips (15, palm frame) at the measured motors, q = S_m m
      (the closed-form S5fhKinematics), J_hms = J_h S_m diag(f) S_s with f the
      motors that follow sigma (``freeze_aware``; all of them otherwise):
      not frozen, and (``exclude_saturated``) with a synergy reference
      S_s sigma + m̄ inside the motor range, or on a bound while sigma
      moves it inwards;
    * x_r = x_d + dx_c + dx_q: dx_c the centroid correction of eq. (3) on
      the employed fingers, dx_q = -|alpha_q| J_hms ∇V / |J_hms ∇V| of
      eqs. (7)-(8) (a descent direction of V; alpha_q = 0 disables it);
    * sigma <- sigma + T J_hms^T k (x_r - x), and m_d = S_s sigma + m̄
      clipped to the motor range;
    * current freeze: once |c_k| > c_d,k, the reference of motor k latches
      at its previous value, for good (until the context is reset).

    How sigma converges (the paper's Fig. 7): a frozen motor no longer
    follows sigma, so with the freeze-aware J_hms its finger's constant
    error stops driving sigma (no wind-up) and the fingers still free keep
    closing onto the object instead of drifting off it; sigma moves only
    along what the free motors change and settles once the last employed
    motor freezes (or the free motors' error is spent), at a value set by
    the thresholds. The rate of that last approach is k times the squared
    gain of the free motors' columns of J_hms: it slows as motors freeze.
    Conditional integration besides: when every motor is frozen or its new
    reference lies outside the motor range, sigma is held.

    The contacts of V (``quality_contacts``): "pads" (proprioceptive, §III:
    "these actions just rely on proprioceptive sensors of the hand";
    s5fh.pad_quality: per employed finger its fingertip pad point and the
    pad's normal, from the measured joints alone) or "object" (with
    ``object_model``, the known object placed at a known pose:
    s5fh.object_quality, per employed finger its closest point to the
    object and the object's normal there, G about the object's centre).
    Either at the *measured* motors, with Table II's E_s = E S_m S_s and
    the given wrench (the controller descends the V that is measured); a
    synergy displacement moves only the free motors (∂V/∂σ through
    S_m diag(free) S_s, as J_hms). Its 2 n_s + 1 evaluations (the centre,
    then ±h per coordinate, about the motors and free set of the refresh's
    first tick) are spread over as many ticks every ``quality_period``;
    the perturbed ones at the centre's internal forces (the envelope
    theorem). Deviation from eq. (8), which normalises any non-zero
    gradient into a full step: below the noise floor of
    object_quality.GradientDeadband (|∇V| <= 1e-5 |V| + 1e-9 per rad,
    ``gradient_deadband``) ∇V = 0 and dx_q = 0, so round-off on a flat V
    makes no 20 mm offset.

    Else ("fingertips"), the force-closure gradient ∇_sigma V* (grasp_quality.
    synergy_quality: the employed fingertips of the posture
    S_m (S_s sigma + m̄) as contacts, their centroid as object centre) is
    refreshed every ``quality_period`` by central differences, one
    evaluation a tick about the sigma of the refresh's first tick: the
    centre is solved (fully at the first refresh, then by
    grasp_quality.CENTRE_NEWTON_STEPS Newton steps from the previous
    refresh's optimum), the 2 n_s perturbed postures at its optimal
    internal forces. dx_q uses the latest gradient with the current J_hms.
    ``quality`` is V* at the refresh's centre (NaN before the first refresh
    or with alpha_q = 0).

    ``force_synergies`` η = S_s^T tau_m with tau_m = k_t c from the measured
    currents. ``frozen`` is the freeze mask (0/1), ``fingertip_reference``
    the last x_r. Outputs other than ``force_synergies`` are discrete state.

    Stability (§IV-D): the constructor bounds delta >= |J_hms(m)|_2 over the
    motor box (s5fh_control.synergy_jacobian_norm_bound) and requires
    0 < k < 1 / (T delta^2). The bound concerns the discrete CLIK alone; in
    closed loop with the servos the reference must also move slowly enough
    for them: with S5fhMotorServo's defaults, k delta^2 of a few tens 1/s
    (k ~ 1e3 - 1e4 for delta ~ 0.075 m/rad, far below the bound of ~1.8e5
    at T = 1 ms) tracks without the motion currents reaching the freeze
    thresholds.

    Args:
        config: The parameters (S5fhClikConfig: gains, periods, thresholds,
            the quality model's contacts, the freeze-aware J_hms, set-point
            feedback); copied.
        synergies_S_s: S_s (9, n_s), motor synergies.
        motor_mean: m̄ (9,), rad.
        x_d: Pre-shape fingertip targets (15,), palm frame, m.
        employed: Fingers taking part in the grasp (5 bools, thumb first).
        hand: The S5FH HandSpec.
        object_model: The known object (s5fh.object_geometry.ObjectModel,
            palm frame), for quality_contacts "object".
        object_weight: Shortcut for quality_model's object_weight (3,), N,
            palm frame (the object's weight m g from the plant, or zeros for
            Table II's w = 0).
        quality_model: Parameters of V* (stiffnesses, friction, weight).
        sigma0: Initial sigma (n_s,); default S_s^+ (0 - m̄), the
            least-squares synergy coordinates of the home posture m = 0 the
            hand starts from (§IV-A).
        torque_constants: k_t (9,), N m/A (for force_synergies); default
            s5fh_control.torque_constants.
        gradient_deadband: The object model's noise floor (default
            object_quality.GradientDeadband()).

    With ``config.set_point_feedback`` the system declares the input
    ``motor_set_points``, the set points a rate-limited trajectory generator
    between this system and the servos applies (systems.ReferenceRamp). The
    update then reads the motors as m + (m_d - s) for every motor not
    frozen: the measured position plus the travel the generator has still
    to apply towards the last reference m_d (anti-windup by
    back-calculation). A generator's lag is no error of the hand's: without
    this, while the set points crawl towards m_d the CLIK integrates the
    open hand's whole distance from x_r and sigma winds up far past the
    pre-shape (measured on the cylinder grasp: sigma_1 5.7 against the
    pre-shape's 2.7, clamping the index's mcp and the thumb's opposition at
    0). Where the set point has caught up (s = m_d) the reading is the
    measured m, so a finger blocked by the object still drives sigma
    through its position error, as §IV-C describes. Without it (the
    default): the measured motors, for servos fed by the references
    directly.
    """

    def __init__(
        self,
        config: S5fhClikConfig,
        *,
        synergies_S_s,
        motor_mean,
        x_d,
        employed=(True, True, True, True, True),
        hand: models.HandSpec | None = None,
        object_model: ObjectModel | None = None,
        object_weight=None,
        quality_model: grasp_quality.GraspQualityModel | None = None,
        sigma0=None,
        torque_constants=None,
        gradient_deadband: object_quality.GradientDeadband | None = None,
    ):
        super().__init__()
        self._config = config = validated_copy(config, S5fhClikConfig)
        hand = hand if hand is not None else models.hand_spec("schunk_s5fh")
        self._set_synergies(hand, synergies_S_s, motor_mean, x_d, employed)
        if config.alpha_q != 0 and self._employed.sum() < 2:
            raise ValueError(
                "employed must name at least two fingers (the contacts of the "
                "quality model) when alpha_q != 0"
            )
        self._k = float(config.k)
        self._alpha_c = float(config.alpha_c)
        self._alpha_q = float(config.alpha_q)
        self._T = float(config.period)
        self._h = float(config.gradient_step)
        self._freeze_aware = bool(config.freeze_aware)
        self._exclude_saturated = bool(config.exclude_saturated)
        self._n_evaluations = 2 * self._S_s.shape[1] + 1
        self._quality_ticks = self._check_quality_period(config.quality_period)
        self._set_kinematics(hand, config.jacobian_safety_factor)
        self._set_motor_constants(hand, config.threshold_fraction, torque_constants)
        self._set_quality(quality_model, object_weight, object_model, gradient_deadband)
        self._declare_state(sigma0)
        self._declare_ports(config.set_point_feedback)

    # --- construction ----------------------------------------------------------

    def _set_synergies(self, hand, synergies_S_s, motor_mean, x_d, employed):
        n_m, n_f = len(hand.motor_names), hand.num_fingers
        S_s = np.array(synergies_S_s, dtype=float)
        if S_s.ndim != 2 or S_s.shape[0] != n_m or S_s.shape[1] < 1:
            raise ValueError(
                f"synergies_S_s must have shape ({n_m}, n_s), got {S_s.shape}"
            )
        self._S_s = S_s
        self._m_bar = _vector(motor_mean, "motor_mean", n_m)
        self._x_d = _vector(x_d, "x_d", 3 * n_f)
        self._employed = np.asarray(employed, dtype=bool)
        if self._employed.shape != (n_f,):
            raise ValueError(
                f"employed must have shape ({n_f},), got {self._employed.shape}"
            )

    def _set_kinematics(self, hand, safety_factor):
        # The closed-form kinematics calculator: it is posed afresh from the
        # inputs on every use and holds no state.
        self._kinematics = synergy_clik.S5fhKinematics(hand)
        self._lower = self._kinematics.lower
        self._upper = self._kinematics.upper
        self._delta = synergy_clik.synergy_jacobian_norm_bound(
            self._kinematics, self._S_s, safety_factor=safety_factor
        )
        self._k_max = synergy_clik.check_clik_gain(self._k, self._T, self._delta)

    def _set_motor_constants(self, hand, threshold_fraction, torque_constants):
        n_m = len(self._m_bar)
        thresholds = threshold_fraction * motor_model.S5FH_CURRENT_LIMITS
        self._c_d = _positive(thresholds, "current_thresholds", n_m)
        if torque_constants is None:
            torque_constants = motor_model.torque_constants(hand)
        self._k_t = _positive(torque_constants, "torque_constants", n_m)
        self._eta_map = self._S_s.T * self._k_t  # eta = S_s^T (k_t c)

    def _set_quality(self, quality_model, object_weight, object_model, deadband):
        model = quality_model or grasp_quality.GraspQualityModel()
        if object_weight is not None:
            weight = _vector(object_weight, "object_weight", 3)
            model = dataclasses.replace(model, object_weight=tuple(weight))
        self._quality_model = model
        self._quality_arguments = dict(
            kinematics=self._kinematics,
            S_s=self._S_s,
            motor_mean=self._m_bar,
            employed=self._employed,
            model=model,
        )
        # synergy_quality with those arguments, validated once here.
        self._evaluate_quality = grasp_quality._QualityEvaluator(
            **self._quality_arguments
        )
        contacts = self._config.quality_contacts
        if contacts == "object" and object_model is None:
            raise ValueError('quality_contacts "object" needs an object_model')
        self._object_quality = None
        if self._alpha_q != 0.0 and contacts == "object":
            self._object_quality = object_quality.ObjectQualityModel(
                self._kinematics, self._S_s, self._employed, object_model, model,
                deadband,
            )  # fmt: skip
        elif self._alpha_q != 0.0 and contacts == "pads":
            self._object_quality = pad_quality.PadQualityModel(
                self._kinematics, self._S_s, self._employed, model, deadband,
                wrench=model.wrench(),
            )  # fmt: skip

    def _declare_state(self, sigma0):
        S_s, n_m, n_s = self._S_s, len(self._m_bar), self._S_s.shape[1]
        if sigma0 is None:
            sigma0 = synergy_clik.default_sigma0(S_s, self._m_bar)
        sigma0 = _vector(sigma0, "sigma0", n_s)
        m_d0 = np.clip(S_s @ sigma0 + self._m_bar, self._lower, self._upper)
        n_c = int(self._employed.sum())
        n_x = len(self._x_d)

        # Discrete state (all in the Context).
        self._sigma = self.DeclareDiscreteState(sigma0)
        self._m_d = self.DeclareDiscreteState(m_d0)
        self._frozen = self.DeclareDiscreteState(n_m)
        self._x_r = self.DeclareDiscreteState(self._x_d.copy())
        self._dx_q = self.DeclareDiscreteState(n_x)
        self._quality = self.DeclareDiscreteState(np.array([np.nan]))
        self._gradient = self.DeclareDiscreteState(n_s)
        # The refresh in progress: [tick counter, next evaluation (index in
        # 0 .. 2 n_s; 2 n_s + 1 when idle)], the sigma it differentiates at,
        # its V* values (centre, then +h / -h per coordinate), and the
        # internal forces of the last centre (the solver's warm start).
        self._ticks = self.DeclareDiscreteState(np.array([0.0, self._n_evaluations]))
        self._sigma_q = self.DeclareDiscreteState(n_s)
        self._values = self.DeclareDiscreteState(self._n_evaluations)
        self._warm = self.DeclareDiscreteState(3 * n_c)
        # The object model's refresh: the measured motors and the free mask
        # it differentiates at.
        self._m_q = self.DeclareDiscreteState(n_m)
        self._free_q = self.DeclareDiscreteState(n_m)
        self.DeclarePeriodicDiscreteUpdateEvent(self._T, 0.0, self._update)

        # Buffers of the update: sigma, m_d, x_r, dx_q (set_value copies).
        self._outputs = (np.zeros(n_s), np.zeros(n_m), np.zeros(n_x), np.zeros(n_x))
        self._no_gradient = readonly(np.zeros(n_s))
        self._tick_counters = np.zeros(2)  # set_value buffer of _ticks
        self._synergy_columns = np.ascontiguousarray(S_s.T)
        self._employed_mask = self._employed.astype(float)

    def _declare_ports(self, set_point_feedback):
        n_m, n_s = len(self._m_bar), self._S_s.shape[1]
        self._motor_positions = self.DeclareVectorInputPort("motor_positions", n_m)
        self._motor_currents = self.DeclareVectorInputPort("motor_currents", n_m)
        self._set_points = (
            self.DeclareVectorInputPort("motor_set_points", n_m)
            if set_point_feedback
            else None
        )
        for name, index in (
            ("motor_references", self._m_d),
            ("sigma", self._sigma),
            ("fingertip_reference", self._x_r),
            ("quality", self._quality),
            ("frozen", self._frozen),
        ):
            self.DeclareStateOutputPort(name, index)
        self.DeclareVectorOutputPort(
            "force_synergies",
            n_s,
            self._calc_force_synergies,
            {self._motor_currents.ticket()},
        )

    def _check_quality_period(self, quality_period):
        ticks = quality_period / self._T
        if not (
            math.isfinite(ticks)
            and abs(ticks - round(ticks)) <= 1e-9 * max(1.0, ticks)
            and round(ticks) >= self._n_evaluations
        ):
            raise ValueError(
                "quality_period must be a multiple of period T with at least "
                f"2 n_s + 1 = {self._n_evaluations} ticks (>= "
                f"{self._n_evaluations * self._T:g} s), got {quality_period}"
            )
        return int(round(ticks))

    # --- the update ----------------------------------------------------------

    def _update(self, context, discrete_state):
        state = context.get_discrete_state()
        m = self._motor_positions.Eval(context)
        # The references drive the servos, which may have no check of their
        # own (S5fhLinearMotorServo): a NaN/Inf reading, e.g. from a broken
        # joint sensor, stops the run here (m . m is finite iff every entry
        # is; an overflow only costs the full check, which then passes).
        if not math.isfinite(m @ m):
            check_finite(m, system=self, port="motor_positions", context=context)
        c = self._motor_currents.Eval(context)
        sigma = state.get_vector(self._sigma).get_value()
        frozen = state.get_vector(self._frozen).get_value().copy()
        if self._set_points is not None:
            # Back-calculation: the travel still to be applied counts as
            # done (see set_point_feedback); a frozen motor's is void.
            pending = state.get_vector(self._m_d).get_value() - self._set_points.Eval(
                context
            )
            m = m + np.where(frozen > 0.5, 0.0, pending)
        # The quality refresh first: it poses the shared calculator itself.
        use_quality = True
        if self._object_quality is not None:
            gradient = self._refresh_object_quality(
                state, discrete_state, m, frozen < 0.5
            )
        elif self._alpha_q != 0.0:
            gradient = self._refresh_quality(state, discrete_state, sigma)
        else:
            gradient, use_quality = self._no_gradient, False
        gradient = readonly(gradient)  # one kernel specialisation
        kinematics = self._kinematics
        kinematics.set_motors(m)
        x = kinematics.tips().reshape(-1)
        J_hm = kinematics.motor_jacobian_buffer()
        sigma_new, m_d, x_r, dx_q = self._outputs
        clik_kernels.clik_tick_kernel(
            x, J_hm, self._S_s, self._m_bar, self._lower, self._upper, sigma,
            frozen, c, self._c_d, self._x_d, self._employed_mask,
            self._alpha_c, self._alpha_q, gradient, self._k, self._T,
            state.get_vector(self._m_d).get_value(), use_quality,
            self._freeze_aware, self._exclude_saturated,
            sigma_new, m_d, x_r, dx_q,
        )  # fmt: skip
        if not math.isfinite(m_d @ m_d):
            check_finite(m_d, system=self, port="motor_references", context=context)
        if use_quality:
            discrete_state.set_value(self._dx_q, dx_q)
        discrete_state.set_value(self._sigma, sigma_new)
        discrete_state.set_value(self._m_d, m_d)
        discrete_state.set_value(self._frozen, frozen)
        discrete_state.set_value(self._x_r, x_r)

    def _calc_force_synergies(self, context, output):
        output.SetFromVector(self._eta_map @ self._motor_currents.Eval(context))

    # --- accessors -----------------------------------------------------------

    def FreezeAllMotors(self, context) -> None:
        """Latches every motor's reference in ``context`` (this system's
        mutable context) at its present value, as the current freeze does:
        from the next tick on, m_d and sigma are held (a frozen motor's
        reference never moves again, and sigma is held once every motor is
        frozen). The ``frozen`` output then reads 1 for every motor."""
        context.get_mutable_discrete_state(self._frozen).SetFromVector(
            np.ones(len(self._m_bar))
        )

    @property
    def config(self) -> S5fhClikConfig:
        """A copy of the configuration the system was built with."""
        return dataclasses.replace(self._config)

    @property
    def jacobian_norm_bound(self) -> float:
        """delta (m/rad): the bound on |J_hms| over the motor box."""
        return self._delta

    @property
    def gain_bound(self) -> float:
        """1 / (T delta^2): the CLIK gain must stay below it."""
        return self._k_max

    @property
    def motor_range(self) -> tuple[np.ndarray, np.ndarray]:
        return self._lower.copy(), self._upper.copy()

    @staticmethod
    def AddToBuilder(*, builder, servo, name="s5fh_synergy_clik", **kwargs):
        """Adds an S5fhSynergyClik (``config`` and the other constructor
        keywords in ``kwargs``) and wires it to an S5fhMotorServo:
        motor_positions and motor_currents in, motor_references out."""
        clik = builder.AddNamedSystem(name, S5fhSynergyClik(**kwargs))
        builder.Connect(
            servo.GetOutputPort("motor_positions"),
            clik.GetInputPort("motor_positions"),
        )
        builder.Connect(
            servo.GetOutputPort("motor_currents"),
            clik.GetInputPort("motor_currents"),
        )
        builder.Connect(
            clik.GetOutputPort("motor_references"),
            servo.GetInputPort("motor_references"),
        )
        return clik


def _vector(value, name, size):
    value = np.asarray(value, dtype=float)
    if value.shape != (size,) or not np.all(np.isfinite(value)):
        raise ValueError(
            f"{name} must be a finite vector of shape ({size},), got {value.shape}"
        )
    return value.copy()


def _positive(value, name, size):
    value = np.asarray(value, dtype=float)
    if value.shape == ():
        value = np.full(size, float(value))
    if value.shape != (size,) or not np.all(value > 0):
        raise ValueError(
            f"{name} must be a positive scalar or shape ({size},) with entries > 0"
        )
    return value.copy()
