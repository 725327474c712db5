"""LiDAR data augmentation (Koide et al. 2021, plus safer large perturbations).

Pure functions of an ``np.random.Generator``: range noise along each ray, reversed frame
order (:mod:`.reversal`), the optional point dropout, azimuth sector erasing, beam
decimation, range cap and crop box, and one of four models (``augmentation.model``):

- ``paper``: a random rigid transform per frame (cloud' = T * cloud, GT' = GT * T^-1).
- ``smooth``: a band-limited random SE(3) trajectory delta(t) (knots every
  ``smooth_period_s`` with the paper's magnitudes, a cubic spline between), applied to each
  point at its own time and inverted at the scan's stamp in the ground truth: the perturbed
  sensor path is smooth, so a deskew's constant-velocity model still holds.
- ``domain``: no rigid perturbation; each copy is another sensor domain, drawn once per copy:
  beam decimation (every 2nd ring), point dropout up to 50 %, a range cap at 30-100 % of the
  sequence's reach and up to two occluded sectors.
- ``degenerate``: no rigid perturbation; each copy is a geometrically degenerate version of
  the scene, by a crop box in the LiDAR frame drawn once per copy: even copies keep only
  |x| <= 12-20 m (structure beside the path, little ahead: a corridor), odd copies only
  |y| <= 6-10 m (the road without what lines it: an open road).

A copy's scans are made when they are read (:class:`PerturbedClouds`).

An IMU stream rides along: the rigid perturbation acts on the clouds only (a jitter of the
LiDAR-IMU extrinsic, frame by frame), ``imu_noise_scale`` adds IMU white noise, and a
reversed copy plays the IMU backwards with its scans.
"""

from collections.abc import Callable
from dataclasses import replace

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from lidartune_ros.config.schema import AugmentConfig
from lidartune_ros.data import point_time, pointcloud
from lidartune_ros.data.clouds import Clouds, LazyClouds, sweep_spans_ns
from lidartune_ros.data.imu import IMU_MODELS
from lidartune_ros.data.reversal import reverse
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.errors import ConfigError


def random_direction(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def random_transforms(rng: np.random.Generator, n: int, trans_sigma: float,
                      rot_sigma_deg: float) -> np.ndarray:
    """(n, 4, 4): translation norm ~ N(0, sigma), rotation angle ~ N(0, sigma_deg)."""
    out = np.tile(np.eye(4), (n, 1, 1))
    angles = np.radians(rng.normal(0.0, rot_sigma_deg, n))
    out[:, :3, :3] = Rotation.from_rotvec(random_direction(rng, n) * angles[:, None]).as_matrix()
    out[:, :3, 3] = random_direction(rng, n) * rng.normal(0.0, trans_sigma, n)[:, None]
    return out


def add_range_noise(xyz: np.ndarray, rng: np.random.Generator, sigma: float) -> np.ndarray:
    """Move each point (columns of a 3 x N array) along its ray by r ~ N(0, sigma)."""
    x, y, z = xyz
    norm = np.sqrt(x * x + y * y + z * z)
    noise = rng.standard_normal(len(norm), dtype=xyz.dtype)
    noise *= sigma
    scale = np.divide(noise, norm, out=np.zeros_like(norm), where=norm > 0)
    scale += 1
    return xyz * scale


def transform_points(xyz: np.ndarray, transform: np.ndarray) -> np.ndarray:
    """``R @ p + t`` for the columns of a 3 x N array, in its dtype and without BLAS
    (whose kernels round differently by memory alignment: not reproducible)."""
    rot, trans = transform[:3, :3].astype(xyz.dtype), transform[:3, 3].astype(xyz.dtype)
    x, y, z = xyz
    return np.stack([x * rot[i, 0] + y * rot[i, 1] + z * rot[i, 2] + trans[i]
                     for i in range(3)])


def columns(points: np.ndarray) -> np.ndarray:
    """x, y, z of a structured cloud as a contiguous 3 x N array in the cloud's float type."""
    dtype = np.result_type(*(points.dtype.fields[n][0] for n in 'xyz'))
    return np.stack([points['x'], points['y'], points['z']]).astype(dtype, copy=False)


def keep_mask(points: np.ndarray, xyz: np.ndarray, cfg: AugmentConfig,
              rng: np.random.Generator) -> np.ndarray:
    """Points (``xyz`` 3 x N) that survive dropout, sector erasing, beam decimation, the
    range cap and the crop box."""
    keep = np.ones(len(points), bool)
    if cfg.dropout:
        keep &= rng.random(len(points)) >= cfg.dropout
    if cfg.erase_sectors:
        azimuth = np.degrees(np.arctan2(xyz[1], xyz[0])) % 360.0
        for start in rng.uniform(0.0, 360.0, cfg.erase_sectors):
            keep &= (azimuth - start) % 360.0 >= cfg.erase_sector_deg
    if cfg.keep_every_ring > 1 and 'ring' in (points.dtype.names or ()):
        keep &= points['ring'] % cfg.keep_every_ring == 0
    if cfg.max_range:
        keep &= np.sqrt((xyz * xyz).sum(axis=0)) <= cfg.max_range
    if cfg.crop_along_m:
        keep &= np.abs(xyz[0]) <= cfg.crop_along_m
    if cfg.crop_lateral_m:
        keep &= np.abs(xyz[1]) <= cfg.crop_lateral_m
    return keep


BIN_NS = 2_000_000  # smooth: points within 2 ms share one transform (< 1 mm apart)


class SmoothPerturbation:
    """delta(t): a cubic spline through random rigid transforms every ``period_s`` (the
    paper's magnitudes at the knots), over ``[first_ns, last_ns]`` and a margin."""

    def __init__(self, rng: np.random.Generator, first_ns: int, last_ns: int,
                 period_s: float, trans_sigma: float, rot_sigma_deg: float) -> None:
        period_ns = period_s * 1e9
        knots = first_ns + period_ns * np.arange(-2, (last_ns - first_ns) / period_ns + 3)
        transforms = random_transforms(rng, len(knots), trans_sigma, rot_sigma_deg)
        rotvecs = Rotation.from_matrix(transforms[:, :3, :3]).as_rotvec()
        self.first_ns = first_ns
        self.spline = CubicSpline((knots - first_ns) * 1e-9,
                                  np.hstack([rotvecs, transforms[:, :3, 3]]), axis=0)

    def at(self, stamps_ns: np.ndarray) -> np.ndarray:
        """(n, 4, 4) delta at ``stamps_ns``."""
        values = self.spline((np.asarray(stamps_ns, np.int64) - self.first_ns) * 1e-9)
        out = np.tile(np.eye(4), (len(values), 1, 1))
        out[:, :3, :3] = Rotation.from_rotvec(values[:, :3]).as_matrix()
        out[:, :3, 3] = values[:, 3:]
        return out


def move_at_times(xyz: np.ndarray, times_ns: np.ndarray,
                  transforms_at: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """Each point (columns of ``xyz``) moved by the transform at its time, binned by
    ``BIN_NS``."""
    bins, inverse = np.unique(times_ns // BIN_NS, return_inverse=True)
    order = np.argsort(inverse, kind='stable')
    out = np.empty_like(xyz)
    start = 0
    for transform, count in zip(transforms_at(bins * BIN_NS + BIN_NS // 2),
                                np.bincount(inverse, minlength=len(bins))):
        chunk = order[start:start + count]
        out[:, chunk] = transform_points(xyz[:, chunk], transform)
        start += count
    return out


def perturb_scan(cloud: np.ndarray, transform: np.ndarray | Callable[[np.ndarray], np.ndarray],
                 cfg: AugmentConfig, rng: np.random.Generator, stamp_ns: int = 0) -> np.ndarray:
    """One scan: point removal, range noise, then the frame's rigid transform, or (a
    function of time) each point's at its own time (none usable: the scan's stamp)."""
    xyz = columns(cloud)
    keep = keep_mask(cloud, xyz, cfg, rng)
    if not keep.all():
        cloud, xyz = cloud[keep], xyz[:, keep]
    xyz = add_range_noise(xyz, rng, cfg.range_noise)
    if callable(transform):
        times = point_time.absolute_times_ns(point_time.point_times(cloud, stamp_ns)[0],
                                             stamp_ns)
        moved = move_at_times(xyz, times if len(times) else np.full(len(cloud), stamp_ns),
                              transform)
    else:
        moved = transform_points(xyz, transform)
    return pointcloud.with_xyz(cloud, moved.T)


class PerturbedClouds(LazyClouds):
    """An augmented copy's scans: scan ``i`` of copy ``key`` is the same in every trial and
    every worker (its generator is seeded by the key and ``i``). ``transforms``: one per
    scan, or a :class:`SmoothPerturbation` evaluated at each point's time."""

    def __init__(self, base: Clouds, cfg: AugmentConfig, key: list[int],
                 transforms: np.ndarray | SmoothPerturbation,
                 stamps_ns: np.ndarray | None = None) -> None:
        super().__init__(base)
        self.cfg, self.key, self.transforms, self.stamps_ns = cfg, key, transforms, stamps_ns

    def make(self, index: int) -> np.ndarray:
        rng = np.random.default_rng([*self.key, index])
        if isinstance(self.transforms, SmoothPerturbation):
            return perturb_scan(self.base[index], self.transforms.at, self.cfg, rng,
                                int(self.stamps_ns[index]))
        return perturb_scan(self.base[index], self.transforms[index], self.cfg, rng)

    @property
    def sweeps_ns(self) -> np.ndarray:
        """The base's sweep spans: perturbing changes no sweep's length."""
        return sweep_spans_ns(self.base)


def domain_config(seq: Sequence, cfg: AugmentConfig, rng: np.random.Generator
                  ) -> AugmentConfig:
    """The ``domain`` model's sensor for one copy: fewer beams, sparser returns, a shorter
    reach, occluded sectors (the config's own removals are the least it takes)."""
    reach = 0.0
    if len(seq):
        first = columns(seq.clouds[0])
        reach = float(np.percentile(np.sqrt((first * first).sum(axis=0)), 99))
    return replace(cfg, trans_noise=0.0, rot_noise_deg=0.0,
                   keep_every_ring=max(cfg.keep_every_ring, int(rng.integers(1, 3))),
                   dropout=max(cfg.dropout, float(rng.uniform(0.0, 0.5))),
                   max_range=float(rng.uniform(0.3, 1.0)) * reach,
                   erase_sectors=max(cfg.erase_sectors, int(rng.integers(0, 3))),
                   erase_sector_deg=float(rng.uniform(30.0, 60.0)))


def degenerate_config(cfg: AugmentConfig, rng: np.random.Generator, copy: int
                      ) -> AugmentConfig:
    """The ``degenerate`` model's crop for copy ``copy``: ahead and behind cut (even), or
    the sides (odd); the config's own crops are the least it takes."""
    name, low, high = ('crop_along_m', 12.0, 20.0) if copy % 2 == 0 else \
        ('crop_lateral_m', 6.0, 10.0)
    crop, own = float(rng.uniform(low, high)), getattr(cfg, name)
    return replace(cfg, trans_noise=0.0, rot_noise_deg=0.0,
                   **{name: min(crop, own) if own else crop})


def perturb(seq: Sequence, cfg: AugmentConfig, copy: int) -> Sequence:
    """Copy ``copy``: range noise, point removal and the model's rigid perturbation
    (GT' = GT * T^-1 at each scan's stamp); IMU white noise when ``imu_noise_scale`` asks."""
    key = [cfg.seed, copy, *seq.name.encode()]
    rng = np.random.default_rng(key)
    stamps = seq.stamps_ns
    if cfg.model == 'smooth' and len(seq):
        transforms = SmoothPerturbation(rng, int(stamps[0]) - int(np.max(
            sweep_spans_ns(seq.clouds), initial=0)), int(stamps[-1]), cfg.smooth_period_s,
            cfg.trans_noise, cfg.rot_noise_deg)
        at_stamps = None if seq.gt is None else transforms.at(seq.gt.stamps_ns)
    else:
        if cfg.model == 'domain':
            cfg = domain_config(seq, cfg, rng)
        elif cfg.model == 'degenerate':
            cfg = degenerate_config(cfg, rng, copy)
        transforms = at_stamps = random_transforms(rng, len(seq), cfg.trans_noise,
                                                   cfg.rot_noise_deg)
    gt = None if seq.gt is None else Trajectory(seq.gt.stamps_ns,
                                                seq.gt.poses @ np.linalg.inv(at_stamps))
    imu = seq.imu
    if imu is not None and cfg.imu_noise_scale > 0:
        gyro, accel = IMU_MODELS['consumer-mems'].white_sigmas(imu.rate_hz)
        imu = imu.with_noise(rng, cfg.imu_noise_scale * gyro, cfg.imu_noise_scale * accel)
    return replace(seq, clouds=PerturbedClouds(seq.clouds, cfg, key, transforms, stamps),
                   gt=gt, imu=imu)


def augmented_copy(seq: Sequence, cfg: AugmentConfig, copy: int) -> Sequence:
    """Copy ``copy`` of ``seq``: deterministic per (sequence name, copy, seed, scan)."""
    if not 0 <= copy < cfg.copies:
        raise ConfigError(f'augmentation copy {copy} is outside 0..{cfg.copies - 1}')
    reversed_ = cfg.is_reversed(copy)
    # Reverse first: a reversed sweep's truth is re-sampled a sweep earlier, which must be
    # done on the unperturbed truth (re-sampling GT * T^-1 would mix two frames' T).
    out = perturb(reverse(seq) if reversed_ else seq, cfg, copy)
    return replace(out, name=f'{seq.name}_aug{copy}' + ('_rev' if reversed_ else ''))


def augmented_copies(seq: Sequence, cfg: AugmentConfig) -> list[Sequence]:
    return [augmented_copy(seq, cfg, i) for i in range(cfg.copies)]
