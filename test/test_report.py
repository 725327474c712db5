"""The HTML report: every figure written and rendered (headless Chromium when installed)."""

import re
import shutil
import subprocess

import numpy as np
import optuna
import pytest

from lidartune_ros.html_report import write_report
from lidartune_ros.report import write_summary_json
from lidartune_ros.trajectory import Trajectory, write_tum

CHROMIUM = shutil.which('chromium') or shutil.which('chromium-browser')


@pytest.fixture
def study_out(tmp_path, small_seq):
    study = optuna.create_study(storage=f'sqlite:///{tmp_path / "study.db"}', study_name='r',
                                sampler=optuna.samplers.RandomSampler(seed=0))
    for _ in range(8):
        trial = study.ask()
        x, n = trial.suggest_float('mapping.voxel_size', 0.2, 2.0), trial.suggest_int('k', 1, 9)
        kind = trial.suggest_categorical('registration.kind', ['gicp', 'ndt'])  # strings
        deskew = trial.suggest_categorical('data.deskew', [False, True])
        study.tell(trial, (x - 1.0) ** 2 + 0.01 * n + 0.1 * (kind == 'ndt') + 0.05 * deskew)
    trial = study.ask()
    trial.suggest_float('mapping.voxel_size', 0.2, 2.0)
    trial.set_user_attr('fail_reason', 'node died')
    study.tell(trial, state=optuna.trial.TrialState.FAIL)
    folder = tmp_path / 'trajectories'
    folder.mkdir()
    gt = small_seq.gt
    drift = gt.poses.copy()
    drift[:, 1, 3] += np.linspace(0, 1, len(gt))
    for label, poses in (('gt', gt.poses), ('baseline', drift), ('best', gt.poses)):
        write_tum(folder / f'small_test_{label}.tum', Trajectory(gt.stamps_ns, poses))
    write_summary_json(tmp_path, 'r', 'kitti', '%', [('small_test', 'test', 1.2, 0.8)], {})
    return tmp_path, study


def test_report_has_every_figure_and_the_table(study_out):
    out, study = study_out
    page = write_report(out, study).read_text()
    images = re.findall(r'<img src="([^"]+)"', page)
    names = {p.split('/')[-1] for p in images}
    assert {'history.png', 'importances.png', 'param_mapping.voxel_size.png', 'param_k.png',
            'param_registration.kind.png', 'param_data.deskew.png',
            'trajectory_small_test.png'} <= names
    for src in images:
        assert (out / src).stat().st_size > 1000
    assert '1 x node died' in page and '-33.3 %' in page


@pytest.mark.skipif(CHROMIUM is None, reason='chromium not installed (.ci/run installs it)')
def test_every_image_renders_in_headless_chromium(study_out, tmp_path):
    out, study = study_out
    page = write_report(out, study)
    dom = subprocess.run([CHROMIUM, '--headless', '--no-sandbox', '--disable-gpu',
                          '--disable-background-networking', '--disable-component-update',
                          '--disable-sync', '--no-first-run', '--allow-file-access-from-files',
                          f'--user-data-dir={tmp_path / "profile"}', '--virtual-time-budget=5000',
                          '--dump-dom', page.as_uri()],
                         capture_output=True, text=True, timeout=120)
    assert 'data-images-ok="true"' in dom.stdout, dom.stderr[-2000:]
    shot = subprocess.run([CHROMIUM, '--headless', '--no-sandbox', '--disable-gpu',
                           '--disable-background-networking', '--no-first-run',
                           f'--user-data-dir={tmp_path / "profile2"}', '--window-size=1200,2400',
                           f'--screenshot={out / "report.png"}', page.as_uri()],
                          capture_output=True, text=True, timeout=120)
    assert (out / 'report.png').stat().st_size > 10_000, shot.stderr[-2000:]
