"""optuna-dashboard on a study the tuner wrote: its WSGI app in-process, as its server runs it."""

import json
from wsgiref.util import setup_testing_defaults

import pytest
from test_study_loop import _tuner

optuna_dashboard = pytest.importorskip('optuna_dashboard')


def _get(app, path: str) -> dict:
    environ: dict = {}
    setup_testing_defaults(environ)
    environ['PATH_INFO'] = path
    status = []
    body = b''.join(app(environ, lambda code, headers, exc_info=None: status.append(code)))
    assert status == ['200 OK'], body[:500]
    return json.loads(body)


def test_the_dashboard_shows_the_trials_with_the_objective_named(tmp_path):
    tuner, _ = _tuner(tmp_path, n_trials=4)
    tuner.run(4)
    app = optuna_dashboard.wsgi(f'sqlite:///{tmp_path / "s.db"}')  # README: optuna-dashboard URL
    [summary] = _get(app, '/api/studies')['study_summaries']
    assert summary['study_name'] == 'fake'
    attrs = {a['key']: a['value'] for a in summary['user_attrs']}
    assert attrs['metric'] == 'rpe' and attrs['unit'] == 'm', attrs
    study = _get(app, f'/api/studies/{summary["study_id"]}')
    assert study['objective_names'] == ['rpe [m]']
    assert [t['number'] for t in study['trials']] == [0, 1, 2, 3]
    assert {p['name'] for p in study['trials'][0]['params']} == {'x'}
