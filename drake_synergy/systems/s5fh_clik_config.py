"""The configuration of systems.S5fhSynergyClik: every tunable parameter
that is plain data, in one dataclass that a scenario file (the ``clik:``
field of experiments.ficuciello.scenarios.S5fhGraspScenario) and a diagram
of one's own both use.

    config = yaml_load_typed(schema=S5fhClikConfig, data="k: 3000.0\\n")

A plain (not frozen) dataclass: pydrake's yaml_load_typed (1.51) fills a
schema by assigning its fields one by one, which a frozen dataclass
refuses (FrozenInstanceError), and table2's ``--set clik.k=...`` assigns
too. No ``from __future__ import annotations`` here: yaml_load_typed
reads the field types as types, not strings. S5fhSynergyClik keeps a copy
of the config it is given, so changing the caller's instance afterwards
changes no built system.
"""

import dataclasses
import math

from drake_synergy.s5fh.synergy_clik import DEFAULT_SAFETY_FACTOR

# The contacts the quality model's V may use (see S5fhSynergyClik).
QUALITY_CONTACTS = ("pads", "object", "fingertips")


@dataclasses.dataclass
class S5fhClikConfig:
    """The synergy CLIK's parameters (Ficuciello et al., §IV)."""

    # Proportional gain k of K = k I (1/s per m/rad squared); the system
    # requires 0 < k < 1/(T delta^2), delta >= |J_hms| over the motor box
    # (§IV-D).
    k: float = 3000.0
    # Length of the centroid correction dx_c of eq. (3) (m, >= 0).
    alpha_c: float = 0.01
    # Length of the quality correction dx_q of eqs. (7)-(8) (m); its sign is
    # ignored (the paper's alpha_q < 0: a descent of V); 0 disables the
    # quality term.
    alpha_q: float = -0.005
    # CLIK sample time T (s, > 0).
    period: float = 1e-3
    # Refresh period of the quality gradient ∇V (s): a multiple of period
    # with at least 2 n_s + 1 ticks (one V evaluation a tick).
    quality_period: float = 0.02
    # Current thresholds c_d of the freeze (§IV-C) as a fraction of each
    # motor's current limit (motor_model.S5FH_CURRENT_LIMITS), in (0, 1].
    threshold_fraction: float = 0.5
    # Central-difference step h of ∇V (rad, > 0).
    gradient_step: float = 1e-3
    # Multiplier (>= 1) of the sampled max |J_hms| that gives delta.
    jacobian_safety_factor: float = DEFAULT_SAFETY_FACTOR
    # J_hms = J_h S_m diag(f) S_s through the motors f that follow sigma
    # (True), or through every motor, J_h S_m S_s (False).
    freeze_aware: bool = True
    # A motor whose synergy reference lies outside its range (and that sigma
    # does not move inwards) does not follow sigma.
    exclude_saturated: bool = True
    # The contacts of V: "fingertips" (the employed fingertips with normals
    # towards their centroid, s5fh.grasp_quality.synergy_quality), "pads"
    # (the fingertip pads and their normals from the measured joints,
    # s5fh.pad_quality) or "object" (the known object's closest points,
    # s5fh.object_quality; the system then needs an object_model).
    quality_contacts: str = "fingertips"
    # Declare the input motor_set_points (the set points of a rate-limited
    # generator between the CLIK and the servos) and read the motors as
    # m + (m_d - s) for every motor not frozen (anti-windup by
    # back-calculation); False: the measured motors alone.
    set_point_feedback: bool = False

    def validate(self) -> None:
        """Raises ValueError naming the first field out of its range (the
        ranges that need the synergies, of k and quality_period, are checked
        by S5fhSynergyClik)."""
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.type is float and not (
                isinstance(value, (int, float)) and math.isfinite(value)
            ):
                _fail(field.name, "a finite number", value)
        for field, allowed, ok in (
            ("alpha_c", ">= 0 (m)", self.alpha_c >= 0),
            ("period", "a sample time > 0 (s)", self.period > 0),
            ("quality_period", "> 0 (s)", self.quality_period > 0),
            (
                "threshold_fraction",
                "in (0, 1] (of the current limit)",
                0 < self.threshold_fraction <= 1,
            ),
            ("gradient_step", "> 0 (rad)", self.gradient_step > 0),
            ("jacobian_safety_factor", ">= 1", self.jacobian_safety_factor >= 1),
            (
                "quality_contacts",
                f"one of {list(QUALITY_CONTACTS)}",
                self.quality_contacts in QUALITY_CONTACTS,
            ),
        ):
            if not ok:
                _fail(field, allowed, getattr(self, field))


def _fail(field, allowed, got):
    raise ValueError(f"{field} must be {allowed}, got {got!r}")
