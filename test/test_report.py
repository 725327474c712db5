"""The HTML report: every figure written and rendered (headless Chromium when installed)."""

import json
import re
import shutil
import subprocess

import numpy as np
import optuna
import pytest

from lidartune_ros.data.trajectory import Trajectory, write_tum
from lidartune_ros.report.html import write_report
from lidartune_ros.report.outputs import label_study, write_summary_json

from conftest import cli

CHROMIUM = shutil.which('chromium') or shutil.which('chromium-browser')


@pytest.fixture
def study_out(tmp_path, small_seq):
    study = optuna.create_study(storage=f'sqlite:///{tmp_path / "study.db"}', study_name='r',
                                sampler=optuna.samplers.RandomSampler(seed=0))
    label_study(study, 'kitti', '%', False, '/kiss_icp_node', lengths=[5.0, 10.0, 20.0])
    study.enqueue_trial({'mapping.voxel_size': 1.0, 'k': 5, 'registration.kind': 'gicp',
                         'data.deskew': True}, user_attrs={'baseline': True})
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
    study.set_user_attr('summary', write_summary_json(
        tmp_path, 'r', 'kitti', '%', [('small_test', 'test', 1.2, 0.8)], {}))
    return tmp_path, study


def _figures(page: str) -> dict[str, str]:
    """Each image of the page: its file name -> its caption (what the axes show)."""
    return {src.split('/')[-1]: alt for src, alt in
            re.findall(r'<img src="([^"]+)" alt="([^"]*)"', page)}


def test_report_has_every_figure_the_tables_and_labelled_axes(study_out):
    out, study = study_out
    page = write_report(out, study).read_text()
    figures = _figures(page)
    assert {'history.png', 'importances.png', 'param_mapping.voxel_size.png', 'param_k.png',
            'param_registration.kind.png', 'param_data.deskew.png',
            'trajectory_small_test.png', 'segment_errors.png'} <= set(figures)
    for name in figures:
        assert (out / 'report' / name).stat().st_size > 1000
    assert figures['history.png'] == 'kitti [%] vs trial'
    assert figures['param_data.deskew.png'] == 'kitti [%] vs data.deskew'
    assert figures['trajectory_small_test.png'] == 'y [m] vs x [m]'
    assert figures['segment_errors.png'] == 'translation error [%] vs segment length [m]'
    assert '1 x node died' in page and '-33.3 %' in page
    table = re.search(r'<table class="params">(.*?)</table>', page)[1]
    best = study.best_trial
    assert f'<th>baseline (trial 0)</th><th>best (trial {best.number})</th>' in table
    assert f'<td>mapping.voxel_size</td><td>1</td><td>{best.params["mapping.voxel_size"]:.4g}' \
        in table


@pytest.mark.parametrize(('name', 'ticks'), [('data.deskew', ['False', 'True']),
                                             ('registration.kind', ['gicp', 'ndt'])])
def test_bool_and_categorical_parameters_are_drawn_per_choice(study_out, name, ticks):
    """A column per choice, not a 0.0-1.0 axis."""
    import matplotlib.pyplot as plt

    from lidartune_ros.report.figures import draw_parameter
    fig = draw_parameter(study_out[1], name, 'kitti [%]')
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ticks
    assert ax.get_xlim() == (-0.5, 1.5)
    plt.close(fig)


def test_the_sampling_density_is_scipys_gaussian_kde():
    from scipy.stats import gaussian_kde

    from lidartune_ros.report.figures import density
    x = np.random.default_rng(3).lognormal(0.0, 0.5, 23)
    grid = np.linspace(x.min() - 1.0, x.max() + 1.0, 101)
    np.testing.assert_allclose(density(x, grid), gaussian_kde(x)(grid), rtol=1e-9, atol=1e-15)


@pytest.mark.slow
def test_pruned_studies_show_the_intermediate_values(tmp_path):
    study = optuna.create_study(storage=f'sqlite:///{tmp_path / "p.db"}', study_name='p')
    for number in range(6):
        trial = study.ask()
        trial.suggest_float('x', 0, 1)
        for step in range(3 if number % 2 == 0 else 1):
            trial.report(1.0 + number + step, step)
        study.tell(trial, 1.0 + number if number % 2 == 0 else None,
                   state=None if number % 2 == 0 else optuna.trial.TrialState.PRUNED)
    page = write_report(tmp_path, study).read_text()
    assert _figures(page)['intermediate.png'] == 'objective vs training run (step)'
    assert 'No final evaluation yet' in page  # no summary: the figures of the trials so far


@pytest.mark.slow
def test_lidartune_report_finds_the_study_where_the_tune_put_it(study_out, tmp_path):
    out, study = study_out
    elsewhere = tmp_path / 'db'
    elsewhere.mkdir()
    storage = f'sqlite:///{elsewhere / "s.db"}'
    optuna.copy_study(from_study_name='r', from_storage=f'sqlite:///{out / "study.db"}',
                      to_storage=storage)
    (out / 'study.db').unlink()
    (out / 'summary.json').unlink()  # what a Ctrl-C before the end leaves: the study only
    (out / 'study.json').write_text(json.dumps({'study': 'r', 'storage': storage}))
    result = cli('report', str(out))
    assert result.returncode == 0, result.stderr
    assert '-33.3 %' in (out / 'report.html').read_text()
    (out / 'study.json').write_text(json.dumps(
        {'study': 'r', 'storage': 'postgresql://tuner:***@db-host/studies'}))
    result = cli('report', str(out))
    assert result.returncode == 2 and 'Traceback' not in result.stderr
    assert result.stderr.strip().endswith('give its password with --storage URL or '
                                          '$LIDARTUNE_STORAGE')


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
    rendered = _figures(dom.stdout)  # as Chromium built the page
    assert rendered['history.png'] == 'kitti [%] vs trial' and len(rendered) >= 8
    assert '<table class="params">' in dom.stdout and '<table class="results">' in dom.stdout
    shot = subprocess.run([CHROMIUM, '--headless', '--no-sandbox', '--disable-gpu',
                           '--disable-background-networking', '--no-first-run',
                           f'--user-data-dir={tmp_path / "profile2"}', '--window-size=1200,2400',
                           f'--screenshot={out / "report.png"}', page.as_uri()],
                          capture_output=True, text=True, timeout=120)
    assert (out / 'report.png').stat().st_size > 10_000, shot.stderr[-2000:]


def test_names_reach_the_tables_as_text(study_out):
    """A ``|`` or HTML in a sequence name or a failure stays text in one cell."""
    from lidartune_ros.report.outputs import write_summary
    out, study = study_out
    name, reason = 'a|b<script>x</script>', 'died | <b>badly</b>'
    rows = [(name, 'train', 1.0, 0.5), ('plain', 'test', 2.0, 1.0)]
    study.set_user_attr('summary', write_summary_json(out, 'r', 'kitti', '%', rows,
                                                      {name: reason}))
    text = write_summary(out, study, optuna.load_study(
        study_name='r', storage=f'sqlite:///{out / "study.db"}').best_trial, 'kitti', '%', rows,
        {name: reason})
    table = [line for line in text.splitlines() if line.startswith('| ')]
    assert all(len(re.split(r'(?<!\\)\|', line)) == 7 for line in table), table  # 5 cells
    assert '<script>' not in text and '<b>' not in text
    assert 'a\\|b&lt;script&gt;x&lt;/script&gt;' in text
    page = write_report(out, study).read_text()
    cells = re.findall(r'<td>([^<]*)</td>', page.split('class="results"')[1].split('</table>')[0])
    assert 'a|b&lt;script&gt;x&lt;/script&gt;' in cells and len(cells) == 4 * 5  # 2 rows, 2 means
    assert '<script>x' not in page and 'died | &lt;b&gt;badly&lt;/b&gt;' in page


def test_a_trial_lost_mid_way_is_a_fail_with_a_reason(study_out):
    """A FAIL left by a killed worker (no reason of ours) says so in trials.csv and the page."""
    import csv

    from lidartune_ros.report.outputs import write_trials_csv
    from lidartune_ros.study_attrs import LOST
    out, study = study_out
    lost = study.ask()
    lost.suggest_float('mapping.voxel_size', 0.2, 2.0)
    study._storage.set_trial_state_values(lost._trial_id, optuna.trial.TrialState.FAIL)
    write_trials_csv(out / 'trials.csv', study)
    reasons = {int(r['number']): r['fail_reason'] for r in csv.DictReader(open(out / 'trials.csv'))
               if r['state'] == 'FAIL'}
    assert reasons[lost.number] == LOST and sorted(reasons.values()) == sorted([LOST, 'node died'])
    page = write_report(out, study).read_text()
    assert f'1 x {LOST}' in page and '1 x node died' in page
