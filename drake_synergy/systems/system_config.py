"""The one way a system takes its typed config (S5fhClikConfig,
ObjectSupportConfig, S5fhServoConfig)."""

import dataclasses


def validated_copy(config, schema):
    """A copy of ``config``, an instance of the dataclass ``schema``, checked
    by its ``validate()`` where it has one: the system keeps the copy, so
    changing the caller's instance afterwards changes no built system.

    Raises:
        TypeError: when config is not a ``schema``.
        ValueError: from validate(), naming the field out of its range.
    """
    if not isinstance(config, schema):
        raise TypeError(
            f"config must be an {schema.__name__}, got {type(config).__name__}"
        )
    config = dataclasses.replace(config)
    if hasattr(config, "validate"):
        config.validate()
    return config
