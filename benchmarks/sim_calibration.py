"""How close are simulated HDL-64E scans to real ones? (issue 28)

Real scans: six consecutive HDL-64E sweeps of SemanticKITTI that Patchwork++ keeps as test data
(``data/00000[0-5].bin`` of github.com/url-kaist/patchwork-plusplus, KITTI's x y z intensity
float32 layout). They are read from ``--real DIR``, or downloaded once into ``--cache``; they are
never part of this repository. Their motion (the "truth" of the real pairs) is a fine GICP chain
(0.1 m voxels, 0.5 m correspondences) between consecutive scans; on the simulated ones, whose
truth is known, the same chain is within the figure printed as ``reference error``.

Simulated scans: ``lidartune simulate``'s HDL-64E along that same motion (urban, seeds 1-3).

Statistics, each as the Wasserstein-1 distance between the real and the simulated distribution
(scipy.stats.wasserstein_distance), pooled over the six scans:

- range [m] of every return; elevation [deg] of every return (the ring pattern);
- local planarity (l2 - l3) / l1 and |n_z| (normal verticality) of 12-neighbourhoods on 0.2 m
  voxels;
- registration difficulty, as |error_sim - error_real| [m]: point-to-point ICP (small_gicp,
  0.5 m voxels, 2 m correspondences, KISS-ICP's kind) from identity on the pairs (0, k),
  k = 1..5 (0.7 to 3.6 m apart), and KISS-ICP with its defaults (deskew off) scan to scan.

And the transfer: KISS-ICP tuned (TPE) on the simulated sweeps, its error on the real ones.

    python benchmarks/sim_calibration.py [--real DIR] [--json OUT.json]
"""

import argparse
import json
import tempfile
import urllib.request
from pathlib import Path

import numpy as np
import small_gicp
from scipy.spatial import cKDTree
from scipy.stats import wasserstein_distance

from lidartune_ros.data import pointcloud
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.data.trajectory import Trajectory, write_kitti
from lidartune_ros.pipelines.kiss_icp import PIPELINE
from lidartune_ros.pipelines.target import replay_in_process
from lidartune_ros.simulate import simulate
from lidartune_ros.simulate.motion import KITTI_TR

URL = 'https://raw.githubusercontent.com/url-kaist/patchwork-plusplus/master/data/{:06d}.bin'
N_SCANS = 6
CACHE = Path.home() / '.cache' / 'lidartune' / 'real_scans'


def real_scans(folder: Path | None, cache: Path) -> list[np.ndarray]:
    """The six real sweeps as (N, 3) float64, from ``folder`` or downloaded into ``cache``."""
    if folder is None:
        cache.mkdir(parents=True, exist_ok=True)
        for i in range(N_SCANS):
            path = cache / f'{i:06d}.bin'
            if not path.is_file():
                urllib.request.urlretrieve(URL.format(i), path)
        folder = cache
    return [np.fromfile(folder / f'{i:06d}.bin', dtype='<f4').reshape(-1, 4)[:, :3]
            .astype(np.float64) for i in range(N_SCANS)]


def register(target: np.ndarray, source: np.ndarray, kind: str, voxel: float,
             max_distance: float, guess: np.ndarray | None = None) -> np.ndarray:
    result = small_gicp.align(target, source, init_T_target_source=np.eye(4) if guess is None
                              else guess, registration_type=kind,
                              downsampling_resolution=voxel,
                              max_correspondence_distance=max_distance, num_threads=2)
    return result.T_target_source


def reference_motion(scans: list[np.ndarray]) -> np.ndarray:
    """Poses of every scan in the first one's frame, by a fine GICP chain."""
    poses = [np.eye(4)]
    for prev, cur in zip(scans, scans[1:]):
        coarse = register(prev, cur, 'GICP', 0.5, 2.0)
        poses.append(poses[-1] @ register(prev, cur, 'GICP', 0.1, 0.5, coarse))
    return np.array(poses)


def features(xyz: np.ndarray) -> dict[str, np.ndarray]:
    """Per-return range and elevation; per-voxel planarity and normal verticality."""
    r = np.linalg.norm(xyz, axis=1)
    xyz, r = xyz[r > 1.0], r[r > 1.0]
    down = np.asarray(small_gicp.voxelgrid_sampling(xyz, 0.2).points())[:, :3]
    _, idx = cKDTree(down).query(down, k=12)
    nb = down[idx] - down[idx].mean(axis=1, keepdims=True)
    eigval, eigvec = np.linalg.eigh(np.einsum('nki,nkj->nij', nb, nb) / 12)
    l3, l2, l1 = eigval[:, 0], eigval[:, 1], eigval[:, 2]
    return {'range_m': r, 'elevation_deg': np.degrees(np.arcsin(xyz[:, 2] / r)),
            'planarity': (l2 - l3) / np.maximum(l1, 1e-12),
            'normal_z': np.abs(eigvec[:, 2, 0])}


def pair_errors(scans: list[np.ndarray], truth: np.ndarray) -> np.ndarray:
    """Translation error [m] of point-to-point ICP from identity on the pairs (0, k)."""
    return np.array([np.linalg.norm((np.linalg.inv(truth[k]) @ register(
        scans[0], scans[k], 'ICP', 0.5, 2.0))[:3, 3]) for k in range(1, len(scans))])


def kiss_errors(scans: list[np.ndarray], truth: np.ndarray,
                values: dict | None = None) -> np.ndarray:
    """Translation error [m] of each KISS-ICP step (its defaults but ``values``, deskew off)."""
    clouds = [np.rec.fromarrays(xyz.T.astype(np.float32), names='x,y,z') for xyz in scans]
    seq = Sequence('scans', np.arange(len(scans)) * 100_000_000, clouds)  # float32: lossless
    poses = replay_in_process(PIPELINE, seq, {'data.deskew': False, **(values or {})}
                              ).trajectory.poses
    est = np.linalg.inv(poses[:-1]) @ poses[1:]
    true = np.linalg.inv(truth[:-1]) @ truth[1:]
    return np.linalg.norm((np.linalg.inv(true) @ est)[:, :3, 3], axis=1)


def transfer(sims: list[tuple[list[np.ndarray], np.ndarray]], real: list[np.ndarray],
             truth: np.ndarray, n_trials: int) -> dict[str, float]:
    """Tune KISS-ICP (TPE, seed 0) on the simulated sweeps, then run the defaults and the
    tuned set on the real ones: what tuning in simulation does to the real error."""
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)

    def error(values, sets):
        return float(np.mean([np.mean(kiss_errors(scans, t, values)) for scans, t in sets]))

    def objective(trial):
        return error({'mapping.voxel_size': trial.suggest_float('mapping.voxel_size', 0.2, 3.0),
                      'adaptive_threshold.initial_threshold': trial.suggest_float(
                          'adaptive_threshold.initial_threshold', 0.1, 5.0),
                      'mapping.max_points_per_voxel': trial.suggest_int(
                          'mapping.max_points_per_voxel', 1, 50)}, sims)
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=0))
    study.enqueue_trial({'mapping.voxel_size': 1.0, 'adaptive_threshold.initial_threshold': 2.0,
                         'mapping.max_points_per_voxel': 20})  # the defaults first
    study.optimize(objective, n_trials=n_trials)
    return {'sim_default_m': study.trials[0].value, 'sim_tuned_m': study.best_value,
            'real_default_m': error(None, [(real, truth)]),
            'real_tuned_m': error(study.best_params, [(real, truth)])}


def simulated(truth: np.ndarray, seed: int, folder: Path) -> tuple[list[np.ndarray], np.ndarray]:
    """HDL-64E urban sweeps ending at the poses ``truth`` (LiDAR, in the first one's frame),
    and their true poses: the path gets one step more at both ends (a sweep spans one)."""
    path = folder / 'poses.txt'
    before = truth[0] @ np.linalg.inv(truth[1])
    after = truth[-1] @ np.linalg.inv(truth[-2]) @ truth[-1]
    velo = np.concatenate([[before], truth, [after]])
    cam = KITTI_TR @ velo @ np.linalg.inv(KITTI_TR)
    write_kitti(path, Trajectory(np.arange(len(velo)) * 100_000_000, cam))
    seq = simulate('hdl64', 'urban', len(truth), trajectory=path, seed=seed)
    gt = np.linalg.inv(seq.gt.poses[0]) @ seq.gt.poses
    return [pointcloud.xyz(c) for c in seq.clouds], gt


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--real', type=Path, help='folder of 000000.bin .. 000005.bin')
    parser.add_argument('--cache', type=Path, default=CACHE)
    parser.add_argument('--seeds', type=int, nargs='+', default=[1, 2, 3])
    parser.add_argument('--trials', type=int, default=24, help='for the transfer test')
    parser.add_argument('--json', type=Path, help='write the figures here too')
    args = parser.parse_args()
    real = real_scans(args.real, args.cache)
    truth = reference_motion(real)
    steps = np.linalg.norm(np.diff(truth[:, :3, 3], axis=0), axis=1)
    print(f'real: {len(real)} HDL-64E sweeps, {np.mean([len(s) for s in real]):.0f} returns '
          f'each, {steps.mean():.2f} m per sweep')
    real_f = [features(s) for s in real]
    stats = {k: np.concatenate([f[k] for f in real_f]) for k in real_f[0]}
    out = {'real': {'pair_icp_m': pair_errors(real, truth).tolist(),
                    'kiss_step_m': kiss_errors(real, truth).tolist(),
                    'returns': float(np.mean([len(s) for s in real]))}, 'sim': []}
    sims = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            sim, sim_truth = simulated(truth, seed, Path(tmp))
            sims.append((sim, sim_truth))
            sim_f = [features(s) for s in sim]
            row = {'seed': seed, 'returns': float(np.mean([len(s) for s in sim])),
                   'reference_error_m': float(np.abs(
                       reference_motion(sim)[:, :3, 3] - sim_truth[:, :3, 3]).max()),
                   'pair_icp_m': pair_errors(sim, sim_truth).tolist(),
                   'kiss_step_m': kiss_errors(sim, sim_truth).tolist()}
            for key in stats:
                row[f'w1_{key}'] = float(wasserstein_distance(
                    stats[key], np.concatenate([f[key] for f in sim_f])))
            out['sim'].append(row)
    rows = out['sim']

    def mean(key):
        return float(np.mean([r[key] for r in rows]))
    print(f'simulated: seeds {args.seeds}, {mean("returns"):.0f} returns per sweep; the '
          f'reference chain is within {max(r["reference_error_m"] for r in rows):.3f} m of the '
          f'truth on them')
    print('| statistic | distance to the real scans |\n|---|---:|')
    for key, unit in (('range_m', 'm'), ('elevation_deg', 'deg'), ('planarity', ''),
                      ('normal_z', '')):
        print(f'| {key} | W1 {mean("w1_" + key):.3f} {unit} |')
    for key, label in (('pair_icp_m', 'ICP from identity, pairs (0, k)'),
                       ('kiss_step_m', 'KISS-ICP scan to scan')):
        sim_err = np.mean([np.mean(r[key]) for r in rows])
        real_err = float(np.mean(out['real'][key]))
        print(f'| {label}: mean error real {real_err:.3f} m, sim {sim_err:.3f} m '
              f'| {abs(sim_err - real_err):.3f} m |')
        out[f'distance_{key}'] = abs(sim_err - real_err)
    out.update({f'distance_w1_{k}': mean('w1_' + k) for k in stats})
    moved = transfer(sims, real, truth, args.trials)
    out['transfer'] = moved

    def change(key):
        return 100 * (moved[f'{key}_tuned_m'] - moved[f'{key}_default_m']) / moved[
            f'{key}_default_m']
    print(f'transfer: {args.trials} TPE trials on the simulated sweeps (KISS-ICP voxel size, '
          f'initial threshold, points per voxel): sim {moved["sim_default_m"]:.3f} -> '
          f'{moved["sim_tuned_m"]:.3f} m ({change("sim"):+.0f} %), real '
          f'{moved["real_default_m"]:.3f} -> {moved["real_tuned_m"]:.3f} m '
          f'({change("real"):+.0f} %) per step')
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))


if __name__ == '__main__':
    main()
