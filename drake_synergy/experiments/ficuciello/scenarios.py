"""The S5FH grasps of Table II of Ficuciello et al. (§V) as scenarios.

For each grasp type the hand (palm facing down) starts open, m = 0 as in
§IV-A, and the object waits on a stand. The synergy CLIK drives the hand
towards the library pre-shape x_d of the grasp (§IV) with (a) the centroid
correction of eq. (3) only, law "centroid", or (b) the centroid correction
plus the force-closure gradient of eqs. (5)-(8), law "centroid_quality".
The named grasps live in ``diagrams/s5fh.scenarios.yaml``; a scenario is a
dataclass loaded with yaml_load_typed and checked by ``validate``.
"""

import contextlib
import dataclasses
from pathlib import Path

import numpy as np
from pydrake.common.schema import Transform
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import (
    MultibodyPlantConfig,
)

from drake_synergy.experiments import scenario_files
from drake_synergy.experiments.scenario_files import top_level_keys
from drake_synergy.hands import models
from drake_synergy.hands.dh_chains import TIP_RADII
from drake_synergy.synergies.grasp_tasks import GRASP_TYPES
from drake_synergy.systems.s5fh_clik_config import S5fhClikConfig

HAND_NAME = "schunk_s5fh"
LAWS = ("centroid", "centroid_quality")
HAND_STARTS = ("open", "synergy_home")
PRESHAPE_FITS = ("fingertips", "projection")
RATE_SCALINGS = ("travel", "uniform")
SUPPORT_RELEASES = ("frozen", "fixed")
HOLDS = ("clik", "references")
SUPPORT_KINDS = ("lock", "weld", "spring")
# Friction coefficients a trial may draw (0: the object model's own).
FRICTION_RANGE = (0.0, 2.0)
# Radius of the S5FH's fingertip spheres (m, urdf/schunk_s5fh), centred at
# the <finger>_tip frames.
TIP_RADIUS = TIP_RADII["schunk_s5fh"]


@dataclasses.dataclass
class S5fhObject:
    """The grasped object and its start pose in the palm frame."""

    # One of models.OBJECT_NAMES.
    name: str = "cylinder"
    # Lengths scaled by this, mass by its cube (> 0).
    scale: float = 1.0
    # Object centre in the palm frame (m), with rpy_deg its orientation;
    # empty: the placement rule's pose (placement.stand_pose).
    position_in_palm: list[float] = dataclasses.field(default_factory=list)
    # Added to that position (m, palm frame): a perturbed trial.
    position_offset: list[float] = dataclasses.field(
        default_factory=lambda: [0.0, 0.0, 0.0]
    )
    # Object orientation in the palm frame, roll-pitch-yaw (deg).
    rpy_deg: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    # The placement rule (placement.stand_pose): every employed fingertip
    # sphere of the pre-shape x_d lies inside the object by a depth in
    # this range [low, high] (m).
    preshape_depth_range: list[float] = dataclasses.field(
        default_factory=lambda: [0.0015, 0.006]
    )
    # Coulomb friction of the object (0: the object model's own).
    friction: float = 0.0


@dataclasses.dataclass
class S5fhGraspScenario:
    """One grasp of Table II."""

    # One of grasp_postures.GRASP_TYPES.
    grasp_type: str = "cylinder_five_finger"
    # "centroid" or "centroid_quality".
    law: str = "centroid"
    # The object (shape and size pick the library's pre-shape).
    object: S5fhObject = dataclasses.field(default_factory=S5fhObject)
    # A library task to take the pre-shape from whatever the object (Fig.
    # 12: one pre-shape, several objects); empty: chosen by shape and size.
    preshape_task: str = ""
    # Palm pose in world; the default faces the palm down, so an object that
    # is not held falls away from the hand.
    X_WP: Transform = dataclasses.field(
        default_factory=lambda: Transform(
            RigidTransform(RotationMatrix.MakeYRotation(np.pi), [0.0, 0.0, 0.3])
        )
    )
    # The simulation plant (SAP: the hand's coupled joints need it).
    plant_config: MultibodyPlantConfig = dataclasses.field(
        default_factory=lambda: MultibodyPlantConfig(
            time_step=1e-3, discrete_contact_approximation="sap"
        )
    )
    # The synergy CLIK's parameters, the same fields a diagram of one's own
    # passes to S5fhSynergyClik (systems.S5fhClikConfig): gains, periods,
    # thresholds, freeze_aware, and
    # * quality_contacts, the contacts of the CLIK's V, each with Table II's
    #   E_s = E S_m S_s and w = 0: the fingertips with normals towards their
    #   centroid at the synergy posture ("fingertips",
    #   s5fh.grasp_quality.synergy_quality: proprioceptive, §III, the
    #   default), the fingertip pads and their normals from the measured
    #   joints ("pads", s5fh.pad_quality: proprioceptive, but the S5FH's
    #   thumb meets the objects opposite its pad in every shipped
    #   pre-shape), or the known object's closest points at the measured
    #   motors ("object", s5fh.object_quality: Table II's own contact set,
    #   but not §III's "just rely on proprioceptive sensors").
    #   benchmarks/ficuciello_table2_results.md, "The quality model", has
    #   the three side by side;
    # * set_point_feedback, what the CLIK reads as the motors behind the
    #   set-point ramp: the measured motors alone (false, §IV: position
    #   measurements), or plus the travel the ramp has still to apply (true,
    #   back-calculation, anti-windup: the ramp's lag then does not drive
    #   sigma past the pre-shape during the approach;
    #   benchmarks/ficuciello_table2_results.md, "The approach"). Without a
    #   ramp (reference_rate 0) the CLIK reads the measured motors either way.
    # The law "centroid" runs with alpha_q = 0 whatever clik.alpha_q says.
    clik: S5fhClikConfig = dataclasses.field(default_factory=S5fhClikConfig)
    # Start posture: "open" (m = 0, §IV-A) or "synergy_home" (the CLIK's
    # first reference, S_s sigma_0 + m̄ clipped to the motor range).
    hand_start: str = "open"
    # Set-point ramp in front of the motor servos (rad/s per motor; 0: the
    # CLIK's references go straight to the servos).
    reference_rate: float = 3.0
    # The stand is removed at this time (s).
    support_release_time: float = 1.5
    # Stand stiffness (N/m).
    support_stiffness: float = 300.0
    # Simulated duration (s): the release plus 1 s of holding.
    duration: float = 2.5
    # Held: the object moves less than this (m) after the release.
    held_tolerance: float = 0.01
    # The pre-shape's sigma: fitted to the employed fingertips within the
    # subspace ("fingertips", s5fh.preshape_fit), or the library's joint
    # projection ("projection").
    preshape_fit: str = "fingertips"
    # The ramp rate of each motor: scaled to its travel from the start to
    # the pre-shape, the largest travel at reference_rate ("travel"), or
    # reference_rate for all ("uniform").
    reference_rate_scaling: str = "travel"
    # The stand is released once every employed finger has a frozen motor,
    # or at support_release_time if some never do ("frozen"); or at
    # support_release_time ("fixed").
    support_release: str = "frozen"
    # With the "frozen" release the run ends this long after the release (s).
    hold_duration: float = 1.0
    # After the stand's release: the CLIK runs on as before, its motors not
    # yet frozen still following sigma ("clik", §IV-C); or every motor's
    # reference and set point is held from the release on, sigma included
    # ("references": the hand's posture fixed, so that what the hold changes
    # is the object's settling alone; a control case of the hold).
    hold: str = "clik"
    # The stand: the object's floating joint locked until the release
    # ("lock", rigid), a SAP weld constraint of the object to a fixed body
    # switched off at the release ("weld", near-rigid: ~1 mm under the
    # closing forces for the lightest objects), or a spring of
    # support_stiffness ("spring").
    support_kind: str = "lock"


def _scenario_file():
    return models.data_folder("diagrams") / "s5fh.scenarios.yaml"


def scenario_names(path=None) -> list[str]:
    """The named grasps of ``path`` (default diagrams/s5fh.scenarios.yaml),
    in file order (keys starting with "_" hold shared settings, not
    scenarios)."""
    path = _scenario_file() if path is None else Path(path)
    try:
        scenario_files.check_is_file(path)
        scenario_files.check_text(path.read_text(), str(path))
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"--scenarios: {path}: cannot read it ({error})") from None
    except ValueError as error:
        raise ValueError(f"--scenarios: {error}") from None
    names = [n for n in top_level_keys(path) if not n.startswith("_")]
    if not names:
        raise ValueError(
            f"--scenarios: {path} holds no scenario, only shared settings (keys "
            "starting with '_'); add NAME: with a grasp's fields"
        )
    return names


def scenario_descriptions() -> dict[str, str]:
    """{name: one-line description} of the shipped grasps (grasp type and
    object, both laws run by table2)."""
    found = {}
    for name in scenario_names():
        scenario = load_grasp_scenario(name)
        obj = scenario.object
        found[name] = (
            f"Table II: {scenario.grasp_type.replace('_', ' ')} grasp of the "
            f"{obj.name.replace('_', ' ')} (scale {obj.scale:g}), laws "
            f"{' and '.join(LAWS)}"
        )
    return found


def load_grasp_scenario(
    name: str, law: str | None = None, *, path=None, overrides=()
) -> S5fhGraspScenario:
    """The named scenario of ``path`` (default: the shipped
    diagrams/s5fh.scenarios.yaml), with ``law`` (one of LAWS) if given and
    the ``key.sub=value`` ``overrides`` (the --set of table2) applied,
    validated. Errors are one ValueError line naming the file and scenario
    (a YAML syntax error: its line and column) or the field."""
    path = _scenario_file() if path is None else Path(path)
    names = scenario_names(path)
    if name not in names:
        raise ValueError(
            f"unknown S5FH grasp scenario {name!r} in {path.name}; they are: "
            f"{', '.join(names)}"
        )
    if law is not None and law not in LAWS:
        raise ValueError(f"law must be one of {list(LAWS)}, got {law!r}")
    with _moved_fields_named():
        scenario = scenario_files.load_typed(
            S5fhGraspScenario, name=name, filename=path
        )
        scenario_files.set_origin(scenario, scenario_files.shown(path), name)
        if law is not None:
            scenario.law = law
        for assignment in overrides:
            scenario_files.apply_override(scenario, assignment)
    validate(scenario)
    return scenario


# Scenario fields that moved into the CLIK's config (clik:), old -> new.
MOVED_FIELDS = {
    "quality_model": "clik.quality_contacts",
    "freeze_aware": "clik.freeze_aware",
    "ramp_feedback": "clik.set_point_feedback (true: back_calculation)",
}


@contextlib.contextmanager
def _moved_fields_named():
    """An unknown-key error for a field that moved says where it went."""
    try:
        yield
    except ValueError as error:
        message = str(error)
        moved = [
            f"{old} is now {new}"
            for old, new in MOVED_FIELDS.items()
            if f"'{old}'" in message
        ]
        if not moved:
            raise
        raise ValueError(f"{message} ({'; '.join(moved)})") from None


def validate(scenario: S5fhGraspScenario) -> None:
    """Raises ValueError naming the first field out of its range, after the
    file and scenario the scenario was loaded from (if it was)."""
    with scenario_files.errors_from(scenario_files.origin_of(scenario)):
        _validate_fields(scenario)


def _validate_fields(scenario: S5fhGraspScenario) -> None:
    def fail(field, allowed, got):
        raise ValueError(f"scenario field {field} must be {allowed}, got {got!r}")

    non_finite = scenario_files.non_finite_field(scenario)
    if non_finite is not None:
        fail(non_finite[0], "a finite number (not NaN or infinity)", non_finite[1])
    if scenario.grasp_type not in GRASP_TYPES:
        fail("grasp_type", f"one of {list(GRASP_TYPES)}", scenario.grasp_type)
    if scenario.law not in LAWS:
        fail("law", f"one of {list(LAWS)}", scenario.law)
    if scenario.hand_start not in HAND_STARTS:
        fail("hand_start", f"one of {list(HAND_STARTS)}", scenario.hand_start)
    obj = scenario.object
    if obj.name not in models.OBJECT_NAMES:
        fail("object.name", f"one of {list(models.OBJECT_NAMES)}", obj.name)
    if not obj.scale > 0:
        fail("object.scale", "> 0", obj.scale)
    if len(obj.position_in_palm) not in (0, 3):
        fail("object.position_in_palm", "empty or 3 values (m)", obj.position_in_palm)
    if len(obj.position_offset) != 3:
        fail("object.position_offset", "3 values (m)", obj.position_offset)
    if len(obj.rpy_deg) != 3:
        fail("object.rpy_deg", "3 angles (deg)", obj.rpy_deg)
    depths = obj.preshape_depth_range
    if not (len(depths) == 2 and -TIP_RADIUS < depths[0] < depths[1] < TIP_RADIUS):
        fail(
            "object.preshape_depth_range",
            f"[low, high] with -{TIP_RADIUS} < low < high < {TIP_RADIUS} (m)",
            depths,
        )
    gains = scenario.clik
    for field in ("k", "alpha_c", "period", "quality_period", "threshold_fraction"):
        if not getattr(gains, field) > 0:
            fail(f"clik.{field}", "> 0", getattr(gains, field))
    if not gains.alpha_q <= 0:
        fail("clik.alpha_q", "<= 0 (the paper's sign: descent of V)", gains.alpha_q)
    try:
        gains.validate()
    except ValueError as error:
        raise ValueError(f"scenario field clik.{error}") from None
    if not scenario.reference_rate >= 0:
        fail("reference_rate", ">= 0 (rad/s)", scenario.reference_rate)
    if not scenario.support_stiffness >= 0:
        fail("support_stiffness", ">= 0 (N/m)", scenario.support_stiffness)
    if not 0 <= scenario.support_release_time < scenario.duration:
        fail(
            "support_release_time",
            f"in [0, duration = {scenario.duration}) s",
            scenario.support_release_time,
        )
    for field, allowed in (
        ("preshape_fit", PRESHAPE_FITS),
        ("reference_rate_scaling", RATE_SCALINGS),
        ("support_release", SUPPORT_RELEASES),
        ("support_kind", SUPPORT_KINDS),
        ("hold", HOLDS),
    ):
        if getattr(scenario, field) not in allowed:
            fail(field, f"one of {list(allowed)}", getattr(scenario, field))
    if not scenario.hold_duration > 0:
        fail("hold_duration", "> 0 (s)", scenario.hold_duration)
    if not FRICTION_RANGE[0] <= obj.friction <= FRICTION_RANGE[1]:
        fail("object.friction", f"in {list(FRICTION_RANGE)}", obj.friction)
    if not scenario.held_tolerance > 0:
        fail("held_tolerance", "> 0 (m)", scenario.held_tolerance)
    if not scenario.plant_config.time_step > 0:
        fail("plant_config.time_step", "> 0", scenario.plant_config.time_step)
