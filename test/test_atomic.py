"""Outputs are written whole or not at all."""

import os
import stat

import pytest

from lidartune_ros.atomic import atomic_open, write_atomic


def test_a_failure_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / 'report.html'
    write_atomic(path, 'old')
    with pytest.raises(RuntimeError), atomic_open(path) as out:
        out.write('half of the new')
        raise RuntimeError('crash while writing')
    assert path.read_text() == 'old'
    assert os.listdir(tmp_path) == ['report.html']


def test_the_new_file_replaces_the_old_with_the_umask_mode(tmp_path):
    path = tmp_path / 'best_params.yaml'
    write_atomic(path, 'old')
    umask = os.umask(0o022)
    try:
        write_atomic(path, 'new')
    finally:
        os.umask(umask)
    assert path.read_text() == 'new' and os.listdir(tmp_path) == ['best_params.yaml']
    assert stat.S_IMODE(path.stat().st_mode) == 0o644
