"""Issue 9: frames replayed until within 2 % of the unpruned study's best, pruned vs unpruned.

Same sampler seed, same space and training runs (one simulated sequence + 3 augmented
copies); each run is one pruning step.

    python benchmarks/pruning.py [--trials 24] [--pruner median]
"""

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import optuna
import yaml

from lidartune_ros.data.bag_writer import write_sequence
from lidartune_ros.ros.environment import apply_ros_environment
from lidartune_ros.simulate import simulate

FRAMES = 40


def run_study(tmp: Path, bag: Path, pruner: str, n_trials: int) -> optuna.Study:
    cfg = {'study': {'name': f'prune_{pruner}', 'n_trials': n_trials, 'pruner': pruner,
                     'sampler': {'type': 'tpe', 'seed': 0, 'n_startup_trials': 8}},
           'target': {'node': '/kiss_icp_node',
                      'command': ['lidartune', 'kiss-icp-node', '--ros-args', '-r',
                                  'pointcloud_topic:=/points', '-p',
                                  'registration.max_num_threads:=1']},
           'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.3, 'high': 3.0},
                          'adaptive_threshold.initial_threshold': {
                              'type': 'float', 'low': 0.3, 'high': 6.0, 'log': True}},
           'data': {'train': [str(bag)]}, 'augmentation': {'copies': 3, 'seed': 0},
           'objective': {'metric': 'kitti', 'lengths': [10, 20]}}
    config = tmp / f'{pruner}.yaml'
    config.write_text(yaml.safe_dump(cfg))
    out = tmp / pruner
    subprocess.run([str(Path(sys.executable).parent / 'lidartune'), 'tune', str(config),
                    '--out', str(out)], check=True, capture_output=True)
    return optuna.load_study(study_name=f'prune_{pruner}',
                             storage=f'sqlite:///{out / "study.db"}')


def frames_until(study: optuna.Study, target: float) -> int | None:
    """Frames replayed until a completed trial's value is <= target."""
    frames = 0
    for trial in sorted(study.trials, key=lambda t: t.number):
        frames += FRAMES * sum(1 for k in trial.user_attrs if k.startswith('seq.'))
        if trial.state == optuna.trial.TrialState.COMPLETE and trial.value <= target:
            return frames
    return None


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--trials', type=int, default=24)
    parser.add_argument('--pruner', default='median', choices=['median', 'wilcoxon'])
    args = parser.parse_args()
    apply_ros_environment(63)
    tmp = Path(tempfile.mkdtemp())
    bag = write_sequence(tmp / 'bag', simulate('vlp16', 'urban', FRAMES, seed=9))
    plain = run_study(tmp, bag, 'none', args.trials)
    pruned = run_study(tmp, bag, args.pruner, args.trials)
    target = plain.best_value * 1.02
    base, fast = frames_until(plain, target), frames_until(pruned, target)
    n_pruned = len(pruned.get_trials(states=(optuna.trial.TrialState.PRUNED,)))
    print(f'unpruned best {plain.best_value:.4f}; {args.pruner}: best {pruned.best_value:.4f},'
          f' {n_pruned} of {args.trials} trials pruned')
    if fast is None:
        print(f'{args.pruner} never came within 2 % of the unpruned best in {args.trials} trials')
    else:
        print(f'frames replayed to within 2 % of the unpruned best: unpruned {base}, '
              f'{args.pruner} {fast} -> {fast / base:.0%} (goal <= 60 %)')


if __name__ == '__main__':
    main()
