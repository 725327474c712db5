"""The study's sequences: the training ones with their augmented copies, and the test ones,
read as the config says and checked by the objective's metric."""

from dataclasses import dataclass, replace
from pathlib import Path

from lidartune_ros.config.schema import TunerConfig
from lidartune_ros.data.bag import read_sequence
from lidartune_ros.data.ground_truth import ground_truth_source
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.errors import ConfigError
from lidartune_ros.metrics import Reference, metric_for


@dataclass(frozen=True)
class Data:
    train: list[Sequence]      # training sequences plus their augmented copies
    train_raw: list[Sequence]  # training sequences as recorded
    test: list[Sequence]


def load_data(cfg: TunerConfig, cache: Path | None = None) -> Data:
    """Every sequence of the config and its augmented copies. Their scans are decoded once
    into ``data.cache_dir`` (else ``cache``) and read as they are replayed, the copies made
    as they are read: memory stays that of a few scans however long the sequences are."""
    cache = cfg.resolve(cfg.data.cache_dir) if cfg.data.cache_dir else cache
    metric = metric_for(cfg.objective)
    source = ground_truth_source(cfg)
    if not metric.needs_ground_truth:  # drift: none needed, but it checks the loop with one
        source = replace(source, optional=True)

    def read(paths: list[str]) -> list[Sequence]:
        return [read_sequence(cfg.resolve(p), cfg.data.cloud_topic, source, cache=cache,
                              carry=cfg.replay.carry) for p in paths]

    train_raw, test = read(cfg.data.train), read(cfg.data.test)
    names = [s.name for s in train_raw + test]
    if len(set(names)) != len(names):
        raise ConfigError(f'data: sequence names must be unique, got {names}')
    for seq in train_raw + test:
        metric.check(Reference.of(seq))
    train = list(train_raw)
    if cfg.augmentation.copies:
        from lidartune_ros.data.augment import augmented_copies  # scipy: 1 s to import
        for seq in train_raw:
            train += augmented_copies(seq, cfg.augmentation)
    return Data(train, train_raw, test)
