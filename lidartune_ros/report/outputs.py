"""Study outputs: best_params.yaml, trials.csv, summary.md, TUM trajectories, and what the
study itself records for ``lidartune report`` and optuna-dashboard."""

import csv
import html
import json
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import optuna
import yaml

from lidartune_ros.atomic import atomic_open, write_atomic
from lidartune_ros.data.trajectory import Trajectory, write_tum
from lidartune_ros.errors import LidartuneError, one_line
from lidartune_ros.storage_url import STORAGE_ENV, make_storage, mask_url, scrub, sqlite_url
from lidartune_ros.study_attrs import LENGTHS, METRIC, STEPS, TARGET_NODE, UNIT, fail_reason

STUDY_REF = 'study.json'  # OUT/study.json: which study, in which storage (masked)


def label_study(study: optuna.Study, metric: str, unit: str, multi_objective: bool, node: str,
                lengths: Sequence[float] = (), steps: str = 'training run') -> None:
    """Name the objectives (optuna-dashboard shows them) and record metric, unit, node and
    what a pruning step is."""
    names = [f'{metric} [{unit}]'] + (['ms per scan'] if multi_objective else [])
    if study.metric_names != names:
        with warnings.catch_warnings():  # experimental since Optuna 3.2, and still there
            warnings.simplefilter('ignore', optuna.exceptions.ExperimentalWarning)
            study.set_metric_names(names)
    attrs = {METRIC: metric, UNIT: unit, TARGET_NODE: node, LENGTHS: list(lengths), STEPS: steps}
    for key, value in attrs.items():
        if study.user_attrs.get(key) != value:
            study.set_user_attr(key, value)


def best_trial(study: optuna.Study) -> optuna.trial.FrozenTrial | None:
    """The best trial; in a multi-objective study the Pareto trial with the lowest error."""
    if len(study.directions) > 1:
        front = study.best_trials
        return min(front, key=lambda t: t.values[0]) if front else None
    try:
        return study.best_trial
    except ValueError:
        return None


def load_recorded_study(out: Path, study: str | None = None,
                        storage: str | None = None) -> optuna.Study:
    """The study a tune wrote to ``out`` (its STUDY_REF, else its study.db), ``study`` and
    ``storage`` overriding what it recorded; LidartuneError saying what is missing."""
    recorded = {}
    for name in (STUDY_REF, 'summary.json'):  # summary.json: what older tunes left
        if (out / name).is_file() and not recorded:
            try:
                recorded = json.loads((out / name).read_text())
            except (OSError, ValueError) as err:
                raise LidartuneError(f'{out / name}: unreadable ({err}); give the study '
                                     f'and its storage') from None
    name = study or recorded.get('study')
    if not name:
        raise LidartuneError(f'{out}: no {STUDY_REF} (is this the --out of a tune?); give '
                             f'the study name and its storage URL')
    url = storage or recorded.get('storage') or sqlite_url((out / 'study.db').resolve())
    if '***' in url:
        raise LidartuneError(f'the study is in {url}: give its password with --storage URL '
                             f'or ${STORAGE_ENV}')
    try:
        return optuna.load_study(study_name=name, storage=make_storage(url, create=False))
    except Exception as err:  # noqa: BLE001 - unknown study name or unreachable storage
        raise LidartuneError(f'cannot load study {name!r} from {mask_url(url)}: '
                             f'{scrub(one_line(err), url)}') from None


def write_study_ref(out: Path, study_name: str, masked_storage: str) -> None:
    write_atomic(out / STUDY_REF, json.dumps({'study': study_name, 'storage': masked_storage},
                                             indent=1))


def write_best_params(path: Path, node_name: str, values: Mapping[str, Any]) -> None:
    """ROS params-file format: ``<node>: {ros__parameters: {...}}``."""
    data = {node_name.lstrip('/'): {'ros__parameters': {k: _plain(v) for k, v in
                                                        values.items()}}}
    write_atomic(path, yaml.safe_dump(data, sort_keys=True))


def _plain(value: Any) -> Any:
    return value.item() if hasattr(value, 'item') else value


def write_trials_csv(path: Path, study: optuna.Study) -> None:
    """One row per trial: number, state, value, each parameter by its ROS name, duration_s,
    fail_reason (``trials_dataframe()`` would name them ``params_x``, ``user_attrs_...``, and
    import pandas at each tuner start)."""
    trials = study.get_trials(deepcopy=False)
    names = sorted({n for t in trials for n in t.params})
    with atomic_open(path, 'w', newline='') as out:
        writer = csv.writer(out)
        writer.writerow(['number', 'state', 'value', *names, 'duration_s', 'fail_reason'])
        for t in trials:
            duration = t.duration.total_seconds() if t.duration else ''
            value = '' if t.values is None else ';'.join(str(v) for v in t.values)
            writer.writerow([t.number, t.state.name, value,
                             *(t.params.get(n, '') for n in names), duration,
                             fail_reason(t.user_attrs) if t.state.name == 'FAIL' else ''])


Row = tuple[str, str, float | None, float | None]  # sequence, split, baseline, tuned (None: FAIL)


def _number(value: float | None) -> str:
    return 'FAIL' if value is None else f'{value:.4f}'


def _change(base: float | None, best: float | None) -> str:
    if base is None or best is None or not base:
        return 'n/a'
    return f'{100.0 * (best - base) / base:+.1f} %'


def _mean(values: list[float | None]) -> float | None:
    return None if None in values else sum(values) / len(values)


def summary_cells(rows: Sequence[Row], unit: str
                  ) -> tuple[list[str], list[list[str]], list[list[str]]]:
    """The results table (the paper's Table I/II layout) as text: its head, a row per
    sequence, and the mean of each split; FAIL where a run failed."""
    head = ['sequence', 'split', f'baseline [{unit}]', f'tuned [{unit}]', 'change']
    body = [[name, split, _number(base), _number(best), _change(base, best)]
            for name, split, base, best in rows]
    means = []
    for split in ('train', 'test'):
        sel = [(b, t) for _, s, b, t in rows if s == split]
        if sel:
            base, best = _mean([b for b, _ in sel]), _mean([t for _, t in sel])
            means.append(['mean', split, _number(base), _number(best), _change(base, best)])
    return head, body, means


def markdown(text: str) -> str:
    """``text`` as literal Markdown inline text: no HTML, no column break, one line."""
    return html.escape(' '.join(str(text).split()), quote=False).replace('|', '\\|')


def summary_table(rows: Sequence[Row], unit: str) -> str:
    """The results table in Markdown, names escaped, the means in bold."""
    head, body, means = summary_cells(rows, unit)
    lines = ['| ' + ' | '.join(head) + ' |', '|---|---|---:|---:|---:|']
    lines += ['| ' + ' | '.join(map(markdown, cells)) + ' |' for cells in body]
    lines += ['| **mean** | ' + ' | '.join(cells[1:]) + ' |' for cells in means]
    return '\n'.join(lines) + '\n'


def write_summary_json(out: Path, study_name: str, metric: str, unit: str,
                       rows: Sequence[Row], failures: Mapping[str, str],
                       evaluated: bool = True) -> dict:
    """The final evaluation (the table rows, why a run failed: its row holds null; whether
    the test sequences were run), in ``out/summary.json``; returned for the study too."""
    summary = {'study': study_name, 'metric': metric, 'unit': unit,
               'rows': [list(r) for r in rows], 'failures': dict(failures),
               'evaluated': evaluated}
    write_atomic(out / 'summary.json', json.dumps(summary, indent=1))
    return summary


INTERRUPTED = ('Interrupted: the train values are those the trials scored; the test sequences '
               'were not run. Rerun the same command to resume.')


def write_summary(out: Path, study: optuna.Study, best: optuna.trial.FrozenTrial, metric: str,
                  unit: str, rows: Sequence[Row], failures: Mapping[str, str],
                  evaluated: bool = True) -> str:
    counts = {s.name: 0 for s in optuna.trial.TrialState}
    for t in study.get_trials(deepcopy=False):
        counts[t.state.name] += 1
    failed = ''.join(f'- {markdown(run)}: {markdown(reason)}\n'
                     for run, reason in failures.items())
    text = (f'# lidartune study {markdown(study.study_name)}\n\n'
            f'Objective: {metric} [{unit}], lower is better. Trials: '
            + ', '.join(f'{n} {k.lower()}' for k, n in counts.items() if n) + '.\n\n'
            f'Best: trial {best.number}, value {best.values[0]:.4f}.\n\n'
            + ('' if evaluated else f'{INTERRUPTED}\n\n')
            + summary_table(rows, unit)
            + (f'\nFailed runs of the final evaluation:\n\n{failed}' if failed else '')
            + _pareto(study))
    write_atomic(out / 'summary.md', text)
    return text


def _pareto(study: optuna.Study) -> str:
    if len(study.directions) < 2:
        return ''
    lines = ['\n## Pareto front (error vs processing time per scan)\n',
             '| trial | error | ms/scan | parameters |', '|---:|---:|---:|---|']
    for t in sorted(study.best_trials, key=lambda t: t.values[0]):
        lines.append(f'| {t.number} | {t.values[0]:.4f} | {t.values[1]:.1f} | {t.params} |')
    return '\n'.join(lines) + '\n'


def write_trajectories(out: Path, label: str, trajectories: Mapping[str, Trajectory]) -> None:
    """``OUT/trajectories/<sequence>_<label>.tum`` for each sequence's trajectory."""
    folder = out / 'trajectories'
    folder.mkdir(exist_ok=True)
    for name, trajectory in trajectories.items():
        write_tum(folder / f'{name}_{label}.tum', trajectory)
