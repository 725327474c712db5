"""``OUT/report.html``: the study as a reviewer would put it in a paper (plus its PNGs).

Baseline and best parameters side by side, the Table I/II layout, optimisation history,
intermediate values (pruning), parameter importances, sampled values vs objective with the
sampling density (the paper's Fig. 1), top-view trajectories, the KITTI devkit's error vs
segment length, the Pareto front, and pruned/failed trials with their reasons. Everything
comes from the study (its attributes hold metric, unit and the final evaluation), so a report
can be rewritten from the storage alone.
"""

import json
import warnings
from collections import Counter
from pathlib import Path
from typing import Any

import jinja2
import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import optuna  # noqa: E402
from scipy.stats import gaussian_kde  # noqa: E402

from lidartune_ros.atomic import atomic_open, write_atomic  # noqa: E402
from lidartune_ros.data.trajectory import read_tum  # noqa: E402
from lidartune_ros.errors import MetricError  # noqa: E402
from lidartune_ros.metrics.kitti import kitti_segments  # noqa: E402
from lidartune_ros.report.outputs import (  # noqa: E402
    INTERRUPTED,
    best_trial,
    summary_cells,
)
from lidartune_ros.study_attrs import (  # noqa: E402
    BASELINE,
    DEFINITION,
    FAIL_REASON,
    LENGTHS,
    METRIC,
    STEPS,
    SUMMARY,
    UNIT,
)

COMPLETE = optuna.trial.TrialState.COMPLETE
_TEMPLATES = jinja2.Environment(loader=jinja2.PackageLoader('lidartune_ros.report'),
                                autoescape=True, keep_trailing_newline=True,
                                undefined=jinja2.StrictUndefined)
Figure = tuple[str, str]  # the PNG's file name, what its axes show


def _save(fig, path: Path, bottom: float = 0.0) -> Figure:
    """``bottom``: the fraction of the height kept free below the axes (a figure legend)."""
    fig.tight_layout(rect=(0.0, bottom, 1.0, 1.0))
    with atomic_open(path, 'wb') as out:
        fig.savefig(out, format='png', dpi=110)
    axes = '; '.join(f'{ax.get_ylabel()} vs {ax.get_xlabel()}' for ax in fig.axes
                     if ax.get_xlabel() and ax.get_ylabel())
    plt.close(fig)
    return path.name, axes


def _history(study: optuna.Study, label: str, folder: Path) -> Figure | None:
    done = [t for t in study.trials if t.state == COMPLETE]
    if not done:
        return None
    numbers = [t.number for t in done]
    values = [t.values[0] for t in done]
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(numbers, values, 'o', ms=4, label='trial')
    ax.step(numbers, np.minimum.accumulate(values), where='post', color='C3', label='best so far')
    ax.set_xlabel('trial')
    ax.set_ylabel(label)
    ax.legend()
    return _save(fig, folder / 'history.png')


def _intermediate(study: optuna.Study, label: str, folder: Path) -> Figure | None:
    """Each trial's score after each training run: where the pruner cut."""
    trials = [t for t in study.trials if len(t.intermediate_values) > 1
              or t.state == optuna.trial.TrialState.PRUNED]
    if not any(t.state == optuna.trial.TrialState.PRUNED for t in trials):
        return None
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for t in trials:
        steps = sorted(t.intermediate_values)
        pruned = t.state == optuna.trial.TrialState.PRUNED
        ax.plot(steps, [t.intermediate_values[s] for s in steps], 'x--' if pruned else 'o-',
                color='0.6' if pruned else 'C0', ms=4, lw=0.8)
    ax.plot([], [], 'o-', color='C0', label='completed')
    ax.plot([], [], 'x--', color='0.6', label='pruned')
    ax.set_xlabel(f"{study.user_attrs.get(STEPS, 'training run')} (step)")
    ax.set_ylabel(label)
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.legend()
    return _save(fig, folder / 'intermediate.png')


def _importances(study: optuna.Study, folder: Path) -> Figure | None:
    try:
        with warnings.catch_warnings():  # PED-ANOVA says it ranks for low targets: we minimise
            warnings.simplefilter('ignore', UserWarning)
            scores = optuna.importance.get_param_importances(
                study, target=(lambda t: t.values[0]) if len(study.directions) > 1 else None)
    except (RuntimeError, ValueError):
        return None  # too few completed trials, or nothing varied
    fig, ax = plt.subplots(figsize=(6.4, 0.9 + 0.4 * len(scores)))
    names = list(scores)[::-1]
    ax.barh(names, [scores[n] for n in names])
    ax.set_xlabel("importance (Optuna's default evaluator)")
    ax.set_ylabel('parameter')
    return _save(fig, folder / 'importances.png')


def _parameter(study: optuna.Study, name: str, label: str, folder: Path) -> Figure | None:
    fig = draw_parameter(study, name, label)
    return None if fig is None else _save(fig, folder / f'param_{name.replace("/", "_")}.png')


def draw_parameter(study: optuna.Study, name: str, label: str):
    """Sampled values of ``name`` vs the objective: a column per choice for bool and
    categorical parameters, else a scatter over the sampling density."""
    done = [t for t in study.trials if t.state == COMPLETE and name in t.params]
    values = [t.params[name] for t in done]
    y = np.array([t.values[0] for t in done])
    if len(values) < 2:
        return None
    fig, ax = plt.subplots(figsize=(4.8, 3.4))
    choices = _choices(study, name, values)
    if choices is not None:  # bool / categorical: a column of points per choice, its median
        index = np.array([choices.index(v) for v in values])
        jitter = np.random.default_rng(0).uniform(-0.12, 0.12, len(index))
        ax.scatter(index + jitter, y, s=14, label='trial')
        for i in range(len(choices)):
            if np.any(index == i):
                median = float(np.median(y[index == i]))
                ax.plot([i - 0.3, i + 0.3], [median, median], color='C3', lw=2,
                        label='median' if i == index.min() else None)
        ax.set_xticks(range(len(choices)), [str(c) for c in choices])
        ax.set_xlim(-0.5, len(choices) - 0.5)
        ax.legend(fontsize='small')
    else:
        x = np.array(values, dtype=float)
        ax.scatter(x, y, s=14, label='trial')
        if np.ptp(x) > 0 and len(np.unique(x)) > 2:  # what the sampler tried
            grid = np.linspace(x.min(), x.max(), 200)
            twin = ax.twinx()
            twin.fill_between(grid, gaussian_kde(x)(grid), alpha=0.25, color='C1')
            twin.set_yticks([])
            ax.set_zorder(twin.get_zorder() + 1)  # points above the density
            ax.patch.set_visible(False)
            ax.fill_between([], [], color='C1', alpha=0.25, label='sampling density')
            ax.legend(fontsize='small')
    ax.set_xlabel(name)
    ax.set_ylabel(label)
    return fig


def _choices(study: optuna.Study, name: str, values: list) -> list | None:
    """The choices of a categorical parameter (bools included), else None."""
    for trial in study.trials:
        dist = trial.distributions.get(name)
        if isinstance(dist, optuna.distributions.CategoricalDistribution):
            return list(dist.choices)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return None
    return sorted(set(values), key=str)


def _tum_paths(out: Path, name: str) -> dict[str, Path] | None:
    tum = out / 'trajectories'
    paths = {label: tum / f'{name}_{label}.tum' for label in ('gt', 'baseline', 'best')}
    return paths if all(p.is_file() for p in paths.values()) else None


def _trajectories(out: Path, name: str, folder: Path) -> Figure | None:
    """Top view, the axes sized to the path, the legend below it."""
    paths = _tum_paths(out, name)
    if paths is None:
        return None
    tracks = {label: read_tum(path).relative_to_first().positions[:, :2]
              for label, path in paths.items()}
    every = np.concatenate(list(tracks.values()))
    span = np.maximum(np.ptp(every, axis=0), 1.0)
    ratio = float(np.clip(span[1] / span[0], 0.25, 2.0))  # height / width of the path
    height = 1.8 + 5.0 * ratio
    fig, ax = plt.subplots(figsize=(6.4, height))
    for (label, xy), style in zip(tracks.items(), ('k-', 'C0--', 'C3-')):
        ax.plot(xy[:, 0], xy[:, 1], style, label={'gt': 'ground truth'}.get(label, label))
    ax.plot(0, 0, 'ko', ms=4)
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_title(name)
    fig.legend(*ax.get_legend_handles_labels(), loc='lower center', ncol=3, frameon=False)
    return _save(fig, folder / f'trajectory_{name}.png', bottom=0.45 / height)


def _segment_errors(out: Path, rows: list, lengths: list[float], folder: Path) -> Figure | None:
    """The KITTI devkit's plot: translation error vs segment length, baseline and best."""
    if not lengths:
        return None
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    drawn = False
    for split, style in (('train', ':'), ('test', '-')):
        tums = [p for p in (_tum_paths(out, r[0]) for r in rows if r[1] == split) if p]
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
    return _save(fig, folder / 'segment_errors.png')


def _pareto(study: optuna.Study, label: str, folder: Path) -> Figure | None:
    if len(study.directions) < 2:
        return None
    done = [t for t in study.trials if t.state == COMPLETE]
    front = {t.number for t in study.best_trials}
    fig, ax = plt.subplots(figsize=(5.2, 3.6))
    for on_front, style in ((False, 'C0o'), (True, 'C3o')):
        pts = [t.values for t in done if (t.number in front) == on_front]
        if pts:
            ax.plot(*zip(*pts), style, ms=5, label='Pareto front' if on_front else 'trial')
    ax.set_xlabel(label)
    ax.set_ylabel('ms per scan')
    ax.legend()
    return _save(fig, folder / 'pareto.png')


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


def _figures(out: Path, study: optuna.Study, metric: str, label: str,
             rows: list) -> list[tuple]:
    """(title, PNG name, what its axes show) of every figure the study has data for."""
    folder = out / 'report'
    folder.mkdir(exist_ok=True)
    images = [('Optimisation history', _history(study, label, folder)),
              ('Intermediate values (pruning)', _intermediate(study, label, folder)),
              ('Parameter importances', _importances(study, folder))]
    params = sorted({n for t in study.trials for n in t.params})
    images += [(f'{n}: sampled values vs objective', _parameter(study, n, label, folder))
               for n in params]
    images += [(f'Trajectories, {row[0]} ({row[1]})', _trajectories(out, row[0], folder))
               for row in rows]
    if metric == 'kitti':
        images.append(('KITTI error vs segment length',
                       _segment_errors(out, rows, study.user_attrs.get(LENGTHS, []), folder)))
    images.append(('Pareto front', _pareto(study, label, folder)))
    return [(title, *figure) for title, figure in images if figure]


def write_report(out: Path, study: optuna.Study) -> Path:
    """Write ``out/report.html`` and its PNGs from the study (and its trajectories in out)."""
    summary = _summary(out, study)
    attrs = study.user_attrs
    metric = attrs.get(METRIC) or (summary or {}).get('metric', 'objective')
    unit = attrs.get(UNIT) or (summary or {}).get('unit', '')
    label = f'{metric} [{unit}]' if unit else metric
    rows = summary['rows'] if summary else []
    reasons = Counter(t.user_attrs.get(FAIL_REASON, 'pruned' if t.state.name == 'PRUNED'
                                       else '') for t in study.trials
                      if t.state.name in ('FAIL', 'PRUNED'))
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
        reasons=list(reasons.items()), figures=_figures(out, study, metric, label, rows))
    path = out / 'report.html'
    write_atomic(path, page)
    return path
