"""``OUT/report.html``: the study as a reviewer would put it in a paper (plus its PNGs).

Optimisation history, parameter importances, sampled values vs objective with the sampling
density (the paper's Fig. 1), top-view trajectories, the Table I/II layout, the Pareto front,
and pruned/failed trials with their reasons.
"""

import html
import json
import warnings
from collections import Counter
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import optuna  # noqa: E402
from scipy.stats import gaussian_kde  # noqa: E402

from lidartune_ros.atomic import atomic_open, write_atomic  # noqa: E402
from lidartune_ros.report import summary_table  # noqa: E402
from lidartune_ros.trajectory import read_tum  # noqa: E402

COMPLETE = optuna.trial.TrialState.COMPLETE


def _save(fig, path: Path) -> str:
    fig.tight_layout()
    with atomic_open(path, 'wb') as out:
        fig.savefig(out, format='png', dpi=110)
    plt.close(fig)
    return path.name


def _history(study: optuna.Study, folder: Path) -> str:
    done = [t for t in study.trials if t.state == COMPLETE]
    numbers = [t.number for t in done]
    values = [t.values[0] for t in done]
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(numbers, values, 'o', ms=4, label='trial')
    ax.step(numbers, np.minimum.accumulate(values), where='post', color='C3', label='best so far')
    ax.set_xlabel('trial')
    ax.set_ylabel('objective')
    ax.legend()
    return _save(fig, folder / 'history.png')


def _importances(study: optuna.Study, folder: Path) -> str | None:
    try:
        with warnings.catch_warnings():  # PED-ANOVA says it ranks for low targets: we minimise
            warnings.simplefilter('ignore', UserWarning)
            scores = optuna.importance.get_param_importances(
                study, target=(lambda t: t.values[0]) if len(study.directions) > 1 else None)
    except (RuntimeError, ValueError):
        return None  # too few completed trials, or nothing varied
    fig, ax = plt.subplots(figsize=(6.4, 0.5 + 0.4 * len(scores)))
    names = list(scores)[::-1]
    ax.barh(names, [scores[n] for n in names])
    ax.set_xlabel("importance (Optuna's default evaluator)")
    return _save(fig, folder / 'importances.png')


def _parameter(study: optuna.Study, name: str, folder: Path) -> str | None:
    done = [t for t in study.trials if t.state == COMPLETE and name in t.params]
    values = [t.params[name] for t in done]
    y = np.array([t.values[0] for t in done])
    if len(values) < 2:
        return None
    fig, ax = plt.subplots(figsize=(4.8, 3.4))
    choices = _choices(study, name, values)
    if choices is not None:  # bool / categorical: one column per choice
        x = np.array([choices.index(v) for v in values], dtype=float)
        ax.set_xticks(range(len(choices)), [str(c) for c in choices])
        ax.set_xlim(-0.5, len(choices) - 0.5)
    else:
        x = np.array(values, dtype=float)
    ax.scatter(x, y, s=14, label='trial')
    ax.set_xlabel(name)
    ax.set_ylabel('objective')
    if choices is None and np.ptp(x) > 0 and len(np.unique(x)) > 2:  # what the sampler tried
        grid = np.linspace(x.min(), x.max(), 200)
        density = gaussian_kde(x)(grid)
        twin = ax.twinx()
        twin.fill_between(grid, density, alpha=0.25, color='C1', label='sampling density')
        twin.set_yticks([])
        ax.set_zorder(twin.get_zorder() + 1)  # points above the density
        ax.patch.set_visible(False)
    return _save(fig, folder / f'param_{name.replace("/", "_")}.png')


def _choices(study: optuna.Study, name: str, values: list) -> list | None:
    """The choices of a categorical parameter (bools included), else None."""
    for trial in study.trials:
        dist = trial.distributions.get(name)
        if isinstance(dist, optuna.distributions.CategoricalDistribution):
            return list(dist.choices)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return None
    return sorted(set(values), key=str)


def _trajectories(out: Path, name: str, folder: Path) -> str | None:
    tum = out / 'trajectories'
    paths = {label: tum / f'{name}_{label}.tum' for label in ('gt', 'baseline', 'best')}
    if not all(p.is_file() for p in paths.values()):
        return None
    fig, ax = plt.subplots(figsize=(4.8, 4.8))
    for (label, path), style in zip(paths.items(), ('k-', 'C0--', 'C3-')):
        xy = read_tum(path).relative_to_first().positions
        ax.plot(xy[:, 0], xy[:, 1], style, label=label)
    ax.set_aspect('equal')
    ax.set_title(name)
    ax.legend()
    return _save(fig, folder / f'trajectory_{name}.png')


def _pareto(study: optuna.Study, folder: Path) -> str | None:
    if len(study.directions) < 2:
        return None
    done = [t for t in study.trials if t.state == COMPLETE]
    front = {t.number for t in study.best_trials}
    fig, ax = plt.subplots(figsize=(5.2, 3.6))
    for on_front, style in ((False, 'C0o'), (True, 'C3o')):
        pts = [t.values for t in done if (t.number in front) == on_front]
        if pts:
            ax.plot(*zip(*pts), style, ms=5, label='Pareto front' if on_front else 'trial')
    ax.set_xlabel('error')
    ax.set_ylabel('ms per scan')
    ax.legend()
    return _save(fig, folder / 'pareto.png')


def write_report(out: Path, study: optuna.Study) -> Path:
    """Write ``out/report.html`` and its PNGs from the study and ``out/summary.json``."""
    summary = json.loads((out / 'summary.json').read_text())
    folder = out / 'report'
    folder.mkdir(exist_ok=True)
    images = [('Optimisation history', _history(study, folder)),
              ('Parameter importances', _importances(study, folder))]
    params = sorted({n for t in study.trials for n in t.params})
    images += [(f'{n}: sampled values vs objective', _parameter(study, n, folder))
               for n in params]
    images += [(f'Trajectories, {row[0]} ({row[1]})', _trajectories(out, row[0], folder))
               for row in summary['rows']]
    images.append(('Pareto front', _pareto(study, folder)))
    states = Counter(t.state.name for t in study.trials)
    reasons = Counter(t.user_attrs.get('fail_reason', 'pruned' if t.state.name == 'PRUNED'
                                       else '') for t in study.trials
                      if t.state.name in ('FAIL', 'PRUNED'))
    parts = [f'<h1>lidartune study {html.escape(study.study_name)}</h1>',
             f'<p>Objective: {html.escape(summary["metric"])} [{html.escape(summary["unit"])}],'
             ' lower is better. Trials: '
             + ', '.join(f'{n} {html.escape(k.lower())}' for k, n in states.items()) + '.</p>',
             '<h2>Baseline vs tuned (Table I/II layout)</h2>',
             _markdown_table_to_html(summary_table([tuple(r) for r in summary['rows']],
                                                   summary['unit']))]
    if summary.get('failures'):
        parts.append('<h2>Failed runs of the final evaluation</h2><ul>' + ''.join(
            f'<li>{html.escape(run)}: {html.escape(reason)}</li>'
            for run, reason in summary['failures'].items()) + '</ul>')
    if reasons:
        parts.append('<h2>Pruned and failed trials</h2><ul>' + ''.join(
            f'<li>{n} x {html.escape(r or "unknown")}</li>' for r, n in reasons.items())
            + '</ul>')
    for title, name in images:
        if name:
            parts.append(f'<h2>{html.escape(title)}</h2>'
                         f'<img src="report/{html.escape(name)}" alt="{html.escape(title)}">')
    page = ('<!DOCTYPE html><html><head><meta charset="utf-8"><title>lidartune report</title>'
            '<style>body{font-family:sans-serif;max-width:60em;margin:auto}img{max-width:100%}'
            'table{border-collapse:collapse}td,th{border:1px solid #999;padding:2px 8px}'
            '</style></head><body>' + '\n'.join(parts)
            + '<script>window.onload=()=>{document.body.dataset.imagesOk=[...document.images]'
            '.every(i=>i.complete&&i.naturalWidth>0)}</script></body></html>\n')
    path = out / 'report.html'
    write_atomic(path, page)
    return path


def _markdown_table_to_html(table: str) -> str:
    rows = [r.strip('|').split('|') for r in table.strip().splitlines() if '---' not in r]
    head, body = rows[0], rows[1:]
    return ('<table><tr>' + ''.join(f'<th>{html.escape(c.strip())}</th>' for c in head)
            + '</tr>' + ''.join('<tr>' + ''.join(
                f'<td>{html.escape(c.strip().strip("*"))}</td>' for c in r) + '</tr>'
                for r in body) + '</table>')
