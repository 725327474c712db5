"""A campaign keeps its whole state in its folder: stopped by its budget and advanced again in
a new process, it ends with the trials of an uninterrupted run; other bytes are refused.
And ``tune --timeout-min``, which it is built on."""

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import optuna
import pytest
import yaml

from conftest import NODE_COMMAND, ROOT, cli

pytestmark = pytest.mark.slow

CAMPAIGN = ROOT / 'benchmarks' / 'campaign.py'
PROTOCOL = {
    'generator': {'commit': 'HEAD'}, 'sensor': 'vlp16',
    'sequences': {'a': {'frames': 20, 'scene': 'urban', 'seed': 1},
                  'b': {'frames': 20, 'scene': 'urban', 'seed': 2}},
    'train': ['a'], 'test': ['b'], 'arms': {'tuned': {'copies': 0, 'trials': 3}},
    'seed': 0, 'n_startup_trials': 1,
    'space': {'mapping.voxel_size': {'type': 'float', 'low': 0.5, 'high': 2.0},
              'adaptive_threshold.initial_threshold': {'type': 'float', 'low': 0.5,
                                                       'high': 4.0, 'log': True}},
    'fixed': {'data.max_range': 100.0}, 'lengths': [5, 10]}


def campaign(tmp: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, 'LIDARTUNE_CAMPAIGNS': str(tmp / 'campaigns'),
           'LIDARTUNE_CAMPAIGN_CACHE': str(tmp / 'cache')}
    return subprocess.run([sys.executable, str(CAMPAIGN), *args], capture_output=True,
                          text=True, env=env, timeout=600)


def trials(tmp: Path, name: str) -> list[tuple[dict, float]]:
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(
        str(tmp / 'campaigns' / name / 'tuned.journal')))
    study = optuna.load_study(study_name=f'{name}_tuned', storage=storage)
    return [(t.params, t.value) for t in study.trials
            if t.state == optuna.trial.TrialState.COMPLETE]


def test_a_campaign_stopped_by_its_budget_resumes_to_the_same_trials(tmp_path):
    (tmp_path / 'protocol.yaml').write_text(yaml.safe_dump(PROTOCOL))
    for name in ('whole', 'stepped'):
        done = campaign(tmp_path, 'init', name, '--protocol', str(tmp_path / 'protocol.yaml'))
        assert done.returncode == 0, done.stderr
    whole = campaign(tmp_path, 'advance', 'whole', '--budget-min', '10')
    assert whole.returncode == 0, whole.stderr
    status = json.loads(campaign(tmp_path, 'status', 'whole', '--json').stdout)
    assert status == {'arms': {'tuned': {'complete': 3, 'trials': 3, 'evaluated': True,
                                         'wall_s': status['arms']['tuned']['wall_s']}}}
    # the same campaign a trial at a time: each advance in a process of its own, its budget
    # over before its first trial ends (a warm-up advance makes the bags)
    assert campaign(tmp_path, 'advance', 'stepped', '--budget-min', '0.001').returncode == 0
    stops = []
    for _ in range(30):  # an advance on a busy machine may spend its budget before a trial
        step = campaign(tmp_path, 'advance', 'stepped', '--budget-min', '0.02')
        assert step.returncode == 0, step.stderr
        stops.append(json.loads(campaign(tmp_path, 'status', 'stepped', '--json').stdout)
                     ['arms']['tuned'])
        if stops[-1]['evaluated']:
            break
    assert stops[0]['complete'] < 3  # it did stop before the end
    assert stops[-1]['evaluated'], stops
    stepped, whole = trials(tmp_path, 'stepped'), trials(tmp_path, 'whole')
    assert [params for params, _ in stepped] == [params for params, _ in whole]
    # the same parameters replayed in other processes score alike to rounding, not bit for
    # bit (seen: 2.201864561556974 against 2.2018645615569867)
    assert [value for _, value in stepped] == pytest.approx([value for _, value in whole],
                                                            rel=1e-6)
    table = campaign(tmp_path, 'table', 'stepped')
    assert table.returncode == 0 and '| tuned |' in table.stdout and 'partial' not in table.stdout

    # a bag another machine made (its sweeps' means within a millimetre, a grazing ray's
    # point more or less): taken
    digests = tmp_path / 'campaigns' / 'stepped' / 'digests.json'
    stored = json.loads(digests.read_text())

    def kept_with(shift_m: float, points: int = 0) -> dict:
        sweeps = [list(sweep) for sweep in stored['b']['sweeps']]
        sweeps[1][1] += points
        sweeps[1][2] += shift_m  # its mean x
        return {**stored, 'b': {'sha256': '0' * 64, 'sweeps': sweeps}}
    digests.write_text(json.dumps(kept_with(0.0002, points=1)))
    assert campaign(tmp_path, 'advance', 'stepped', '--budget-min', '1').returncode == 0
    # one whose sweeps moved or lost points: refused, naming the sequence and the sweep,
    # before any trial
    for changed in (kept_with(0.01), kept_with(0.0, points=100)):
        digests.write_text(json.dumps(changed))
        refused = campaign(tmp_path, 'advance', 'stepped', '--budget-min', '1')
        assert refused.returncode == 2
        assert refused.stderr.count('\n') == 1 and 'sequence b' in refused.stderr
        assert f'sweep at {stored["b"]["sweeps"][1][0]} ns' in refused.stderr


def test_tune_timeout_starts_no_trial_after_it_and_writes_the_outputs(tmp_path, small_bag,
                                                                       test_bag):
    cfg = {'study': {'name': 'timeout', 'n_trials': 50,
                     'sampler': {'type': 'tpe', 'seed': 0, 'n_startup_trials': 2}},
           'target': {'node': '/kiss_icp_node', 'mode': 'live', 'command': NODE_COMMAND},
           'parameters': PROTOCOL['space'], 'fixed': {'data.max_range': 100},
           'data': {'train': [str(small_bag)], 'test': [str(test_bag)]},
           'objective': {'metric': 'kitti', 'lengths': [5, 10]}}
    config, out = tmp_path / 'cfg.yaml', tmp_path / 'out'
    config.write_text(yaml.safe_dump(cfg))
    result = cli('tune', str(config), '--out', str(out), '--timeout-min', '0.05')
    assert result.returncode == 0, result.stderr[-3000:]
    study = optuna.load_study(study_name='timeout', storage=f'sqlite:///{out / "study.db"}')
    states = [t.state for t in study.trials]
    assert 1 <= len(states) < 50 and set(states) == {optuna.trial.TrialState.COMPLETE}
    for name in ('trials.csv', 'best_params.yaml', 'summary.md', 'report.html'):
        assert (out / name).is_file(), name
    # resumed by the same command: more trials, the first ones kept
    again = cli('tune', str(config), '--out', str(out), '--timeout-min', '0.05')
    assert again.returncode == 0, again.stderr[-3000:]
    study = optuna.load_study(study_name='timeout', storage=f'sqlite:///{out / "study.db"}')
    assert len(study.trials) > len(states)
    bad = cli('tune', str(config), '--out', str(out), '--timeout-min', '-1')
    assert bad.returncode == 2 and bad.stderr.strip().count('\n') == 0, bad.stderr


def test_an_arm_asks_one_more_trial_for_each_the_tuner_failed(tmp_path):
    sys.path.insert(0, str(CAMPAIGN.parent))
    from campaign import complete, n_trials
    study = optuna.create_study()
    space = {'x': optuna.distributions.FloatDistribution(0.0, 1.0)}
    reasons = {'complete': None, 'timed out': 'node stopped publishing odometry',
               'interrupted': 'interrupted', 'stale': None, 'running': None}
    for kind, reason in reasons.items():
        trial = study.ask(space)
        if reason:
            trial.set_user_attr('fail_reason', reason)
        if kind == 'complete':
            study.tell(trial, 1.0)
        elif kind != 'running':
            study.tell(trial, state=optuna.trial.TrialState.FAIL)
    assert complete(study) == 1
    assert n_trials(study, 5) == 6  # the timed-out one only: the others are drawn again
    assert n_trials(None, 5) == 5


def test_campaigns_started_together_share_one_whole_generator(tmp_path, monkeypatch):
    sys.path.insert(0, str(CAMPAIGN.parent))
    import campaign as module
    monkeypatch.setattr(module, 'CACHE', tmp_path)
    with ThreadPoolExecutor(4) as pool:
        places = list(pool.map(lambda _: module.generator('HEAD'), range(4)))
    assert len(set(places)) == 1
    assert (places[0] / 'lidartune_ros' / 'simulate').is_dir()
    assert [p.name for p in (tmp_path / 'generators').iterdir()] == ['HEAD']


def test_an_arm_that_failed_a_sequence_has_no_average_over_the_rest():
    sys.path.insert(0, str(CAMPAIGN.parent))
    from campaign import _line
    proto = {'train': ['a', 'b'], 'test': ['c', 'd']}
    base = {'a': 2.0, 'b': 4.0, 'c': 2.0, 'd': 2.0}
    line = _line('tuned', ['a', 'b', 'c', 'd'], {'a': 1.0, 'b': 2.0, 'c': None, 'd': 1.0},
                 base, proto, 3600.0)
    cells = [c.strip() for c in line.strip('|').split('|')]
    # sequences, train and test averages, train and test changes, gap, wall
    assert cells[1:] == ['1.00', '2.00', 'FAIL', '1.00', '1.50', 'FAIL',
                         '-1.50 (-50.0 %)', '', '', '1.0 h']
