"""``OUT/report.html``: the study as a reviewer would put it in a paper (plus its PNGs).

Baseline and best parameters side by side, the Table I/II layout, the figures
(:mod:`lidartune_ros.report.figures`; the KITTI devkit's error vs segment length here), and
pruned/failed trials with their reasons. Everything comes from the study (its attributes hold
metric, unit and the final evaluation), so a report can be rewritten from the storage alone.
"""

import json
from collections import Counter
from pathlib import Path
from typing import Any

import jinja2
import matplotlib.pyplot as plt  # its backend chosen by report.figures
import numpy as np
import optuna

from lidartune_ros.atomic import write_atomic
from lidartune_ros.data.trajectory import read_tum
from lidartune_ros.errors import MetricError
from lidartune_ros.metrics.kitti import kitti_segments
from lidartune_ros.report import figures
from lidartune_ros.report.outputs import INTERRUPTED, best_trial, summary_cells
from lidartune_ros.study_attrs import (
    BASELINE,
    DEFINITION,
    LENGTHS,
    METRIC,
    SUMMARY,
    UNIT,
    fail_reason,
)

_TEMPLATES = jinja2.Environment(loader=jinja2.PackageLoader('lidartune_ros.report'),
                                autoescape=True, keep_trailing_newline=True,
                                undefined=jinja2.StrictUndefined)


def _segment_errors(out: Path, rows: list, lengths: list[float],
                    folder: Path) -> figures.Figure | None:
    """The KITTI devkit's plot: translation error vs segment length, baseline and best."""
    if not lengths:
        return None
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    drawn = False
    for split, style in (('train', ':'), ('test', '-')):
        tums = [p for p in (figures.tum_paths(out, r[0]) for r in rows if r[1] == split) if p]
        if not tums:
            continue
        gts = [read_tum(p['gt']) for p in tums]
        for label, color in (('baseline', 'C0'), ('best', 'C3')):
            try:
                segments = kitti_segments(
                    [(gt, read_tum(p[label])) for gt, p in zip(gts, tums)], lengths)[0]
            except MetricError:
                continue  # too few poses match
            drawn_lengths = np.unique(segments.length)  # those with a segment this long
            if len(drawn_lengths):
                ax.plot(drawn_lengths, [100.0 * segments.t_err[segments.length == n].mean()
                                        for n in drawn_lengths],
                        'o' + style, color=color, label=f'{label}, {split}')
                drawn = True
    if not drawn:
        plt.close(fig)
        return None
    ax.set_xlabel('segment length [m]')
    ax.set_ylabel('translation error [%]')
    ax.legend(fontsize='small')
    return figures.save(fig, folder / 'segment_errors.png')


def _figures(out: Path, study: optuna.Study, label: str, rows: list) -> list[tuple]:
    """(title, PNG name, what its axes show) of every figure the study has data for."""
    folder = out / 'report'
    folder.mkdir(exist_ok=True)
    images = [('Optimisation history', figures.history(study, label, folder)),
              ('Intermediate values (pruning)', figures.intermediate(study, label, folder)),
              ('Parameter importances', figures.importances(study, folder))]
    params = sorted({n for t in study.trials for n in t.params})
    images += [(f'{n}: sampled values vs objective', figures.parameter(study, n, label, folder))
               for n in params]
    images += [(f'Trajectories, {row[0]} ({row[1]})', figures.trajectories(out, row[0], folder))
               for row in rows]
    if study.user_attrs.get(LENGTHS):  # a metric over segments of these lengths (kitti)
        images.append(('KITTI error vs segment length',
                       _segment_errors(out, rows, study.user_attrs[LENGTHS], folder)))
    images.append(('Pareto front', figures.pareto(study, label, folder)))
    return [(title, *figure) for title, figure in images if figure]


def _parameter_table(study: optuna.Study) -> dict | None:
    """Baseline (trial 0, the node's own values) and best values side by side."""
    base = next((t for t in study.trials if t.user_attrs.get(BASELINE)), None)
    best = best_trial(study)
    if base is None and best is None:
        return None
    fixed = study.user_attrs.get(DEFINITION, {}).get('fixed', {})
    names = sorted({*(base.params if base else {}), *(best.params if best else {})})

    def cell(trial: optuna.trial.FrozenTrial | None, name: str) -> Any:
        return '' if trial is None else trial.params.get(name, '')
    head = (f'baseline (trial {base.number})' if base else 'baseline',
            f'best (trial {best.number})' if best else 'best')
    rows = [(n, cell(base, n), cell(best, n), '' if cell(base, n) == cell(best, n) else 'changed')
            for n in names] + [(n, v, v, 'fixed') for n, v in sorted(fixed.items())]
    return {'head': head, 'rows': [[_shown(c) for c in row] for row in rows]}


def _shown(value: Any) -> str:
    return f'{value:.4g}' if isinstance(value, float) else str(value)


def _summary(out: Path, study: optuna.Study) -> dict | None:
    """The final evaluation: the study's copy, else summary.json (older tunes)."""
    if SUMMARY in study.user_attrs:
        return study.user_attrs[SUMMARY]
    path = out / 'summary.json'
    return json.loads(path.read_text()) if path.is_file() else None


def write_report(out: Path, study: optuna.Study) -> Path:
    """Write ``out/report.html`` and its PNGs from the study (and its trajectories in out)."""
    summary = _summary(out, study)
    attrs = study.user_attrs
    metric = attrs.get(METRIC) or (summary or {}).get('metric', 'objective')
    unit = attrs.get(UNIT) or (summary or {}).get('unit', '')
    label = f'{metric} [{unit}]' if unit else metric
    rows = summary['rows'] if summary else []
    reasons = Counter(fail_reason(t.user_attrs) if t.state.name == 'FAIL' else 'pruned'
                      for t in study.trials if t.state.name in ('FAIL', 'PRUNED'))
    note = ('No final evaluation yet (the study runs, or stopped before one): the figures '
            'show the trials so far.' if summary is None else
            INTERRUPTED if not summary.get('evaluated', True) else None)
    results = None
    if rows:
        head, body, means = summary_cells([tuple(r) for r in rows], unit)
        results = {'head': head, 'rows': [*body, *means]}
    page = _TEMPLATES.get_template('report.html').render(
        study_name=study.study_name, label=label, note=note,
        states=[(k.lower(), n) for k, n in Counter(t.state.name for t in study.trials).items()],
        params=_parameter_table(study), results=results,
        failures=list((summary or {}).get('failures', {}).items()),
        reasons=list(reasons.items()), figures=_figures(out, study, label, rows))
    path = out / 'report.html'
    write_atomic(path, page)
    return path
