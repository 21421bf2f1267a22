"""The configuration of systems.ObjectSupport: the stand's and the
disturbances' parameters, plain data loadable from YAML.

    config = yaml_load_typed(
        schema=ObjectSupportConfig, data="release_time: 0.5\\nhold_stiffness: 300\\n"
    )

Plain (not frozen) dataclasses, as S5fhClikConfig: pydrake's
yaml_load_typed (1.51) assigns a schema's fields one by one. No ``from
__future__ import annotations``: yaml_load_typed reads the field types as
types. ObjectSupport keeps a copy of the config it is given.
"""

import dataclasses
import math


@dataclasses.dataclass
class Disturbance:
    """A constant force on the object's centre during a time window."""

    # Force in world (N).
    force: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Window [start, end) in simulated time (s).
    start: float = 0.0
    end: float = 0.0


@dataclasses.dataclass
class ObjectSupportConfig:
    """The object's stand and disturbances (see ObjectSupport)."""

    # End of the support (s): the stand cancels the object's weight while
    # t < release_time (< 0: never supported; inf: never released by time).
    release_time: float = math.inf
    # Stiffness of the stand's critically damped spring that holds the
    # object's start position (N/m, >= 0; 0: no spring, the weight only).
    hold_stiffness: float = 0.0
    # Time constant τ of the stand's rotational damping -I ω / τ (s, > 0).
    rotation_time_constant: float = 0.02
    # Sampling period of the release rule (s, > 0), with release groups.
    release_period: float = 1e-3
    # Forces on the object's centre of mass, each during its window.
    disturbances: list[Disturbance] = dataclasses.field(default_factory=list)

    def validate(self) -> None:
        """Raises ValueError naming the first field out of its range."""

        def fail(field, allowed, value):
            raise ValueError(f"{field} must be {allowed}, got {value!r}")

        if math.isnan(self.release_time):
            fail("release_time", "a time (s) or inf", self.release_time)
        if not (math.isfinite(self.hold_stiffness) and self.hold_stiffness >= 0):
            fail("hold_stiffness", ">= 0 (N/m)", self.hold_stiffness)
        for name in ("rotation_time_constant", "release_period"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                fail(name, "> 0 (s)", value)
        for k, d in enumerate(self.disturbances):
            force = list(d.force)
            if len(force) != 3 or not all(math.isfinite(f) for f in force):
                fail(f"disturbances[{k}].force", "3 finite values (N)", d.force)
            if not (math.isfinite(d.start) and d.end >= d.start):
                fail(f"disturbances[{k}].end", ">= a finite start (s)", d.end)
