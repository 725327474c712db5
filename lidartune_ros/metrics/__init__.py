"""Trajectory error metrics behind one port: ``kitti`` (the KITTI devkit exactly), ``rpe`` and
``ape`` (evo), ``drift`` (a loop's end-to-start error, no ground truth)."""

import dataclasses
from typing import Any, ClassVar, Protocol

from lidartune_ros.config.schema import ObjectiveConfig
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.metrics.drift import Drift
from lidartune_ros.metrics.evo_errors import Ape, Rpe
from lidartune_ros.metrics.kitti import Kitti, SegmentErrors, kitti_rte, kitti_segments
from lidartune_ros.metrics.result import MetricResult, Reference

__all__ = ['METRICS', 'Metric', 'MetricResult', 'Reference', 'SegmentErrors', 'evaluate',
           'kitti_rte', 'kitti_segments', 'make_metric', 'metric_for', 'unit_of']


class Metric(Protocol):
    """Scores an estimate against a reference; its options are its dataclass fields, named
    as the ``objective`` keys."""

    name: ClassVar[str]
    unit: ClassVar[str]
    needs_ground_truth: ClassVar[bool]

    def check(self, ref: Reference) -> None:
        """Raise (SequenceError, MetricError) unless ``ref`` can be scored, before any trial."""

    def score(self, ref: Reference, est: Trajectory) -> MetricResult: ...


METRICS: dict[str, type[Metric]] = {m.name: m for m in (Kitti, Rpe, Ape, Drift)}


def make_metric(name: str, **options: Any) -> Metric:
    """The metric ``name`` with ``options`` (e.g. ``lengths``, ``align``, ``max_diff_ms``)."""
    return METRICS[name](**options)


def metric_for(cfg: ObjectiveConfig) -> Metric:
    """The objective's metric, with the options of the config that it takes."""
    cls = METRICS[cfg.metric]
    return cls(**{f.name: getattr(cfg, f.name) for f in dataclasses.fields(cls)})


def unit_of(name: str) -> str:
    return METRICS[name].unit


def evaluate(metric: str, ref: Reference | Trajectory, est: Trajectory, **options: Any,
             ) -> MetricResult:
    """Score ``est`` with ``metric`` against ``ref``: a ground truth, or a sequence's
    ``Reference.of(seq)`` (its scans too, which ``drift`` needs)."""
    ref = ref if isinstance(ref, Reference) else Reference(gt=ref)
    return make_metric(metric, **options).score(ref, est)
