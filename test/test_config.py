"""Strict config loading: every error names the key and the file."""

import re

import pytest
import yaml

from lidartune_ros.config import load_config, parse_config
from lidartune_ros.errors import ConfigError

MINIMAL = {'data': {'train': ['bags/a']}}


def _with(**sections):
    return {**MINIMAL, **sections}


def test_defaults_and_paths_relative_to_the_file(tmp_path):
    path = tmp_path / 'c.yaml'
    path.write_text(yaml.safe_dump(_with(parameters={
        'mapping.voxel_size': {'type': 'float', 'low': 0.2, 'high': 2}})))
    cfg = load_config(path)
    assert cfg.resolve(cfg.data.train[0]) == tmp_path / 'bags' / 'a'
    assert cfg.parameters['mapping.voxel_size'].high == 2.0
    assert cfg.augmentation.copies == 0 and cfg.study.sampler.type == 'tpe'
    assert cfg.objective.lengths == [100, 200, 300, 400, 500, 600, 700, 800]


def test_a_path_nothing_is_beside_is_taken_from_the_working_directory(tmp_path, monkeypatch):
    """A config used where it is installed (share/) names bags where the user stands."""
    installed, here = tmp_path / 'share', tmp_path / 'work'
    installed.mkdir()
    (here / 'bags' / 'a').mkdir(parents=True)
    (installed / 'c.yaml').write_text(yaml.safe_dump(MINIMAL))
    monkeypatch.chdir(here)
    cfg = load_config(installed / 'c.yaml')
    assert cfg.resolve('bags/a') == here / 'bags' / 'a'
    assert cfg.resolve('bags/missing') == installed / 'bags' / 'missing'  # named as before
    (installed / 'bags' / 'a').mkdir(parents=True)
    assert cfg.resolve('bags/a') == installed / 'bags' / 'a'  # beside the config first


def test_paper_augmentation_defaults_from_copies_alone():
    cfg = parse_config(_with(augmentation={'copies': 4}))
    aug = cfg.augmentation
    assert (aug.copies, aug.range_noise, aug.trans_noise, aug.rot_noise_deg,
            aug.reverse_fraction) == (4, 0.025, 0.05, 0.25, 0.5)


@pytest.mark.parametrize('data,key', [
    (_with(studdy={}), 'studdy: unknown key'),
    (_with(study={'n_trial': 3}), 'study.n_trial: unknown key'),
    (_with(study={'n_trials': 'ten'}), 'study.n_trials: expected int'),
    (_with(objective={'metric': 'rmse'}), 'objective.metric: must be one of'),
    (_with(target={'mode': 'respawn'}), 'target.command'),
    (_with(parameters={'a': {'type': 'float', 'low': 2, 'high': 1}}), 'parameters.a: low'),
    (_with(parameters={'a': {'type': 'float'}}), 'parameters.a: float parameters need'),
    (_with(parameters={'a': {'type': 'complex'}}), 'parameters.a.type'),
    (_with(parameters={'a': {'type': 'float', 'low': 0, 'high': 1, 'log': True}}),
     'parameters.a: log scale'),
    (_with(replay={'scan_timeout_s': 'x'}), 'replay.scan_timeout_s: expected a number'),
    ({'data': {}}, 'data.train'),
    (_with(augmentation={'copies': -2}), 'augmentation.copies'),
    (_with(objective={'align': 'umeyama'}), 'objective.align: must be one of'),
    (_with(objective={'metric': 'kitti', 'align': 'se3'}), 'objective.align: kitti scores'),
    (_with(objective={'metric': 'rpe', 'delta': 2.5}), 'objective.delta: must be > 0'),
    (_with(objective={'metric': 'rpe', 'delta': 0, 'delta_unit': 'm'}), 'objective.delta'),
    (_with(objective={'metric': 'rpe', 'delta': float('inf')}), 'objective.delta: must be > 0'),
    (_with(objective={'metric': 'rpe', 'delta': float('nan'), 'delta_unit': 'm'}),
     'objective.delta: must be > 0'),
    (_with(objective={'delta_unit': 'km'}), 'objective.delta_unit: must be one of'),
    (_with(study={'max_consecutive_fails': -1}), 'study.max_consecutive_fails'),
    (_with(study={'pruner': 'asha'}), 'study.pruner.type: must be one of'),
    (_with(study={'pruner': {'type': 'patience', 'factor': 0.5}}), 'study.pruner.factor'),
    (_with(study={'pruner': {'type': 'median', 'warmup_steps': -1}}),
     'study.pruner.warmup_steps'),
    (_with(study={'warm_start': [3]}), 'study.warm_start[0]'),
    (_with(study={'warm_start': [{'storage': 'sqlite:///x.db'}]}), 'study.warm_start[0]'),
    (_with(objective={'report_every': -10}), 'objective.report_every'),
])
def test_errors_name_the_key(data, key):
    with pytest.raises(ConfigError, match=re.escape(key)):
        parse_config(data)


def test_a_pruner_or_sampler_is_its_type_alone_or_a_mapping_with_options():
    short = parse_config(_with(study={'pruner': 'hyperband', 'sampler': 'random'})).study
    assert (short.pruner.type, short.sampler.type, short.sampler.seed) == \
        ('hyperband', 'random', 0)
    full = parse_config(_with(study={'pruner': {'type': 'patience', 'factor': 2,
                                                'warmup_steps': 60}})).study
    assert (full.pruner.type, full.pruner.factor, full.pruner.warmup_steps) == \
        ('patience', 2.0, 60)


def test_gp_without_pytorch_is_one_line_naming_the_extra(monkeypatch):
    monkeypatch.setattr('importlib.util.find_spec', lambda name: None)
    with pytest.raises(ConfigError, match=r"study\.sampler\.type: gp .* needs PyTorch: pip "
                                          r"install 'lidartune_ros\[gp\]'"):
        parse_config(_with(study={'sampler': {'type': 'gp'}}))


def test_yaml_syntax_error_names_file_and_line(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text('study:\n  name: [unclosed\n')
    with pytest.raises(ConfigError, match=r'bad\.yaml: line \d+ YAML syntax error'):
        load_config(path)


def test_alignment_defaults_per_metric():
    align = {m: parse_config(_with(objective={'metric': m})).objective.align
             for m in ('ape', 'rpe', 'kitti')}
    assert align == {'ape': 'origin', 'rpe': 'none', 'kitti': 'none'}
    assert parse_config(_with(objective={'metric': 'ape', 'align': 'sim3'})).objective.align \
        == 'sim3'


@pytest.mark.parametrize('data,key', [
    (_with(objective={'lengths': []}), 'objective.lengths: at least one'),
    (_with(objective={'lengths': [0]}), 'objective.lengths: segment lengths must be > 0'),
    (_with(replay={'mode': 'rate', 'rate': 0}), 'replay.rate: must be > 0'),
    (_with(replay={'scan_timeout_s': -1}), 'replay.scan_timeout_s: must be > 0'),
    (_with(replay={'max_missing_fraction': 1.5}), 'replay.max_missing_fraction'),
    (_with(target={'node': 'kiss icp'}), "target.node: 'kiss icp' is not a valid ROS name"),
    (_with(target={'input_topic': '/po ints'}), 'target.input_topic'),
    (_with(target={'odom_topic': '/2d/odom'}), 'target.odom_topic'),
    (_with(replay={'carry': 'some'}), 'replay.carry: must be all, none or a list of topics'),
    (_with(replay={'carry': ['imu']}), 'replay.carry'),
    (_with(augmentation={'imu_noise_scale': -1.0}), 'augmentation.imu_noise_scale'),
    (_with(parameters={'a': {'type': 'float', 'low': 0, 'high': 1, 'step': 0}}),
     'parameters.a.step: must be > 0'),
    (_with(parameters={'a': {'type': 'int', 'low': 1, 'high': 9, 'step': 2, 'log': True}}),
     'parameters.a: log and step cannot be combined'),
])
def test_values_ros_and_optuna_would_refuse_are_config_errors(data, key):
    with pytest.raises(ConfigError, match=key.replace('.', r'\.')):
        parse_config(data)


def test_carry_takes_all_none_or_topics():
    assert parse_config(_with()).replay.carry == 'all'
    assert parse_config(_with(replay={'carry': ['/imu', '/tf_static']})).replay.carry == \
        ['/imu', '/tf_static']


def test_ros_names_that_are_valid_pass():
    cfg = parse_config(_with(target={'node': '/robot/kiss_icp_node', 'input_topic': '~/points',
                                     'odom_topic': 'odom'}))
    assert cfg.target.node == '/robot/kiss_icp_node'


def test_a_config_that_is_not_utf8_names_the_byte(tmp_path):
    path = tmp_path / 'latin1.yaml'
    path.write_bytes('study: {name: caf\u00e9}\n'.encode('latin-1'))
    with pytest.raises(ConfigError, match=r'latin1\.yaml: not UTF-8 text \(byte 0xe9 at offset '
                                          r'\d+\): save the file as UTF-8'):
        load_config(path)


@pytest.mark.parametrize('key', ['study.sampler.type', 'study.pruner.type', 'target.mode',
                                 'replay.mode', 'objective.metric'])
def test_every_strategy_the_schema_offers_has_one_implementation(key):
    from lidartune_ros.config import CHOICES
    from lidartune_ros.metrics import METRICS
    from lidartune_ros.tuning.modes import REPLAYS, TARGET_MODES
    from lidartune_ros.tuning.search import PRUNERS, SAMPLERS
    factories = {'study.sampler.type': SAMPLERS, 'study.pruner.type': PRUNERS,
                 'target.mode': TARGET_MODES, 'replay.mode': REPLAYS, 'objective.metric': METRICS}
    assert sorted(factories[key]) == sorted(CHOICES[key])


def test_yaml_aliases_work_but_may_not_expand_beyond_a_configs_size(tmp_path):
    path = tmp_path / 'alias.yaml'
    path.write_text('data: {train: &bags [a.bag, b.bag], test: *bags}\n')
    assert load_config(path).data.test == ['a.bag', 'b.bag']
    laughs = ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    laughs += [f'{chr(98 + i)}: &{chr(98 + i)} [{", ".join(["*" + chr(97 + i)] * 9)}]'
               for i in range(8)]
    path.write_text('data: {train: [x]}\nfixed:\n  ' + '\n  '.join(laughs) + '\n')
    assert len(path.read_bytes()) < 600  # 9**9 values once expanded
    with pytest.raises(ConfigError, match=r'alias.yaml: more than 100000 values once its YAML '
                                          r'aliases are expanded'):
        load_config(path)
