"""The command line: bad input is one clear line and exit code 2, with nothing left behind."""

import json
import shutil

import numpy as np
import pytest

from lidartune_ros.data.trajectory import Trajectory, write_tum

from conftest import cli


def _one_error_line(result, *needles):
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert 'Traceback' not in result.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


def test_simulate_writes_a_bag(tmp_path):
    out = tmp_path / 'sim'
    result = cli('simulate', str(out), '--frames', '3', '--sensor', 'vlp16', '--storage', 'mcap')
    assert result.returncode == 0, result.stderr
    assert (out / 'metadata.yaml').is_file() and list(out.glob('*.mcap'))


def test_evaluate_json_keys(tmp_path, small_seq):
    write_tum(tmp_path / 'gt.tum', small_seq.gt)
    result = cli('evaluate', '--gt', str(tmp_path / 'gt.tum'), '--est', str(tmp_path / 'gt.tum'),
                 '--lengths', '5,10', '--json')
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    for key in ('metric', 'value', 't_err_pct', 'r_err_deg_per_100m', 'n_segments',
                'n_matched', 'n_missing'):
        assert key in data
    assert data['value'] == pytest.approx(0.0, abs=1e-9) and data['n_missing'] == 0


def test_evaluate_from_bag_topic(small_bag):
    result = cli('evaluate', '--gt', str(small_bag), '--est', str(small_bag),
                 '--est-topic', '/ground_truth', '--metric', 'rpe')
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith('rpe: 0.0000 m')


@pytest.mark.slow
def test_evaluate_alignment_and_delta_flags(tmp_path, small_seq):
    lifted = small_seq.gt.poses.copy()
    lifted[:, 2, 3] += 1.73
    write_tum(tmp_path / 'gt.tum', Trajectory(small_seq.stamps_ns, lifted))
    write_tum(tmp_path / 'est.tum', small_seq.gt.relative_to_first())  # starts at identity

    def ape(*flags: str) -> float:
        result = cli('evaluate', '--gt', str(tmp_path / 'gt.tum'), '--est',
                     str(tmp_path / 'est.tum'), '--metric', 'ape', '--json', *flags)
        assert result.returncode == 0, result.stderr
        return json.loads(result.stdout)['value']

    assert ape() == pytest.approx(0.0, abs=1e-6)  # origin, the APE default
    assert ape('--align') == pytest.approx(0.0, abs=1e-6)  # bare --align: se3, as before
    assert ape('--align', 'none') > 1.0
    result = cli('evaluate', '--gt', str(tmp_path / 'gt.tum'), '--est', str(tmp_path / 'gt.tum'),
                 '--metric', 'rpe', '--delta', '5', '--delta-unit', 'm')
    assert result.returncode == 0 and result.stdout.startswith('rpe: 0.0000 m'), result.stderr


def test_augment_writes_named_copies_and_carries_topics(tmp_path, small_bag):
    result = cli('augment', str(small_bag), str(tmp_path / 'aug'), '--copies', '2')
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in (tmp_path / 'aug').iterdir()) == ['small_aug0',
                                                                    'small_aug1_rev']


@pytest.mark.slow
def test_augment_model_domain_writes_sparser_copies(tmp_path, small_bag, small_seq):
    from lidartune_ros.data.bag import read_sequence
    result = cli('augment', str(small_bag), str(tmp_path / 'aug'), '--copies', '1',
                 '--model', 'domain', '--seed', '3')
    assert result.returncode == 0, result.stderr
    copy = read_sequence(tmp_path / 'aug' / 'small_aug0')
    assert len(copy) == len(small_seq)
    assert len(copy.clouds[0]) < len(small_seq.clouds[0])
    _one_error_line(cli('augment', str(small_bag), str(tmp_path / 'x'), '--model', 'smooth',
                        '--smooth-period-s', '0'), 'augmentation.smooth_period_s')


def test_augment_has_a_flag_for_every_augmentation_knob():
    """``augment``'s flags are the config's ``augmentation`` section: same names, defaults."""
    from dataclasses import fields

    from lidartune_ros.cli_parser import build_parser
    from lidartune_ros.config import AugmentConfig
    knobs = fields(AugmentConfig)
    args = build_parser().parse_args(['augment', 'in', 'out'])
    assert {k.name: getattr(args, k.name) for k in knobs} == \
        {k.name: k.default for k in knobs}
    args = build_parser().parse_args(['augment', 'in', 'out', '--erase-sector-deg', '45',
                                      '--keep-every-ring', '2', '--model', 'smooth'])
    assert (args.erase_sector_deg, args.keep_every_ring, args.model) == (45.0, 2, 'smooth')


def test_augment_crops_the_scene(tmp_path, small_bag, small_seq):
    """``--crop-lateral-m`` by itself, and the degenerate model's open road (copy 1)."""
    from lidartune_ros.data.bag import read_sequence
    assert min(np.abs(c['y']).max() for c in small_seq.clouds) > 10.5  # something to cut
    for args, name, crop in ((['--copies', '1', '--crop-lateral-m', '4'], 'small_aug0', 4.0),
                             (['--copies', '2', '--model', 'degenerate'], 'small_aug1_rev',
                              10.0)):
        result = cli('augment', str(small_bag), str(tmp_path / name), '--trans-noise', '0',
                     '--rot-noise-deg', '0', *args)
        assert result.returncode == 0, result.stderr
        lateral = np.abs(read_sequence(tmp_path / name / name).clouds[0]['y'])
        assert lateral.max() <= crop + 0.1  # range noise along the ray


@pytest.mark.parametrize('case', ['missing_bag', 'no_topic', 'wrong_type', 'corrupt',
                                  'short_path', 'empty_gt'])
def test_bad_input_one_line_exit_2(tmp_path, small_bag, small_seq, case):
    out = tmp_path / 'out'
    if case == 'missing_bag':
        result = cli('augment', str(tmp_path / 'nope'), str(out))
        _one_error_line(result, 'nope', 'no such bag')
    elif case == 'no_topic':
        result = cli('augment', str(small_bag), str(out), '--cloud-topic', '/velodyne')
        _one_error_line(result, '/velodyne', '/points')
    elif case == 'wrong_type':
        result = cli('augment', str(small_bag), str(out), '--cloud-topic', '/ground_truth')
        _one_error_line(result, 'nav_msgs/msg/Odometry')
    elif case == 'corrupt':
        bag = tmp_path / 'corrupt'
        shutil.copytree(small_bag, bag)
        (bag / 'metadata.yaml').write_text(': : :\n- [')
        _one_error_line(cli('augment', str(bag), str(out)), str(bag))
    elif case == 'short_path':
        write_tum(tmp_path / 'gt.tum', small_seq.gt)
        result = cli('evaluate', '--gt', str(tmp_path / 'gt.tum'), '--est',
                     str(tmp_path / 'gt.tum'))
        _one_error_line(result, 'no KITTI segment fits')
    elif case == 'empty_gt':
        (tmp_path / 'gt.tum').write_text('')
        result = cli('evaluate', '--gt', str(tmp_path / 'gt.tum'), '--est',
                     str(tmp_path / 'gt.tum'))
        _one_error_line(result, 'empty')
    assert not out.exists() or not any(out.iterdir()), 'partial output left behind'


def test_the_package_runs_as_a_module_where_no_lidartune_script_is_installed(monkeypatch):
    import subprocess
    import sys

    from lidartune_ros.ros import target
    result = subprocess.run([sys.executable, '-m', 'lidartune_ros', '--version'],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and result.stdout.startswith('lidartune ')
    monkeypatch.setattr(target, 'find_executable', lambda name: None)  # colcon: not on PATH
    assert target.resolve_command(['lidartune', 'kiss-icp-node']) == [
        sys.executable, '-m', 'lidartune_ros', 'kiss-icp-node']
    assert target.resolve_command(['no-such-node']) is None


def _commands():
    import argparse

    from lidartune_ros.cli_parser import build_parser
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


@pytest.mark.parametrize('command', sorted(_commands()))
def test_every_flag_has_help_that_shows_its_default(command):
    import argparse
    parser = _commands()[command]
    text = ' '.join(parser.format_help().split())
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction) or action.help == argparse.SUPPRESS:
            continue
        assert action.help, f'{command} {action.option_strings or action.dest}: no help'
        if action.option_strings and action.default not in (None, False, []):
            default = action.default if not isinstance(action.default, list) else \
                ','.join(map(str, action.default))
            assert f'default: {default}' in text, (command, action.option_strings, default)
