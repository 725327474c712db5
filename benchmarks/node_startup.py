"""What starting a bundled node costs: the wall time until it answers and the CPU of its
process, per start (the respawn mode pays it every run, a test suite hundreds of times), with
the shipped Fast DDS profile and with the same profile at Fast DDS's own announcement period
(3 s), side by side: a node started after the tuner waits for the tuner's next announcement.

    python benchmarks/node_startup.py [--starts 5] [--nodes kiss-icp-node rko-lio-node]
"""

import argparse
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from lidartune_ros.pipelines import BUNDLED, pipeline_for
from lidartune_ros.ros.environment import PROFILE_NAME, PROFILE_VARS
from lidartune_ros.share import config_file

# each bundled node by its command name (lidartune kiss-icp-node, ...), evalio's with KISS-ICP
NODES = {p.node.replace('_', '-'): p for p in map(pipeline_for, [*BUNDLED, 'evalio:kiss'])}


def children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def measure(names: list[str], starts: int, profile: str) -> dict[str, tuple[list[float], float]]:
    """Per node: the seconds each start took until it answered, and its CPU per start, probe
    and nodes with the Fast DDS profile ``profile``."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from lidartune_ros.config import TargetConfig
    from lidartune_ros.ros.environment import apply_ros_environment
    from lidartune_ros.ros.target import Target

    apply_ros_environment(77)
    os.environ.update(dict.fromkeys(PROFILE_VARS, profile))
    env = dict(os.environ)
    rclpy.init()
    client = Node('node_startup_probe')
    executor = SingleThreadedExecutor()  # kept: the node holds it weakly
    executor.add_node(client)
    out = {}
    for name in names:
        pipeline = NODES[name]
        cfg = TargetConfig(node=f'/{pipeline.node}', odom_topic=f'/{pipeline.odom_topic}',
                           command=['lidartune', name])
        ready, cpu = [], children_cpu_s()
        for _ in range(starts):
            target = Target(client, cfg, env, Path(tempfile.mkdtemp()))
            start = time.monotonic()
            target.start()
            ready.append(time.monotonic() - start)
            target.stop()
        out[name] = (ready, (children_cpu_s() - cpu) / starts)
    client.destroy_node()
    rclpy.try_shutdown()
    return out


def fast_dds_default(tmp: Path) -> Path:
    """The shipped profile without its announcement period (Fast DDS's 3 s)."""
    text = config_file(PROFILE_NAME).read_text()
    path = tmp / 'fastdds_3s.xml'
    stripped, found = re.subn(r'\s*<!--[^>]*-->\s*<builtin>.*?</builtin>', '', text, flags=re.S)
    if found != 1:
        sys.exit(f'node_startup: no announcement period to take out of {PROFILE_NAME}')
    path.write_text(stripped)
    return path


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--starts', type=int, default=5)
    parser.add_argument('--nodes', nargs='+', choices=sorted(NODES), default=sorted(NODES))
    parser.add_argument('--measure', help=argparse.SUPPRESS)  # a profile: one side, as JSON
    args = parser.parse_args()
    if args.measure:
        print(json.dumps(measure(args.nodes, args.starts, args.measure)))
        return
    with tempfile.TemporaryDirectory() as tmp:
        profiles = {'shipped': config_file(PROFILE_NAME), '3 s': fast_dds_default(Path(tmp))}
        results = {label: json.loads(subprocess.run(
            [sys.executable, __file__, '--measure', str(path), '--starts', str(args.starts),
             '--nodes', *args.nodes], check=True, capture_output=True, text=True).stdout)
            for label, path in profiles.items()}
    for name in args.nodes:
        (ready, cpu), (slow, _) = results['shipped'][name], results['3 s'][name]
        print(f'{name:14s} per start: {statistics.median(ready):.2f} s until it answers '
              f'(median of {args.starts}; {statistics.median(slow):.2f} s at Fast DDS\'s 3 s '
              f'announcement period, {statistics.median(slow) / statistics.median(ready):.2f}x), '
              f'{cpu:.2f} s of its CPU')


if __name__ == '__main__':
    main()
