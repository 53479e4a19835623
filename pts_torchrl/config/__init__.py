"""Experiment configuration: typed frozen dataclasses (``schema``) loaded from YAML (``loader``)."""
from __future__ import annotations

from pts_torchrl.config.loader import (
    ConfigError,
    available_profiles,
    config_to_dict,
    dump_config,
    load_config,
    parse_float,
)
from pts_torchrl.config.memory import check_memory, estimate_memory
from pts_torchrl.config.schema import (
    METHODS,
    EngineConfig,
    EnvConfig,
    ExperimentConfig,
    FeaturesConfig,
    LearnerConfig,
    MarioLevelConfig,
    Method,
    PPRConfig,
    PTSConfig,
    ShapingConfig,
    TaskConfig,
    TransferConfig,
)

__all__ = [
    "METHODS", "ConfigError", "EngineConfig", "EnvConfig",
    "ExperimentConfig", "FeaturesConfig", "LearnerConfig", "MarioLevelConfig", "Method", "PPRConfig",
    "PTSConfig", "ShapingConfig", "TaskConfig", "TransferConfig", "available_profiles",
    "check_memory", "config_to_dict", "estimate_memory", "dump_config", "load_config", "parse_float",
]
