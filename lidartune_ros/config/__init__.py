"""The tuner config: typed sections with defaults (:mod:`.schema`), loaded strictly from
YAML (:mod:`.parser`). Every error names the offending key (``objective.metric``) and the
file."""

from lidartune_ros.config.parser import check_space, check_values, load_config, parse_config
from lidartune_ros.config.schema import (
    ALIGNMENTS,
    AUGMENT_MODELS,
    CHOICES,
    DELTA_UNITS,
    KITTI_LENGTHS,
    NETWORK_MODES,
    PARAM_TYPES,
    AugmentConfig,
    AutoSpaceConfig,
    DataConfig,
    GroundTruthConfig,
    LidarToBodyConfig,
    ObjectiveConfig,
    ParamSpec,
    PrunerConfig,
    ReplayConfig,
    SamplerConfig,
    StudyConfig,
    TargetConfig,
    TfConfig,
    TunerConfig,
    aggregate_rule,
)

__all__ = [
    'ALIGNMENTS', 'AUGMENT_MODELS', 'CHOICES', 'DELTA_UNITS', 'KITTI_LENGTHS', 'NETWORK_MODES',
    'PARAM_TYPES', 'AugmentConfig', 'AutoSpaceConfig', 'DataConfig', 'GroundTruthConfig',
    'LidarToBodyConfig', 'ObjectiveConfig', 'ParamSpec', 'PrunerConfig', 'ReplayConfig',
    'SamplerConfig', 'StudyConfig', 'TargetConfig', 'TfConfig', 'TunerConfig', 'aggregate_rule',
    'check_space', 'check_values', 'load_config', 'parse_config']
