"""The report's PNGs: optimisation history, intermediate values (pruning), parameter
importances, sampled values vs objective over the sampling density (the paper's Fig. 1),
top-view trajectories, the Pareto front."""

import contextlib
import warnings
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import optuna  # noqa: E402
from optuna.visualization.matplotlib import (  # noqa: E402
    plot_optimization_history,
    plot_param_importances,
    plot_pareto_front,
)

from lidartune_ros.atomic import atomic_open  # noqa: E402
from lidartune_ros.data.trajectory import read_tum  # noqa: E402
from lidartune_ros.study_attrs import STEPS  # noqa: E402

COMPLETE = optuna.trial.TrialState.COMPLETE
Figure = tuple[str, str]  # the PNG's file name, what its axes show


def save(fig, path: Path, bottom: float = 0.0) -> Figure:
    """``bottom``: the fraction of the height kept free below the axes (a figure legend)."""
    fig.tight_layout(rect=(0.0, bottom, 1.0, 1.0))
    with atomic_open(path, 'wb') as out:
        fig.savefig(out, format='png', dpi=110)
    axes = '; '.join(f'{ax.get_ylabel()} vs {ax.get_xlabel()}' for ax in fig.axes
                     if ax.get_xlabel() and ax.get_ylabel())
    plt.close(fig)
    return path.name, axes


@contextlib.contextmanager
def _optuna_plot():
    """Optuna's matplotlib plots: their experimental warning silenced, and the ggplot style
    they switch on kept to them (the rcParams are restored after)."""
    with warnings.catch_warnings(), matplotlib.rc_context():
        warnings.simplefilter('ignore', optuna.exceptions.ExperimentalWarning)
        yield


def history(study: optuna.Study, label: str, folder: Path) -> Figure | None:
    if not any(t.state == COMPLETE for t in study.trials):
        return None
    with _optuna_plot():
        ax = plot_optimization_history(
            study, target=(lambda t: t.values[0]) if len(study.directions) > 1 else None,
            target_name=label)
        ax.set_xlabel('trial')
        ax.xaxis.get_major_locator().set_params(integer=True)
        ax.set_title('')
        return save(ax.figure, folder / 'history.png')


def intermediate(study: optuna.Study, label: str, folder: Path) -> Figure | None:
    """Each trial's score after each training run: where the pruner cut (completed and
    pruned trials told apart; Optuna's plot gives each trial its own colour and legend)."""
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
    return save(fig, folder / 'intermediate.png')


def importances(study: optuna.Study, folder: Path) -> Figure | None:
    if sum(t.state == COMPLETE for t in study.trials) < 2:
        return None
    with _optuna_plot():
        warnings.simplefilter('ignore', UserWarning)  # PED-ANOVA: it ranks for low targets
        try:
            ax = plot_param_importances(
                study, target=(lambda t: t.values[0]) if len(study.directions) > 1 else None)
        except (RuntimeError, ValueError):
            return None  # nothing varied
        if not ax.patches:
            return None
        ax.set_xlabel("importance (Optuna's default evaluator)")
        ax.set_ylabel('parameter')
        ax.set_title('', loc='left')
        return save(ax.figure, folder / 'importances.png')


def parameter(study: optuna.Study, name: str, label: str, folder: Path) -> Figure | None:
    fig = draw_parameter(study, name, label)
    return None if fig is None else save(fig, folder / f'param_{name.replace("/", "_")}.png')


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
            twin.fill_between(grid, density(x, grid), alpha=0.25, color='C1')
            twin.set_yticks([])
            ax.set_zorder(twin.get_zorder() + 1)  # points above the density
            ax.patch.set_visible(False)
            ax.fill_between([], [], color='C1', alpha=0.25, label='sampling density')
            ax.legend(fontsize='small')
    ax.set_xlabel(name)
    ax.set_ylabel(label)
    return fig


def density(x: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Gaussian kernel density of the samples ``x`` at ``grid``, Scott's bandwidth: what
    ``scipy.stats.gaussian_kde`` gives in 1-D, written out because importing scipy.stats
    costs 0.7-1.1 s of CPU in every tuner that writes a report."""
    bandwidth = np.std(x, ddof=1) * len(x) ** -0.2
    z = (grid[:, None] - x[None, :]) / bandwidth
    return np.exp(-0.5 * z**2).sum(axis=1) / (len(x) * bandwidth * np.sqrt(2.0 * np.pi))


def _choices(study: optuna.Study, name: str, values: list) -> list | None:
    """The choices of a categorical parameter (bools included), else None."""
    for trial in study.trials:
        dist = trial.distributions.get(name)
        if isinstance(dist, optuna.distributions.CategoricalDistribution):
            return list(dist.choices)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return None
    return sorted(set(values), key=str)


def tum_paths(out: Path, name: str) -> dict[str, Path] | None:
    tum = out / 'trajectories'
    paths = {label: tum / f'{name}_{label}.tum' for label in ('gt', 'baseline', 'best')}
    return paths if all(p.is_file() for p in paths.values()) else None


def trajectories(out: Path, name: str, folder: Path) -> Figure | None:
    """Top view, the axes sized to the path, the legend below it."""
    paths = tum_paths(out, name)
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
    return save(fig, folder / f'trajectory_{name}.png', bottom=0.45 / height)


def pareto(study: optuna.Study, label: str, folder: Path) -> Figure | None:
    if len(study.directions) < 2 or not any(t.state == COMPLETE for t in study.trials):
        return None
    with _optuna_plot():
        ax = plot_pareto_front(study, target_names=[label, 'ms per scan'])
        ax.set_title('')
        return save(ax.figure, folder / 'pareto.png')
