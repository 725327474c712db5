"""A storage URL's secrets stay out of what we show and of the node we start; every command
opens a storage the way ``tune`` does (``postgresql://``, ``journal:///``)."""

import os
import subprocess
import sys
import uuid
from pathlib import Path

import optuna
import pytest

from lidartune_ros.ros.environment import ros_environment
from lidartune_ros.ros.target import NodeProcess
from lidartune_ros.storage_url import STORAGE_ENV, mask_url, scrub

from conftest import cli, descendants, first_fast, postgres_or_skip, wait_for


@pytest.mark.parametrize('url, shown, secret', [
    ('postgresql+psycopg2://postgres:abc?def@127.0.0.1:5432/test',
     'postgresql+psycopg2://postgres:***@127.0.0.1:5432/test', 'abc?def'),
    ('postgresql://u:a#b@h/db', 'postgresql://u:***@h/db', 'a#b'),
    ('postgresql://u:a b@h/db', 'postgresql://u:***@h/db', 'a b'),
    ('postgresql://u:p%40ss@h/db', 'postgresql://u:***@h/db', 'p@ss'),
    ('postgresql://u@h/db?sslpassword=zz&port=5', 'postgresql://u@h/db?port=5&sslpassword=***',
     'zz'),
    ('postgresql:/tuner:s3cret@127.0.0.1:9/nope', 'postgresql:***', 's3cret'),  # no URL
    ('sqlite:////tmp/x.db', 'sqlite:////tmp/x.db', ''),
    ('journal:////tmp/j.journal', 'journal:////tmp/j.journal', ''),
])
def test_masked_from_the_parsed_url(url, shown, secret):
    assert mask_url(url) == shown
    said = scrub(f'cannot connect to {url} (the password was {secret!r})', url)
    assert (not secret or secret not in said) and shown in said


def test_report_with_a_password_of_special_characters_shows_it_masked(tmp_path):
    url = 'postgresql+psycopg2://postgres:abc?def@127.0.0.1:9/test'
    run = cli('report', str(tmp_path), '--storage', url, '--study', 'nosuch', timeout=120)
    assert run.returncode == 2 and 'abc?def' not in run.stdout + run.stderr, run.stderr
    assert run.stderr.count('\n') == 1 and 'postgres:***@' in run.stderr


@pytest.mark.slow
@pytest.mark.parametrize('kind', ['postgresql', 'journal'])
def test_report_opens_the_storage_forms_tune_takes(tmp_path, kind, monkeypatch):
    url = postgres_or_skip() if kind == 'postgresql' else \
        f'journal:///{tmp_path / "study.journal"}'
    name = f'report_{uuid.uuid4().hex[:8]}'
    from lidartune_ros.storage_url import make_storage
    study = optuna.create_study(storage=make_storage(url), study_name=name)
    study.optimize(lambda trial: trial.suggest_float('x', 0, 1), n_trials=2)
    run = cli('report', str(tmp_path), '--storage', url, '--study', name, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    monkeypatch.setenv(STORAGE_ENV, url)  # the same URL from the environment
    run = cli('report', str(tmp_path / 'again'), '--study', name, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    assert (tmp_path / 'again' / 'trials.csv').is_file()


def _environ(pid: int) -> dict[str, str]:
    items = Path(f'/proc/{pid}/environ').read_bytes().split(b'\0')
    return dict(item.decode().split('=', 1) for item in items if b'=' in item)


def test_the_node_and_its_guard_get_no_storage_url(tmp_path):
    env = {**ros_environment(), STORAGE_ENV: 'postgresql://u:s3cret@h/db'}
    process = NodeProcess(['sleep', '30'], env, tmp_path / 'node.log')
    try:
        assert wait_for(lambda: descendants(process.proc.pid), 10)
        for pid in [process.proc.pid, *descendants(process.proc.pid)]:
            seen = _environ(pid)
            assert STORAGE_ENV not in seen and 's3cret' not in ' '.join(seen.values()), pid
            assert seen['ROS_DOMAIN_ID'] == env['ROS_DOMAIN_ID']
    finally:
        process.stop()
    assert os.environ.get(STORAGE_ENV) is None


@pytest.mark.parametrize('name', first_fast('plain', 'a?b#c', '%41', '{b: 1}'))
def test_report_of_no_study_leaves_no_database_behind(tmp_path, name):
    out = tmp_path / name
    run = cli('report', str(out), '--study', 's', timeout=120)
    assert run.returncode == 2 and 'no study storage at' in run.stderr, run.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # nor in a folder of its name


def test_sqlite_url_keeps_the_characters_of_a_folders_name(tmp_path):
    from sqlalchemy.engine import make_url

    from lidartune_ros.storage_url import sqlite_url
    for name in ('a?b#c', '%41', 'x y', '{b: 1}'):
        path = tmp_path / name / 'study.db'
        assert make_url(sqlite_url(path)).database == str(path)


def test_a_sqlite_study_is_written_ahead_and_read_by_another_process_while_open(tmp_path):
    from lidartune_ros.storage_url import make_storage, sqlite_url
    url = sqlite_url(tmp_path / 'study.db')
    study = optuna.create_study(study_name='wal', storage=make_storage(url))
    study.optimize(lambda trial: trial.suggest_float('x', 0, 1), n_trials=3)
    with make_storage(url).engine.connect() as conn:
        mode = conn.exec_driver_sql('PRAGMA journal_mode').scalar()
        sync = conn.exec_driver_sql('PRAGMA synchronous').scalar()
    assert (mode, sync) == ('wal', 1)  # 1: NORMAL, synced at checkpoints, not every commit
    script = ('import optuna, sys; s = optuna.load_study(study_name="wal", storage=sys.argv[1]); '
              'print(len(s.trials))')
    read = subprocess.run([sys.executable, '-c', script, url], capture_output=True, text=True,
                          timeout=60)
    assert read.stdout.strip() == '3', read.stderr[-2000:]
