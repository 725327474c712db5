"""``--out``: one tune at a time on it, the lock released however the tune ends."""

import fcntl
import subprocess
import time

import yaml

from lidartune_ros.outdir import LOCK

from conftest import cli, lidartune


def _config(tmp_path, train, test, n_trials: int):
    path = tmp_path / 'c.yaml'
    path.write_text(yaml.safe_dump({
        'study': {'name': 'busy', 'n_trials': n_trials, 'sampler': {'type': 'random'}},
        'target': {'mode': 'inprocess', 'pipeline': 'kiss'},
        'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.5, 'high': 2.0}},
        'fixed': {'registration.max_num_threads': 1},
        'data': {'train': [str(train)], 'test': [str(test)]}, 'objective': {'metric': 'rpe'}}))
    return path


def test_a_second_tune_on_the_same_out_is_refused_until_the_first_ends(tmp_path, small_bag,
                                                                        test_bag):
    config, out = _config(tmp_path, small_bag, test_bag, 8), tmp_path / 'out'
    first = subprocess.Popen(lidartune('tune', str(config), '--out', str(out)),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not (out / 'study.db').exists() and time.monotonic() < deadline:
            time.sleep(0.1)  # the study opened: the first holds the lock
        second = cli('tune', str(config), '--out', str(out))
        assert second.returncode == 2, second.stderr[-2000:]
        assert second.stderr.strip().splitlines() == [
            f'lidartune: error: --out {out}: a tune is running on it (pid {first.pid}); wait '
            f'for it to end, or give another --out']
    finally:
        first.kill()  # SIGKILL: no clean-up of ours runs, the kernel drops the lock
        first.wait()
    with open(out / LOCK) as lock:  # the kernel dropped it with the process
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
