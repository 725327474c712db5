"""``target.mode: inprocess``: the pipeline in the tuner's process, refusing what the node
refuses; a user's own Python odometry tuned by ``lidartune tune``; a bad pipeline one line."""

import csv
import textwrap

import pytest
import yaml

from lidartune_ros.errors import NodeError
from lidartune_ros.pipelines import pipeline_for
from lidartune_ros.pipelines.target import InProcessTarget

from conftest import cli, first_fast

USER_MODULE = textwrap.dedent('''
    """A user's odometry: KISS-ICP behind a single knob of the user's own name."""
    from kiss_icp.config import KISSConfig
    from kiss_icp.kiss_icp import KissICP

    from lidartune_ros import Pipeline, Tunable


    def build(values):
        config = KISSConfig()
        config.mapping.voxel_size = values['voxel']
        config.data.deskew = False
        config.registration.max_num_threads = 1
        return KissICP(config)


    PIPELINE = Pipeline('mine', 'my_odometry', 'my/odometry',
                        {'voxel': Tunable(1.5, 0.1, 5.0, 'map voxel [m]')}, build, ranges=None)
''')


@pytest.mark.parametrize('values, why', [
    ({'mapping.voxel_size': 50.0}, 'outside'),
    ({'mapping.voxel_size': 'big'}, 'not of type float'),
    ({'data.deskew': 1}, 'not of type bool'),
    ({'no.such': 1.0}, 'no such parameter'),
    ({'data.min_range': 40.0, 'data.max_range': 30.0},
     'data.min_range must be below data.max_range'),
])
def test_the_target_refuses_what_the_node_refuses_and_keeps_its_values(values, why):
    target = InProcessTarget(pipeline_for('kiss'))
    before = dict(target.values)
    with pytest.raises(NodeError, match=why):
        target.set(values)
    assert target.values == before
    target.set({'mapping.voxel_size': 2})  # YAML's 2: a double for the node too
    assert target.describe()['mapping.voxel_size'].value == 2.0
    assert isinstance(target.values['mapping.voxel_size'], float)


def _config(tmp_path, train, test, target: dict, n_trials: int = 3):
    cfg = {'study': {'name': 'own', 'n_trials': n_trials,
                     'sampler': {'type': 'random', 'seed': 0}},
           'target': target, 'data': {'train': [str(train)], 'test': [str(test)]},
           'parameters': {'voxel': {'type': 'float', 'low': 0.5, 'high': 3.0}},
           'objective': {'metric': 'rpe'}}
    path = tmp_path / 'own.yaml'
    path.write_text(yaml.safe_dump(cfg))
    return path


@pytest.mark.slow
def test_lidartune_tune_tunes_a_users_own_python_odometry(tmp_path, small_bag, test_bag):
    (tmp_path / 'my_odometry.py').write_text(USER_MODULE)  # beside the config, not installed
    config = _config(tmp_path, small_bag, test_bag,
                     {'mode': 'inprocess', 'pipeline': 'my_odometry:PIPELINE'})
    out = tmp_path / 'out'
    run = cli('tune', str(config), '--out', str(out))
    assert run.returncode == 0, run.stderr[-3000:]
    with open(out / 'trials.csv') as f:
        trials = list(csv.DictReader(f))
    assert [t['state'] for t in trials] == ['COMPLETE'] * 3
    assert float(trials[0]['voxel']) == 1.5  # the baseline: the pipeline's default
    best = yaml.safe_load((out / 'best_params.yaml').read_text())
    assert list(best) == ['my_odometry'] and set(best['my_odometry']['ros__parameters']) == \
        {'voxel'}
    assert '| small_test | test |' in (out / 'summary.md').read_text()


@pytest.mark.parametrize('target, why', first_fast(
    ({'mode': 'inprocess'}, 'inprocess needs the pipeline'),
    ({'mode': 'live', 'pipeline': 'kiss'}, 'only for target.mode: inprocess'),
    ({'mode': 'inprocess', 'pipeline': 'nope'}, "'nope' is not one of kiss, genz"),
    ({'mode': 'inprocess', 'pipeline': 'json:dumps'}, 'dumps() failed: TypeError'),
    ({'mode': 'inprocess', 'pipeline': 'evalio:nope'}, "evalio pipeline 'nope' is not one of"),
    ({'mode': 'inprocess', 'pipeline': 'no_such_module:PIPELINE'}, 'cannot import'),
    ({'mode': 'inprocess', 'pipeline': 'json:PIPELINE'}, 'module json has no PIPELINE'),
    ({'mode': 'inprocess', 'pipeline': 'os:getcwd'}, 'not a lidartune_ros.pipelines.Pipeline'),
    keep=4))
def test_a_bad_pipeline_is_one_line_before_any_study(tmp_path, small_bag, test_bag, target,
                                                     why):
    config, out = _config(tmp_path, small_bag, test_bag, target), tmp_path / 'out'
    run = cli('tune', str(config), '--out', str(out))
    assert run.returncode == 2, run.stderr[-2000:]
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and 'target.pipeline' in lines[0] and why in lines[0], lines
    assert not (out / 'study.db').exists()
