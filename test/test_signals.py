"""SIGTERM in any phase of a study: the outputs of the trials completed so far are written
(trials.csv, best_params.yaml, summary.md, report.html), the exit code is 130."""

import os
import subprocess
import sys
import textwrap

import pytest
import yaml

# The study through ``lidartune tune``'s own code path, with SIGTERM sent to the process at
# one phase from a hook (a timer could not hit a phase of a few milliseconds).
SCRIPT = textwrap.dedent('''
    import os, signal, sys
    from lidartune_ros import cli
    from lidartune_ros.report import html
    from lidartune_ros.ros import tuner_node
    from lidartune_ros.tuning import evaluator, final

    phase = sys.argv[1]

    def term():
        os.kill(os.getpid(), signal.SIGTERM)

    def hooked(owner, name, when):
        original = getattr(owner, name)
        calls = []
        def wrapper(*args, **kwargs):
            calls.append(1)
            if when(len(calls)):
                term()
            return original(*args, **kwargs)
        setattr(owner, name, wrapper)

    if phase == 'before the first trial':
        hooked(tuner_node.TunerNode, 'started', lambda n: True)
    elif phase == 'mid-trial':
        hooked(evaluator.Evaluator, 'replay', lambda n: n == 2)  # trial 1's
    elif phase == 'between trials':
        hooked(tuner_node.TunerNode, 'trial_finished', lambda n: n == 2)
    elif phase == 'final evaluation':
        hooked(final, 'evaluate_split', lambda n: n == 1)
    elif phase == 'writing the report':
        hooked(html, 'write_report', lambda n: n == 1)
    sys.exit(cli.main(['tune', sys.argv[2], '--out', sys.argv[3]]))
''')
COMPLETED = {'before the first trial': 0, 'mid-trial': 1, 'between trials': 2,
             'final evaluation': 3, 'writing the report': 3}  # trials when SIGTERM comes


FAST_PHASES = ('mid-trial',)  # the others in the full suite


@pytest.mark.parametrize('phase', [phase if phase in FAST_PHASES else
                                   pytest.param(phase, marks=pytest.mark.slow)
                                   for phase in COMPLETED])
def test_sigterm_in_any_phase_keeps_the_outputs_of_the_completed_trials(tmp_path, small_bag,
                                                                         test_bag, phase):
    config, out = tmp_path / 'c.yaml', tmp_path / 'out'
    config.write_text(yaml.safe_dump({
        'study': {'name': 'term', 'n_trials': 3, 'sampler': {'type': 'random'}},
        'target': {'mode': 'inprocess', 'pipeline': 'kiss'},
        'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.5, 'high': 2.0}},
        'fixed': {'registration.max_num_threads': 1},
        'data': {'train': [str(small_bag)], 'test': [str(test_bag)]},
        'objective': {'metric': 'rpe'}}))
    run = subprocess.run([sys.executable, '-c', SCRIPT, phase, str(config), str(out)],
                         capture_output=True, text=True, timeout=300, env=os.environ.copy())
    assert run.returncode == 130, run.stderr[-3000:]
    assert 'Traceback' not in run.stderr
    assert (out / 'trials.csv').is_file()
    completed = (out / 'trials.csv').read_text().count('COMPLETE')
    assert completed == COMPLETED[phase]
    outputs = ('best_params.yaml', 'summary.md', 'report.html')
    assert all((out / name).is_file() == bool(completed) for name in outputs), \
        sorted(p.name for p in out.iterdir())
    if completed:
        assert 'Interrupted: the train values are those the trials scored' in \
            (out / 'summary.md').read_text()
