"""Typed configuration: frozen dataclass schema, YAML ``_base_`` inheritance, ``--set`` overrides.

See ``docs/config.md``. The loader is generic over dataclass trees; the project schema is
:class:`~tirdtrack.config.schema.ExperimentConfig`.
"""

from .loader import (
    ConfigError,
    apply_overrides,
    coerce_value,
    config_from_dict,
    config_to_dict,
    dump_config,
    load_config,
    load_yaml_tree,
    merge_config,
    parse_option,
    parse_override,
    parse_scalar,
)
from .model import ModelConfig
from .schema import (
    SCHEMA_VERSION,
    AugmentConfig,
    DataConfig,
    DatasetSpec,
    ExperimentConfig,
    JitterConfig,
    TrackConfig,
    TrainConfig,
    resolve_track_config,
)

__all__ = [
    "SCHEMA_VERSION",
    "AugmentConfig",
    "ConfigError",
    "DataConfig",
    "DatasetSpec",
    "ExperimentConfig",
    "JitterConfig",
    "ModelConfig",
    "TrackConfig",
    "TrainConfig",
    "apply_overrides",
    "coerce_value",
    "config_from_dict",
    "config_to_dict",
    "dump_config",
    "load_config",
    "load_yaml_tree",
    "merge_config",
    "parse_option",
    "parse_override",
    "parse_scalar",
    "resolve_track_config",
]
