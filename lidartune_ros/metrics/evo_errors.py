"""RPE and APE (translation RMSE [m]) through evo's Python API."""

import copy
from dataclasses import dataclass
from typing import ClassVar

from lidartune_ros.config.schema import ALIGNMENTS, DELTA_UNITS
from lidartune_ros.data.trajectory import Trajectory, matched_poses
from lidartune_ros.errors import MetricError
from lidartune_ros.metrics.result import MetricResult, Reference, ns


def _evo(traj: Trajectory):
    from evo.core.trajectory import PoseTrajectory3D
    return PoseTrajectory3D(poses_se3=list(traj.poses),
                            timestamps=(traj.stamps_ns - traj.stamps_ns[0]) * 1e-9)


def evo_error(kind: str, gt: Trajectory, est: Trajectory, *, delta: float = 1.0,
              delta_unit: str = 'frames', align: str = '',
              max_diff_ns: int = 1_000_000) -> MetricResult:
    """``rpe`` or ``ape`` translation RMSE [m] through evo, after aligning ``est`` to ``gt``.

    ``align``: ``none``; ``origin`` (the first poses made equal, what an odometry starting
    at identity needs for APE); ``se3`` / ``sim3`` (Umeyama over the whole trajectory, sim3
    with scale); '' is the metric's default: origin for APE, none for RPE. RPE compares
    poses ``delta`` frames or metres apart.
    """
    from evo.core import geometry
    from evo.core import metrics as evo_metrics
    align = align or ('origin' if kind == 'ape' else 'none')
    if align not in ALIGNMENTS:
        raise MetricError(f'align must be one of {", ".join(ALIGNMENTS)}, got {align!r}')
    gt_m, est_m, assoc = matched_poses(gt, est, max_diff_ns)
    ref, traj = _evo(gt_m), _evo(est_m)
    if align != 'none':
        traj = copy.deepcopy(traj)  # evo aligns in place
        try:
            if align == 'origin':
                traj.align_origin(ref)
            else:
                traj.align(ref, correct_scale=align == 'sim3')
        except geometry.GeometryException as err:
            raise MetricError(f'{kind}: cannot align ({align}): {err}') from None
    relation = evo_metrics.PoseRelation.translation_part
    if kind == 'rpe':
        if delta_unit not in DELTA_UNITS:
            raise MetricError(f'delta_unit must be frames or m, got {delta_unit!r}')
        unit = {'frames': evo_metrics.Unit.frames, 'm': evo_metrics.Unit.meters}[delta_unit]
        delta = int(delta) if delta_unit == 'frames' else delta
        calc = evo_metrics.RPE(relation, delta=delta, delta_unit=unit, all_pairs=False)
    else:
        calc = evo_metrics.APE(relation)
    try:
        calc.process_data((ref, traj))
    except evo_metrics.MetricsException as err:
        raise MetricError(f'{kind}: {err}') from None
    stats = calc.get_all_statistics()
    return MetricResult(kind, float(stats['rmse']), 'm', len(assoc.ref_index),
                        assoc.n_missing, assoc.n_unmatched, 0,
                        {k: float(v) for k, v in stats.items()})


@dataclass(frozen=True)
class _EvoMetric:
    """An evo metric of ``est`` aligned to the ground truth by ``align``."""

    name: ClassVar[str]
    unit: ClassVar[str] = 'm'
    needs_ground_truth: ClassVar[bool] = True
    align: str = ''
    max_diff_ms: float = 1.0

    def check(self, ref: Reference) -> None:
        ref.ground_truth()

    def score(self, ref: Reference, est: Trajectory) -> MetricResult:
        return evo_error(self.name, ref.ground_truth(), est, align=self.align,
                         max_diff_ns=ns(self.max_diff_ms), **self._options())

    def _options(self) -> dict:
        return {}


@dataclass(frozen=True)
class Rpe(_EvoMetric):
    """``rpe``: relative pose error of poses ``delta`` frames (or metres) apart."""

    name: ClassVar[str] = 'rpe'
    delta: float = 1.0
    delta_unit: str = 'frames'

    def _options(self) -> dict:
        return {'delta': self.delta, 'delta_unit': self.delta_unit}


@dataclass(frozen=True)
class Ape(_EvoMetric):
    """``ape``: absolute pose error once aligned (by default, the first poses made equal)."""

    name: ClassVar[str] = 'ape'
