"""Property-based fuzzing of every data command's argv: ``lidartune simulate``,
``import-kitti``, ``augment``, ``evaluate`` and ``report`` end in success or in one error line
and exit 2 (argparse's usage error too), never in a traceback, and a refused command leaves no
output behind. Numbers at 0, negative, NaN, inf and beyond what the data allows; paths that are
missing, files where a folder is wanted, names with characters special in URLs, shells and
YAML. ``benchmarks/fuzz.py`` runs it for longer. (``tune``'s inputs: ``test_fuzz.py``.)"""

import argparse
import contextlib
import io
import os
import shutil
import subprocess
import tempfile
from collections import Counter
from functools import cache
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lidartune_ros import cli
from lidartune_ros.data.bag_writer import write_sequence
from lidartune_ros.data.trajectory import write_tum
from lidartune_ros.simulate import simulate

from conftest import lidartune

TRIED: Counter = Counter()  # inputs per command, for the benchmark's closing line
FAILED_AS_EXPECTED: Counter = Counter()
FUZZ = settings(max_examples=int(os.environ.get('LIDARTUNE_FUZZ_COMMAND_EXAMPLES', '12')),
                deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
COMMANDS = ('simulate', 'import-kitti', 'augment', 'evaluate', 'report')
NUMBERS = {int: ['0', '-1', '1', '2', '3', 'abc', '', '1e3', '99999999999999999999'],
           float: ['0', '-1', '0.5', '2', 'nan', 'inf', '-inf', '1e309', '1e-300', 'x', '']}
ODD_NAMES = ['a b', 'a?b#c', "it's", 'x:y', '*', '-dash', 'üñí', '%41', '[a]', '{b: 1}']


@cache
def inputs() -> dict[str, Path]:
    """Small files of every kind the commands read (made once, kept for the session)."""
    root = Path(tempfile.mkdtemp(prefix='lidartune_fuzz_'))
    seq = simulate('vlp16', 'urban', 4, seed=2, name='tiny')
    bag = write_sequence(root / 'tiny', seq)
    write_tum(root / 'gt.tum', seq.gt)
    (root / 'empty.tum').write_text('')
    (root / 'text.txt').write_text('not a bag\n')
    (root / 'binary.bin').write_bytes(bytes(range(256)) * 4)
    kitti = root / 'kitti' / 'velodyne'
    kitti.mkdir(parents=True)
    (kitti / '000000.bin').write_bytes(b'\0' * 16 * 10)
    return {'bag': bag, 'tum': root / 'gt.tum', 'empty': root / 'empty.tum',
            'text': root / 'text.txt', 'binary': root / 'binary.bin',
            'kitti': root / 'kitti', 'missing': root / 'missing', 'dir': root}


def _actions(command: str) -> list[argparse.Action]:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))  # noqa: SLF001
    return [a for a in sub.choices[command]._actions if a.dest != 'help']  # noqa: SLF001


def _value(action: argparse.Action) -> st.SearchStrategy[str]:
    if action.choices:
        return st.one_of(st.sampled_from([str(c) for c in action.choices]),
                         st.sampled_from(['', 'nope']))
    if action.type in NUMBERS:
        return st.sampled_from(NUMBERS[action.type])
    files = st.sampled_from(['bag', 'tum', 'empty', 'text', 'binary', 'kitti', 'missing',
                             'dir']).map(lambda key: str(inputs()[key]))
    return st.one_of(files, st.sampled_from(['', '/points', '/ground_truth', '100,200',
                                             '5,-1', 'nan', *ODD_NAMES]))


@st.composite
def argvs(draw, command: str) -> tuple[list[str], Path]:
    """``command``'s argv: its positionals (the last one a fresh output path where the
    command writes one), some of its options; and that output path."""
    out = Path(tempfile.mkdtemp(prefix='out_')) / draw(st.sampled_from(['o', *ODD_NAMES]))
    argv = [command]
    positionals = [a for a in _actions(command) if not a.option_strings]
    for i, action in enumerate(positionals):
        writes = i == len(positionals) - 1 and command != 'report'
        argv.append(str(out) if writes else draw(_value(action)))
    options = [a for a in _actions(command) if a.option_strings]
    for action in draw(st.lists(st.sampled_from(options), max_size=5, unique_by=id)):
        argv.append(action.option_strings[-1])
        if action.nargs != 0:
            argv.append(draw(_value(action)))
    if command == 'evaluate' and draw(st.integers(0, 4)):  # most reach the files' checks
        argv += ['--gt', draw(_value(options[0])), '--est', draw(_value(options[0]))]
    if command in ('simulate', 'augment'):  # keep the work small: a few frames or copies
        argv += ['--frames', draw(st.sampled_from(['0', '-1', '2']))] if \
            command == 'simulate' else ['--copies', draw(st.sampled_from(['0', '-1', '1']))]
    return argv, out


def _runs_cleanly(argv: list[str], out: Path, own_process: bool = False) -> None:
    """``lidartune ARGV`` run in an empty working directory (in this process, or in one of
    its own): exit 0, or 2 with one error line and nothing left behind, in ``out`` or in the
    working directory."""
    TRIED[argv[0]] += 1
    stderr, here, cwd = io.StringIO(), out.parent / 'cwd', os.getcwd()
    here.mkdir()
    try:
        os.chdir(here)
        if own_process:  # tune: rclpy's default context is the process's, once
            run = subprocess.run(lidartune(*argv), capture_output=True, text=True,
                                 timeout=300, env=os.environ.copy())
            code = run.returncode
            stderr.write(run.stderr)
        else:
            with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
                code = cli.main(argv)
    except SystemExit as done:  # argparse: --help, or a usage error
        code = done.code
    finally:
        os.chdir(cwd)
        text = stderr.getvalue()
    assert code in (0, 2), (argv, code, text[-2000:])
    assert 'Traceback' not in text, (argv, text[-3000:])
    if code == 2:
        FAILED_AS_EXPECTED[argv[0]] += 1
        errors = [line for line in text.splitlines() if 'error:' in line]
        assert len(errors) == 1, (argv, text[-2000:])
        assert not out.exists() or not any(out.iterdir()) if out.is_dir() else \
            not out.exists(), (argv, 'left behind', out)
        assert not any(here.iterdir()), (argv, 'left behind', sorted(here.iterdir()))
    shutil.rmtree(out.parent, ignore_errors=True)


@FUZZ
@given(argvs('simulate'))
def test_simulate(case):
    _runs_cleanly(*case)


@FUZZ
@given(argvs('import-kitti'))
def test_import_kitti(case):
    _runs_cleanly(*case)


@FUZZ
@given(argvs('augment'))
def test_augment(case):
    _runs_cleanly(*case)


@FUZZ
@given(argvs('evaluate'))
def test_evaluate(case):
    _runs_cleanly(*case)


@FUZZ
@given(argvs('report'))
def test_report(case):
    _runs_cleanly(*case)


@cache
def tune_config() -> Path:
    """An in-process study of one trial on ``inputs()``'s bag: a valid start for tune's flags."""
    import yaml
    path = inputs()['dir'] / 'tune.yaml'
    path.write_text(yaml.safe_dump({
        'study': {'name': 'fuzz', 'n_trials': 1, 'sampler': {'type': 'random'}},
        'target': {'mode': 'inprocess', 'pipeline': 'kiss'},
        'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.5, 'high': 2.0}},
        'fixed': {'registration.max_num_threads': 1},
        'data': {'train': [str(inputs()['bag'])]}, 'objective': {'metric': 'rpe'}}))
    return path


TUNE_FLAGS = {'--n-trials': st.sampled_from(['0', '-1', '1', '2', 'x', '']),
              '--timeout-min': st.sampled_from(['0', '-1', 'nan', 'inf', '0.01', 'x']),
              '--storage': st.sampled_from(['', 'bogus://', 'sqlite:///', 'journal:///',
                                            'postgresql://u:pw@127.0.0.1:9/x', *ODD_NAMES]),
              '--study': st.sampled_from(['', 's', *ODD_NAMES]),
              '--workers': st.sampled_from(['0', '-1', '1', 'x']),
              '--network': st.sampled_from(['auto', 'loopback', 'inherit', 'lan']),
              '--new-study': st.none(), '--force-resume': st.none()}


@st.composite
def tune_argvs(draw) -> tuple[list[str], Path]:
    out = Path(tempfile.mkdtemp(prefix='out_')) / draw(st.sampled_from(['o', *ODD_NAMES]))
    config = draw(st.sampled_from([str(tune_config()), *(str(inputs()[k]) for k in
                                                          ('text', 'binary', 'missing'))]))
    argv = ['tune', config, '--out', str(out)]
    for flag in draw(st.lists(st.sampled_from(sorted(TUNE_FLAGS)), max_size=4, unique=True)):
        value = draw(TUNE_FLAGS[flag])
        argv += [flag] if value is None else [flag, value]
    return argv, out


@pytest.mark.slow  # a study of one trial per input
@FUZZ
@given(tune_argvs())
def test_tune(case):
    _runs_cleanly(*case, own_process=True)
