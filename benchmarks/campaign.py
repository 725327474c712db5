"""A long experiment whose whole state lives in the repository: the paper's Table I/II at the
paper's scale, advanced a budget at a time by the real tuner (``lidartune tune``).

    python benchmarks/campaign.py init NAME --protocol FILE.yaml
    python benchmarks/campaign.py advance NAME --budget-min M [--workers N]
    python benchmarks/campaign.py status NAME [--json]
    python benchmarks/campaign.py table NAME

``benchmarks/campaigns/NAME/`` holds the protocol, one Optuna journal per arm (append-only
text), the bags' fingerprints, the wall time spent per arm and each evaluated arm's
results. Bags are not kept there: every ``advance`` regenerates them (the simulator is seeded)
with the ``lidartune_ros`` of the protocol's ``generator`` commit (``git archive``, so later
changes to the simulator leave the campaign's data as it was) into a cache outside the
repository (``$LIDARTUNE_CAMPAIGN_CACHE``, default ``~/.cache/lidartune/campaigns``), and stops
before any trial when a bag's sweeps differ from their fingerprints (:func:`bag_fingerprint`).

An arm is one study: train on the protocol's train sequences (with ``copies`` augmented copies
each), ``trials`` trials, trial 0 the node's defaults (the baseline); an arm's own ``seed`` and
``pruner`` override the protocol's. ``advance`` runs the arms in order with ``lidartune tune
--timeout-min`` (no trial starts after the budget; the running one finishes); a trial killed
mid-way is drawn again on the next ``advance`` (with one worker the sampler is seeded by the
count of trials done: the same values); one the tuner failed (a node that stopped answering) is
replaced by one more. An arm whose trials are all complete is evaluated once (its best and its
baseline on every train and test sequence, the tuner's final evaluation) and its results are
copied into the campaign.
"""

import argparse
import hashlib
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np
import optuna
import yaml

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGNS = Path(os.environ.get('LIDARTUNE_CAMPAIGNS', ROOT / 'benchmarks' / 'campaigns'))
CACHE = Path(os.environ.get('LIDARTUNE_CAMPAIGN_CACHE',
                            Path.home() / '.cache' / 'lidartune' / 'campaigns'))
SITTING_MIN = 150  # what one sitting gives a campaign, for the estimate in ``status``
NODE = ['lidartune', 'kiss-icp-node', '--ros-args', '-r', 'pointcloud_topic:=/points',
        '-p', 'registration.max_num_threads:=1']


class CampaignError(Exception):
    """One line for the user: what is wrong, where, and how to fix it."""


def _dir(name: str) -> Path:
    return CAMPAIGNS / name


def protocol(name: str) -> dict:
    path = _dir(name) / 'protocol.yaml'
    if not path.is_file():
        raise CampaignError(f'no campaign {name!r} ({path}): run init first')
    return yaml.safe_load(path.read_text())


def check_protocol(proto: dict) -> None:
    for key in ('generator', 'sensor', 'sequences', 'train', 'test', 'arms', 'space', 'seed',
                'lengths'):
        if key not in proto:
            raise CampaignError(f'protocol: {key} is missing')
    unknown = [s for s in [*proto['train'], *proto['test']] if s not in proto['sequences']]
    if unknown:
        raise CampaignError(f'protocol: train/test name sequences not in sequences: {unknown}')
    for arm, spec in proto['arms'].items():
        if int(spec.get('trials', 0)) < 1:
            raise CampaignError(f'protocol: arms.{arm}.trials must be >= 1')


def init(name: str, protocol_file: Path) -> None:
    here = _dir(name)
    if (here / 'protocol.yaml').exists():
        raise CampaignError(f'campaign {name!r} exists ({here}); pick another name')
    proto = yaml.safe_load(protocol_file.read_text())
    if proto.get('generator', {}).get('commit') in (None, 'HEAD'):
        commit = subprocess.run(['git', '-C', str(ROOT), 'rev-parse', 'HEAD'], check=True,
                                capture_output=True, text=True).stdout.strip()
        proto['generator'] = {'commit': commit}
    check_protocol(proto)
    here.mkdir(parents=True)
    (here / 'protocol.yaml').write_text(yaml.safe_dump(proto, sort_keys=False))
    print(f'campaign {name}: {here / "protocol.yaml"}')


# -- data ---------------------------------------------------------------------------------
def generator(commit: str) -> Path:
    """The ``lidartune_ros`` package of ``commit``, unpacked once into the cache.

    Unpacked beside its place and renamed into it, so campaigns started together that share
    a generator never see a half-unpacked one.
    """
    where = CACHE / 'generators' / commit
    if not (where / 'lidartune_ros').is_dir():
        archive = subprocess.run(['git', '-C', str(ROOT), 'archive', commit, 'lidartune_ros'],
                                 capture_output=True)
        if archive.returncode:
            raise CampaignError(f'generator commit {commit} is not in this repository: '
                                f'{archive.stderr.decode().strip()}')
        where.parent.mkdir(parents=True, exist_ok=True)
        unpacked = Path(tempfile.mkdtemp(prefix=f'.{commit}.', dir=where.parent))
        with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
            tar.extractall(unpacked, filter='data')
        try:
            unpacked.rename(where)
        except OSError:  # another campaign unpacked it first, or a real failure
            shutil.rmtree(unpacked)
            if not (where / 'lidartune_ros').is_dir():
                raise
    return where


# A bag's fingerprint: per sweep its stamp, point count and mean point, and a digest of its
# messages. Compared with a tolerance, not byte for byte: NumPy's float32 sines take each CPU's
# own SIMD path, so sweeps made on another machine differ in their last bits (up to 0.5 mm at a
# few hundred points a sweep without AVX2, a few intensities with AVX-512; a ray grazing an
# edge hits on one and misses on the other: one point of 26,729 in a KITTI 06 sweep made with
# AVX2 only), and the sqlite file's bytes change with the writer's version.
MEAN_TOLERANCE_M = 1e-3
COUNT_TOLERANCE = 5e-4  # of a sweep's points
FARTHEST_M = 130.0  # a point's farthest from its sweep's mean (max range 120 m)


def bag_fingerprint(bag: Path) -> dict:
    """``sha256`` of the bag's messages (topic, stamp, bytes) and ``sweeps``: [stamp, count,
    mean x, y, z] of each point cloud."""
    from rosbags.highlevel import AnyReader

    from lidartune_ros.data.pointcloud import cloud_to_array
    sha, sweeps = hashlib.sha256(), []
    with AnyReader([bag]) as reader:
        for conn, stamp, raw in reader.messages():
            sha.update(f'{conn.topic} {stamp} '.encode())
            sha.update(raw)
            if conn.msgtype == 'sensor_msgs/msg/PointCloud2':
                points = cloud_to_array(reader.deserialize(raw, conn.msgtype))
                xyz = np.stack([points[a].astype(np.float64) for a in 'xyz'], axis=1)
                mean = xyz.mean(axis=0) if len(xyz) else np.zeros(3)
                sweeps.append([stamp, len(points), *(round(float(m), 5) for m in mean)])
    return {'sha256': sha.hexdigest(), 'sweeps': sweeps}


def fingerprint_change(new: dict, kept: dict) -> str | None:
    """Where ``new`` differs from ``kept`` beyond another machine's rounding; None if not."""
    if new['sha256'] == kept['sha256']:
        return None
    if len(new['sweeps']) != len(kept['sweeps']):
        return f'{len(new["sweeps"])} sweeps, not {len(kept["sweeps"])}'
    for (stamp, count, *mean), (stamp0, count0, *mean0) in zip(new['sweeps'], kept['sweeps']):
        extra = abs(count - count0)  # points hit on one CPU, missed on the other
        if stamp != stamp0 or extra > COUNT_TOLERANCE * count0 or \
                np.abs(np.subtract(mean, mean0)).max() > \
                MEAN_TOLERANCE_M + extra * FARTHEST_M / max(count0, 1):
            return f'sweep at {stamp} ns: {count} points, mean {mean} (kept: {stamp0} ns, ' \
                f'{count0} points, mean {mean0})'
    return None


def make_bags(name: str, proto: dict) -> dict[str, Path]:
    """Every sequence's bag, made by the generator commit; refused when its sweeps differ
    from the fingerprints kept in the campaign."""
    source = generator(proto['generator']['commit'])
    bags_dir = CACHE / name / 'bags'
    digests_file = _dir(name) / 'digests.json'
    digests = json.loads(digests_file.read_text()) if digests_file.exists() else {}
    bags = {}
    for seq, spec in proto['sequences'].items():
        bag = bags_dir / seq
        if not bag.exists():
            tmp = bags_dir / '.partial' / seq  # its name is the sequence's
            shutil.rmtree(tmp, ignore_errors=True)
            cmd = [sys.executable, '-m', 'lidartune_ros', 'simulate', str(tmp),
                   '--sensor', proto['sensor'], '--scene', spec.get('scene', 'urban'),
                   '--frames', str(spec['frames']), '--seed', str(spec.get('seed', 0))]
            if spec.get('trajectory'):
                cmd += ['--trajectory', str(_trajectory(spec['trajectory'])),
                        '--start', str(spec.get('start', 0))]
            tmp.parent.mkdir(parents=True, exist_ok=True)
            # run from the generator's folder: ``-m`` puts the working directory before
            # PYTHONPATH, and a checkout's own lidartune_ros would be imported instead
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, cwd=source,
                           env={**os.environ, 'PYTHONPATH': str(source)})
            tmp.rename(bag)
        fingerprint = bag_fingerprint(bag)
        change = None if seq not in digests else fingerprint_change(fingerprint, digests[seq])
        if change:
            raise CampaignError(f'sequence {seq}: the regenerated bag {bag} differs from the '
                                f'campaign\'s ({change}); no trial was run')
        digests.setdefault(seq, fingerprint)
        bags[seq] = bag
    digests_file.write_text(json.dumps(digests, sort_keys=True) + '\n')
    return bags


def _trajectory(file: str) -> Path:
    path = Path(file)
    return path if path.is_absolute() else ROOT.parent / 'shared' / 'data' / \
        'kitti_trajectories' / path


# -- arms ---------------------------------------------------------------------------------
def journal(name: str, arm: str) -> Path:
    return _dir(name) / f'{arm}.journal'


def arm_config(name: str, proto: dict, arm: str, bags: dict[str, Path], trials: int) -> dict:
    """The arm's ``lidartune tune`` config; ``trials``: its ``study.n_trials``."""
    spec = proto['arms'][arm]
    sampler = {'type': 'tpe', 'seed': int(spec.get('seed', proto['seed'])),
               'n_startup_trials': int(proto.get('n_startup_trials', 8))}
    return {'study': {'name': f'{name}_{arm}', 'n_trials': trials,
                      'sampler': sampler,
                      'pruner': spec.get('pruner', proto.get('pruner', {'type': 'none'})),
                      'max_consecutive_fails': 0,
                      'reuse_interrupted_runs': True},  # a trial may outlast a sitting
            'target': {'node': '/kiss_icp_node', 'mode': 'live', 'command': NODE},
            'parameters': proto['space'], 'fixed': proto.get('fixed', {}),
            'data': {'train': [str(bags[s]) for s in proto['train']],
                     'test': [str(bags[s]) for s in proto['test']]},
            'augmentation': {'copies': int(spec.get('copies', 0)),
                             'seed': int(spec.get('seed', proto['seed']))},
            'objective': {'metric': 'kitti', 'lengths': proto['lengths'],
                          'aggregate': proto.get('aggregate', 'mean')},
            'replay': {'scan_timeout_s': float(proto.get('scan_timeout_s', 10.0))}}


def load(name: str, arm: str) -> optuna.Study | None:
    path = journal(name, arm)
    if not path.exists():
        return None
    from lidartune_ros.storage_url import make_storage
    try:
        return optuna.load_study(study_name=f'{name}_{arm}',
                                 storage=make_storage(f'journal:///{path}'))
    except KeyError:
        return None


def repair(study: optuna.Study | None) -> int:
    """Fail the trials a killed run left RUNNING (no reason: not counted, so drawn again);
    a queued one (the baseline) is queued again. Returns how many."""
    from lidartune_ros.study_attrs import BASELINE, WARM_START
    if study is None:
        return 0
    killed = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
    for trial in killed:
        study._storage.set_trial_state_values(  # noqa: SLF001 - no public way to fail it
            trial._trial_id, optuna.trial.TrialState.FAIL)  # noqa: SLF001
        if trial.user_attrs.get(BASELINE) or trial.user_attrs.get(WARM_START):
            study.enqueue_trial(trial.params, user_attrs={
                k: v for k, v in trial.user_attrs.items() if k in (BASELINE, WARM_START)})
    return len(killed)


def complete(study: optuna.Study | None) -> int:
    """Trials with a value (complete or pruned)."""
    return 0 if study is None else len(study.get_trials(
        deepcopy=False, states=(optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)))


def n_trials(study: optuna.Study | None, trials: int) -> int:
    """The study's ``n_trials`` for ``trials`` complete ones: each trial the tuner failed (a
    node that stopped answering or did not come up) counts toward ``n_trials``, so one more
    is asked for it."""
    from lidartune_ros.tuning.workers import COUNTED, counted_trials
    if study is None:
        return trials
    every = study.get_trials(deepcopy=False)
    failed = counted_trials(every) - sum(t.state in COUNTED for t in every)
    return trials + failed


def state(name: str) -> dict:
    path = _dir(name) / 'state.json'
    return json.loads(path.read_text()) if path.exists() else {}


def add_wall(name: str, arm: str, seconds: float) -> None:
    st = state(name)
    st.setdefault(arm, {'wall_s': 0.0})
    st[arm]['wall_s'] = round(st[arm]['wall_s'] + seconds, 1)
    (_dir(name) / 'state.json').write_text(json.dumps(st, indent=1, sort_keys=True) + '\n')


def results_dir(name: str, arm: str) -> Path:
    return _dir(name) / 'results' / arm


def data_only_changed(name: str, arm: str, config: Path) -> bool:
    """Whether the arm's study holds another definition only in its bags' digests (which
    cover every byte of a sweep: see :func:`bag_fingerprint` for why those may differ);
    raises when anything else of the definition changed."""
    from lidartune_ros.config import load_config
    from lidartune_ros.study_attrs import DEFINITION
    from lidartune_ros.tuning.definition import differences, study_definition
    study = load(name, arm)
    stored = {} if study is None else dict(study.user_attrs.get(DEFINITION, {}))
    if not stored:
        return False
    data = {key: stored.pop(key, {}) for key in ('train', 'test')}
    current = study_definition(load_config(config), [], [])
    changed = [d for d in differences(stored, current) if d.split('.')[0] not in data]
    if changed:
        raise CampaignError(f'{arm}: the study was made with another protocol: '
                            f'{"; ".join(changed)}')
    return True


AUTOGROUP = Path('/proc/sys/kernel/sched_autogroup_enabled')


def warn_if_nice_is_ignored() -> None:
    """With the kernel's autogroups on, every session gets an equal share of the CPU whatever
    its processes' nice: a campaign behind ``nice -n 19`` (its tuner and nodes each in a
    session of their own) takes half of a 2-core machine from the work beside it. With them
    off it stays behind, and a starved node may miss the replay's timeouts (a FAIL)."""
    if AUTOGROUP.is_file() and AUTOGROUP.read_text().strip() == '1':
        print('warning: kernel.sched_autogroup_enabled is 1: nice -n 19 does not keep this '
              'campaign behind other sessions\' work (it takes an equal share); with 0 it '
              'does, but work that takes every core may then starve a trial into a timeout',
              file=sys.stderr)


def advance(name: str, budget_min: float, workers: int = 1) -> None:
    proto = protocol(name)
    deadline = time.monotonic() + 60.0 * budget_min
    bags = make_bags(name, proto)
    warn_if_nice_is_ignored()  # once the bags are taken: a refusal stays one line
    for arm in proto['arms']:
        if (results_dir(name, arm) / 'summary.json').exists():
            continue
        left = (deadline - time.monotonic()) / 60.0
        if left <= 0:
            break
        if repair(load(name, arm)):
            print(f'{arm}: trials a killed run left behind are drawn again')
        run_dir = CACHE / name / 'runs' / arm
        run_dir.mkdir(parents=True, exist_ok=True)
        config = run_dir / 'config.yaml'
        asked = n_trials(load(name, arm), int(proto['arms'][arm]['trials']))
        config.write_text(yaml.safe_dump(arm_config(name, proto, arm, bags, asked),
                                         sort_keys=False))
        cmd = [str(Path(sys.executable).parent / 'lidartune'), 'tune', str(config),
               '--out', str(run_dir), '--storage', f'journal:///{journal(name, arm)}',
               '--timeout-min', f'{max(left, 0.01):.2f}', '--workers', str(workers)]
        if data_only_changed(name, arm, config):  # the bags checked above, with a tolerance
            cmd.append('--force-resume')
        print(f'{arm}: {complete(load(name, arm))}/{proto["arms"][arm]["trials"]} trials, '
              f'{left:.0f} min left', flush=True)
        start = time.monotonic()
        proc = subprocess.Popen(cmd, stdout=open(run_dir / 'tune.log', 'ab'),
                                stderr=subprocess.STDOUT, start_new_session=True)
        try:
            code = proc.wait()
        except KeyboardInterrupt:  # pass it on: the running trial is drawn again next time
            proc.send_signal(signal.SIGINT)
            proc.wait()
            raise
        finally:
            add_wall(name, arm, time.monotonic() - start)
        if code != 0:
            raise CampaignError(f'{arm}: lidartune tune exited {code}; see {run_dir}/tune.log')
        summary = json.loads((run_dir / 'summary.json').read_text())
        if complete(load(name, arm)) >= int(proto['arms'][arm]['trials']) and \
                summary.get('evaluated', True):
            keep = results_dir(name, arm)
            keep.mkdir(parents=True, exist_ok=True)
            for file in ('summary.json', 'summary.md', 'trials.csv', 'best_params.yaml'):
                shutil.copy2(run_dir / file, keep / file)
            print(f'{arm}: evaluated', flush=True)


# -- status and table -----------------------------------------------------------------------
def status(name: str) -> dict:
    proto, st = protocol(name), state(name)
    arms = {}
    for arm, spec in proto['arms'].items():
        study = load(name, arm)
        done = complete(study)
        ran = 0.0 if study is None else sum(  # the trials of a run still going, too
            (t.datetime_complete - t.datetime_start).total_seconds()
            for t in study.get_trials(deepcopy=False) if t.datetime_complete and t.datetime_start)
        arms[arm] = {'complete': done, 'trials': int(spec['trials']),
                     'evaluated': (results_dir(name, arm) / 'summary.json').exists(),
                     'wall_s': round(max(st.get(arm, {}).get('wall_s', 0.0), ran), 1)}
    runs = {arm: 1 + int(spec.get('copies', 0)) for arm, spec in proto['arms'].items()}
    spent = [a['wall_s'] / (a['complete'] * runs[arm]) for arm, a in arms.items()
             if a['complete']]  # per training run of a trial
    per_run = sum(spent) / len(spent) if spent else None
    left = sum((a['trials'] - a['complete']) * runs[arm] for arm, a in arms.items())
    sittings = None if per_run is None else round(left * per_run / 60 / SITTING_MIN, 1)
    return {'arms': arms, 'sittings_left': sittings}


def _rows(name: str, arm: str) -> dict[str, tuple[float, float]]:
    """Per sequence of the protocol, its error with the defaults and with the tuned set."""
    summary = json.loads((results_dir(name, arm) / 'summary.json').read_text())
    return {row[0]: (row[2], row[3]) for row in summary['rows']}


def _mean(values: list[float | None]) -> float | None:
    """The plain mean; None when a sequence FAILed (a mean without it would flatter the arm)."""
    return None if not values or None in values else sum(values) / len(values)


def table(name: str) -> str:
    """Per-sequence KITTI errors [%] in the paper's layout; changes in points and relative."""
    proto, st = protocol(name), status(name)
    evaluated = [arm for arm, a in st['arms'].items() if a['evaluated']]
    partial = len(evaluated) < len(st['arms'])
    seqs = [*proto['train'], *proto['test']]
    lines = [f'### Campaign {name}{" (partial)" if partial else ""}: KITTI error [%] over '
             f'{", ".join(str(x) for x in proto["lengths"])} m',
             '', f'| arm | {" | ".join(seqs)} | train avg. | test avg. | train change | '
             f'test change | gap | wall |', '|---' * (len(seqs) + 7) + '|']
    base = None
    for arm in evaluated:
        rows = _rows(name, arm)
        if base is None:
            base = {s: rows[s][0] for s in seqs if s in rows}
            lines.append(_line('baseline', seqs, base, None, proto, None))
        best = {s: rows[s][1] for s in seqs if s in rows}
        lines.append(_line(arm, seqs, best, base, proto, st['arms'][arm]['wall_s']))
    for arm in st['arms']:
        if arm not in evaluated:
            a = st['arms'][arm]
            lines.append(f'| {arm} | ' + ' | '.join('' for _ in seqs) +
                         f' | {a["complete"]}/{a["trials"]} trials | | | | | '
                         f'{a["wall_s"] / 3600:.1f} h |')
    lines += ['', 'Averages: the plain mean of the per-sequence errors; changes: absolute in '
              'points (the paper\'s), then relative; gap: test change minus train change.']
    text = '\n'.join(lines) + '\n'
    (_dir(name) / 'table.md').write_text(text)
    return text


def _line(arm: str, seqs: list[str], values: dict, base: dict | None, proto: dict,
          wall_s: float | None) -> str:
    cells = [_cell(values.get(s)) for s in seqs]
    train = _mean([values.get(s) for s in proto['train']])
    test = _mean([values.get(s) for s in proto['test']])
    if base is None:
        return f'| {arm} | {" | ".join(cells)} | {_cell(train)} | {_cell(test)} | | | | |'
    d_train = _change(train, _mean([base.get(s) for s in proto['train']]))
    d_test = _change(test, _mean([base.get(s) for s in proto['test']]))
    gap = '' if d_train is None or d_test is None else f'{d_test[0] - d_train[0]:+.2f}'
    changes = ' | '.join('' if d is None else f'{d[0]:+.2f} ({d[1]:+.1f} %)'
                         for d in (d_train, d_test))
    return (f'| {arm} | {" | ".join(cells)} | {_cell(train)} | {_cell(test)} | {changes} | '
            f'{gap} | {(wall_s or 0) / 3600:.1f} h |')


def _cell(value: float | None) -> str:
    return 'FAIL' if value is None else f'{value:.2f}'


def _change(value: float | None, base: float | None) -> tuple[float, float] | None:
    """The change in points and relative [%]; None where either side FAILed."""
    if value is None or base is None:
        return None
    return value - base, 100 * (value - base) / base


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='verb', required=True)
    p = sub.add_parser('init', help='write the protocol of a new campaign')
    p.add_argument('name')
    p.add_argument('--protocol', type=Path, required=True)
    p = sub.add_parser('advance', help='run trials until the budget is spent')
    p.add_argument('name')
    p.add_argument('--budget-min', type=float, required=True)
    p.add_argument('--workers', type=int, default=1,
                   help='tuner processes, a node each; with augmented copies one tuner and '
                   'its node already keep two cores busy')
    p = sub.add_parser('status', help='per arm: trials done, evaluated, wall time')
    p.add_argument('name')
    p.add_argument('--json', action='store_true')
    p = sub.add_parser('table', help='write and print the results table')
    p.add_argument('name')
    args = parser.parse_args()
    # Ctrl-C or kill -INT stops at the running trial, also in a job bash started in the
    # background (with SIGINT ignored)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        if args.verb == 'init':
            init(args.name, args.protocol)
        elif args.verb == 'advance':
            if not args.budget_min > 0:
                raise CampaignError(f'--budget-min: must be > 0, got {args.budget_min}')
            advance(args.name, args.budget_min, args.workers)
        elif args.verb == 'status':
            st = status(args.name)
            if args.json:
                print(json.dumps({'arms': st['arms']}))
            else:
                for arm, a in st['arms'].items():
                    print(f'{arm:12s} {a["complete"]:4d}/{a["trials"]} trials  '
                          f'{"evaluated" if a["evaluated"] else "not evaluated":13s}  '
                          f'{a["wall_s"] / 3600:.2f} h')
                print(f'sittings left (about {SITTING_MIN} min each): '
                      f'{st["sittings_left"] if st["sittings_left"] is not None else "unknown"}')
        else:
            print(table(args.name), end='')
    except CampaignError as err:
        print(f'campaign: error: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('campaign: interrupted: the running trial is drawn again at the next advance',
              file=sys.stderr)
        return 130
    return 0


if __name__ == '__main__':
    sys.exit(main())
