"""Scenarios of the object-based mapping + s-IPC experiments (Salvietti et al. §V).

A scenario is a dataclass (its fields: scenario_fields.py) loaded with
``yaml_load_typed`` from
``diagrams/*.scenarios.yaml``, where several named scenarios share one file
and reuse each other through YAML anchors. ``load_scenario(name)`` finds a
named scenario in the shipped files; ``validate`` checks every field before
any simulation.
"""

import math
from pathlib import Path

from pydrake.common.schema import Transform

from drake_synergy.experiments import scenario_files as _scenario_files

# The fields, defined in scenario_fields.py and named here too
# (scenarios.Sipc, scenarios.FingerBlock, ...).
from drake_synergy.experiments.salvietti.scenario_fields import (  # noqa: F401
    SHIPPED_HAND_OBJECT_POSITION,
    ContactLoss,
    Disturbance,
    FingerBlock,
    FingertipPull,
    GraspedObject,
    JointMapping,
    Scenario,
    Sipc,
    Visualization,
)
from drake_synergy.experiments.scenario_files import (  # apply_override: --set
    apply_override as apply_override,
)
from drake_synergy.experiments.scenario_files import top_level_keys
from drake_synergy.hands import models
from drake_synergy.hands.object_definitions import OBJECTS, scaled_size
from drake_synergy.synergies import profiles

# A run lasts at least this many control periods (control_period, or the
# plant's time step without one): shorter, its metrics mean nothing.
MIN_CONTROL_PERIODS = 5

# The S5FH grasps of Ficuciello et al. have their own schema (s5fh_experiment).
_OTHER_SCHEMAS = ("s5fh.scenarios.yaml",)


def scenario_files() -> list[Path]:
    """The shipped files of Scenario-schema scenarios."""
    paths = models.data_folder("diagrams").glob("*.scenarios.yaml")
    return sorted(p for p in paths if p.name not in _OTHER_SCHEMAS)


def scenario_names() -> list[str]:
    """Every named scenario in the shipped files, in file order."""
    return [name for path in scenario_files() for name in top_level_keys(path)]


def _file_of(name: str) -> Path:
    for path in scenario_files():
        if name in top_level_keys(path):
            return path
    if Path(name).is_dir():  # e.g. `run diagrams`: say so, not "unknown"
        _scenario_files.check_is_file(Path(name))
    raise ValueError(
        f"unknown scenario {name!r}; the scenarios are: {', '.join(scenario_names())}"
    )


def load_scenario(name: str, *, text: str | None = None) -> Scenario:
    """The named scenario of the shipped files (or of ``text``), validated.

    ``name`` may also be a file of your own, ``FILE.yaml[:NAME]`` (see
    load_scenario_file). Every error is one ValueError line naming the file,
    the scenario and the field (a YAML syntax error: the line and column).
    """
    if text is not None:
        scenario = _scenario_files.load_typed(Scenario, name=name, text=text)
        where = "scenario text"
    elif _scenario_files.is_file_reference(name):
        return load_scenario_file(*_scenario_files.split_file_reference(name))
    else:
        path = _file_of(name)
        scenario = _scenario_files.load_typed(Scenario, name=name, filename=path)
        where = _scenario_files.shown(path)
    _scenario_files.set_origin(scenario, where, name)
    validate(scenario)
    with _scenario_files.errors_from(_scenario_files.origin_of(scenario)):
        complete_start(scenario)
    return scenario


def load_scenario_file(path: str | Path, name: str | None = None) -> Scenario:
    """Scenario ``name`` of the YAML file ``path`` (fields: Scenario),
    validated. Without a name: the file's only scenario, or the whole file
    when it is one bare scenario (its top-level keys are Scenario fields)."""
    path = Path(path)
    _scenario_files.check_is_file(path)
    child = _scenario_files.resolve_name(path, name, Scenario)
    scenario = _scenario_files.load_typed(Scenario, name=child, filename=path)
    _hand_relative_to(scenario, path)
    _scenario_files.set_origin(scenario, str(path), child)
    validate(scenario)
    with _scenario_files.errors_from(_scenario_files.origin_of(scenario)):
        complete_start(scenario)
    return scenario


def scenario_descriptions() -> dict[str, str]:
    """{name: one-line description} of the shipped scenarios (the first
    sentence of the comment above each in its file)."""
    found = {}
    for path in scenario_files():
        found.update(_scenario_files.descriptions(path))
    return {name: found.get(name, "") for name in scenario_names()}


def object_radius(scenario: Scenario) -> float:
    """The object's radius (m): a sphere's or a cylinder's, else half the
    box's smallest extent."""
    size = scaled_size(scenario.object.name, scenario.object.scale)
    if OBJECTS[scenario.object.name].shape in ("sphere", "cylinder"):
        return float(size[0])
    return 0.5 * float(min(size))


def complete_start(scenario: Scenario, log=None) -> None:
    """Fills what a scenario left to the rules, in place: the palm facing
    down (palm_down); an empty object.position_in_palm of a shipped hand
    (SHIPPED_HAND_OBJECT_POSITION); for a hand of your own, when both
    initial_positions and object.position_in_palm are empty, the generic
    grasp start (printed to stderr, or to ``log``, so that it can be pinned
    in the file)."""
    import sys

    from drake_synergy.experiments.salvietti import grasp_start

    spec = scenario_hand(scenario)
    if scenario.palm_down:
        from pydrake.math import RigidTransform, RotationMatrix

        X_WP = scenario.X_WP.GetDeterministicValue()
        R_WP = RotationMatrix(grasp_start.palm_down_rotation(spec))
        scenario.X_WP = Transform(RigidTransform(R_WP, X_WP.translation()))
    obj = scenario.object
    if obj.position_in_palm:
        return
    if spec.shipped:
        obj.position_in_palm = list(SHIPPED_HAND_OBJECT_POSITION)
        return
    if scenario.initial_positions:
        _fail(
            "object.position_in_palm",
            "3 values when initial_positions is given (or leave both out for "
            "the generic grasp start)",
            obj.position_in_palm,
        )
    start = grasp_start.grasp_start(spec, object_radius(scenario))
    if not start.reached:
        raise ValueError(
            "scenario fields initial_positions and object.position_in_palm: the "
            f"generic grasp start cannot surround the {obj.name} with "
            f"{spec.name}'s fingertips; the closest it got: "
            + start.summary(spec).split(": ", 1)[1]
            + "; give both fields"
        )
    scenario.initial_positions = [float(v) for v in start.q_independent]
    obj.position_in_palm = [float(v) for v in start.position_in_palm]
    (log or (lambda line: print(line, file=sys.stderr)))(start.summary(spec))


def scenario_hand(scenario: Scenario) -> models.HandSpec:
    """The scenario's robot hand (a relative description path was made
    absolute, relative to its scenario file, when the file was loaded)."""
    return models.resolve_hand(scenario.hand)


def _hand_relative_to(scenario: Scenario, path: Path) -> None:
    """A relative hand description path, made relative to the scenario file."""
    hand = str(scenario.hand)
    if hand.endswith((".yaml", ".yml")) and not Path(hand).is_absolute():
        scenario.hand = str((path.parent / hand).resolve())


def _fail(field: str, allowed: str, got) -> None:
    raise ValueError(f"scenario field {field} must be {allowed}, got {got!r}")


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


def validate(scenario: Scenario) -> None:
    """Raises ValueError naming the first bad field and its allowed range,
    after the file and scenario the scenario was loaded from (if it was)."""
    with _scenario_files.errors_from(_scenario_files.origin_of(scenario)):
        _validate_fields(scenario)


def _validate_fields(scenario: Scenario) -> None:
    non_finite = _scenario_files.non_finite_field(scenario)
    if non_finite is not None:
        field, value = non_finite
        if field == "duration":  # e.g. --duration inf
            raise ValueError(
                f"scenario field duration must be a finite time (s), got {value}; "
                "for a session that lasts until you stop it, use run --interactive"
            )
        _fail(field, "a finite number (not NaN or infinity)", value)
    if not (_finite(scenario.log_period) and scenario.log_period > 0):
        _fail("log_period", "> 0 (s)", scenario.log_period)
    robots = [h for h in models.HAND_NAMES if h != "paradigmatic_hand"]
    if scenario.hand not in robots and not str(scenario.hand).endswith(
        (".yaml", ".yml")
    ):
        _fail("hand", f"one of {robots} or a hand description (.yaml)", scenario.hand)
    try:
        spec = scenario_hand(scenario)
        spec.check_fully_actuated()
    except ValueError as error:
        raise ValueError(f"scenario field hand: {error}") from None
    n_ind = len(spec.independent_joint_names)
    if scenario.initial_positions and len(scenario.initial_positions) != n_ind:
        _fail(
            "initial_positions",
            f"empty or {n_ind} values (independent joints of {scenario.hand})",
            scenario.initial_positions,
        )
    config = scenario.plant_config
    if not (_finite(config.time_step) and config.time_step > 0):
        _fail("plant_config.time_step", "> 0 (a discrete SAP plant)", config.time_step)
    if config.discrete_contact_approximation != "sap":
        _fail(
            "plant_config.discrete_contact_approximation",
            '"sap" (the hands have coupled joints)',
            config.discrete_contact_approximation,
        )
    obj = scenario.object
    if obj.name not in models.OBJECT_NAMES:
        _fail("object.name", f"one of {list(models.OBJECT_NAMES)}", obj.name)
    if not (_finite(obj.scale) and obj.scale > 0):
        _fail("object.scale", "> 0", obj.scale)
    if obj.position_in_palm and (
        len(obj.position_in_palm) != 3 or not all(map(_finite, obj.position_in_palm))
    ):
        _fail(
            "object.position_in_palm",
            "3 finite values (m), or empty (the generic grasp start)",
            obj.position_in_palm,
        )
    if obj.friction is not None and not (_finite(obj.friction) and obj.friction >= 0):
        _fail("object.friction", ">= 0", obj.friction)
    if obj.mass is not None and not (_finite(obj.mass) and obj.mass > 0):
        _fail("object.mass", "> 0 (kg)", obj.mass)
    if not (isinstance(scenario.num_synergies, int) and scenario.num_synergies >= 1):
        _fail("num_synergies", "an integer >= 1", scenario.num_synergies)
    if scenario.synergies == "default":
        from drake_synergy.synergies.basis import default_paradigmatic_size

        size = default_paradigmatic_size()
        if scenario.num_synergies > size:
            _fail(
                "num_synergies",
                f"<= {size} (the size of the default basis)",
                scenario.num_synergies,
            )
    try:
        profiles.validate(scenario.profile, scenario.num_synergies)
    except ValueError as error:
        raise ValueError(f"scenario field profile: {error}") from None
    controller = scenario.controller
    if isinstance(controller, Sipc):
        try:
            controller.params.validate(spec.num_fingers)
        except ValueError as error:
            raise ValueError(f"scenario field controller.params: {error}") from None
        if not (_finite(controller.alpha) and controller.alpha >= 0):
            _fail("controller.alpha", ">= 0", controller.alpha)
        if not (_finite(controller.preload) and controller.preload >= 0):
            _fail("controller.preload", ">= 0 (m)", controller.preload)
        if not (
            _finite(controller.reference_period) and controller.reference_period > 0
        ):
            _fail("controller.reference_period", "> 0 (s)", controller.reference_period)
    else:
        for field in ("kp", "kd"):
            value = getattr(controller, field)
            if not (_finite(value) and value > 0):
                _fail(f"controller.{field}", "> 0", value)
        if not _finite(controller.preload):
            _fail("controller.preload", "finite (rad)", controller.preload)
        if not _finite(controller.contact_preload):
            _fail(
                "controller.contact_preload", "finite (rad)", controller.contact_preload
            )
        if not (
            _finite(controller.reference_period) and controller.reference_period > 0
        ):
            _fail("controller.reference_period", "> 0 (s)", controller.reference_period)
    if not (_finite(scenario.joint_noise_std) and scenario.joint_noise_std >= 0):
        _fail("joint_noise_std", ">= 0 (rad)", scenario.joint_noise_std)
    if not (_finite(scenario.control_period) and scenario.control_period >= 0):
        _fail("control_period", ">= 0 (s)", scenario.control_period)
    if not (_finite(scenario.support_release_time)):
        _fail("support_release_time", "finite (s)", scenario.support_release_time)
    # A finger struck from a time on: its actuation cut, or jammed.
    for field in ("contact_loss", "finger_block"):
        struck = getattr(scenario, field)
        if struck is None:
            continue
        if struck.finger not in spec.fingers:
            _fail(f"{field}.finger", f"one of {list(spec.fingers)}", struck.finger)
        if not (_finite(struck.time) and struck.time >= 0):
            _fail(f"{field}.time", ">= 0 (s)", struck.time)
    for k, pull in enumerate(scenario.fingertip_pulls):
        if pull.finger not in spec.fingers:
            _fail(
                f"fingertip_pulls[{k}].finger",
                f"one of {list(spec.fingers)}",
                pull.finger,
            )
        if not (_finite(pull.force) and pull.force >= 0):
            _fail(f"fingertip_pulls[{k}].force", ">= 0 (N)", pull.force)
        if not (_finite(pull.start) and _finite(pull.end) and pull.end >= pull.start):
            _fail(f"fingertip_pulls[{k}].end", ">= start (finite, s)", pull.end)
    for k, disturbance in enumerate(scenario.disturbances):
        if len(disturbance.force) != 3 or not all(map(_finite, disturbance.force)):
            _fail(f"disturbances[{k}].force", "3 finite values (N)", disturbance.force)
        if not (disturbance.end >= disturbance.start):
            _fail(f"disturbances[{k}].end", ">= start", disturbance.end)
    if not (_finite(scenario.duration) and scenario.duration > 0):
        _fail("duration", "> 0 (s)", scenario.duration)
    control_period = scenario.control_period or config.time_step
    shortest = MIN_CONTROL_PERIODS * control_period
    if scenario.duration < shortest - 1e-12:
        _fail(
            "duration",
            f">= {shortest:g} s ({MIN_CONTROL_PERIODS} control periods of "
            f"{control_period:g} s)",
            scenario.duration,
        )
    vis = scenario.visualization
    if not (_finite(vis.publish_period) and vis.publish_period > 0):
        _fail("visualization.publish_period", "> 0 (s)", vis.publish_period)
    if len(vis.human_offset) != 3:
        _fail("visualization.human_offset", "3 values (m)", vis.human_offset)
