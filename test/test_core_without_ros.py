"""ROS stays at the edge: without rclpy (or any ROS message package), the data, metrics,
tuning, report and pipeline modules import, and ``lidartune_ros.tune`` runs a study end to
end on the in-process KISS-ICP (``target.mode: inprocess``)."""

import json
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent('''
    import json, sys
    from dataclasses import replace
    from pathlib import Path
    for name in ('rclpy', 'rcl_interfaces', 'sensor_msgs', 'nav_msgs', 'std_msgs', 'std_srvs',
                 'builtin_interfaces', 'geometry_msgs'):
        sys.modules[name] = None  # import rclpy now raises ImportError

    import importlib, pkgutil
    import optuna
    import lidartune_ros
    for package in ('data', 'simulate', 'metrics', 'tuning', 'report', 'pipelines'):
        root = importlib.import_module(f'lidartune_ros.{package}')
        for module in pkgutil.walk_packages(root.__path__, f'{root.__name__}.'):
            importlib.import_module(module.name)
    from lidartune_ros.config import parse_config
    from lidartune_ros.data.bag_writer import write_sequence
    from lidartune_ros.simulate import simulate

    def sparse(seq):  # every 8th point: this is about the plumbing, not registration
        return replace(seq, clouds=tuple(cloud[::8].copy() for cloud in seq.clouds))

    out = Path(sys.argv[1])
    bags = [write_sequence(out / 'bags' / name,
                           sparse(simulate('vlp16', 'urban', 12, seed=seed, name=name)))
            for name, seed in (('train', 5), ('test', 6))]
    cfg = parse_config({
        'study': {'name': 'core', 'n_trials': 3, 'sampler': {'type': 'random', 'seed': 0}},
        'target': {'mode': 'inprocess', 'pipeline': 'kiss'},
        'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.5, 'high': 2.0}},
        'fixed': {'data.deskew': False},
        'data': {'train': [str(bags[0])], 'test': [str(bags[1])]},
        'objective': {'metric': 'rpe'}})
    result = lidartune_ros.tune(cfg, out=out)
    study = optuna.load_study(study_name=result.study, storage=f'sqlite:///{out / "study.db"}')
    print(json.dumps({'states': [t.state.name for t in study.trials],
                      'first': study.trials[0].params, 'complete': result.complete,
                      'evaluated': result.evaluated, 'splits': [r[1] for r in result.rows],
                      'ros': sorted(m for m in sys.modules if m.split('.')[0] in
                                    ('rclpy', 'rcl_interfaces', 'sensor_msgs', 'nav_msgs',
                                     'std_msgs', 'std_srvs') and sys.modules[m] is not None)}))
''')


def test_the_study_runs_without_ros_on_an_in_process_target(tmp_path):
    run = subprocess.run([sys.executable, '-c', SCRIPT, str(tmp_path)], capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    result = json.loads(run.stdout.strip().splitlines()[-1])
    assert result['states'] == ['COMPLETE'] * 3
    assert result['first'] == {'mapping.voxel_size': 1.0}  # the baseline: the node's value
    assert result['complete'] and result['evaluated']
    assert result['splits'] == ['train', 'test']
    assert result['ros'] == []
    for name in ('best_params.yaml', 'summary.md', 'report.html', 'trials.csv'):
        assert (tmp_path / name).is_file(), name
    assert '| test | test |' in (tmp_path / 'summary.md').read_text()
