"""Node overhead (issue 6) and tuner overhead (P1): the bundled node through ROS vs in-process.

Same HDL-64-like scans, same parameters (one ICP thread), measured side by side in one run:
    python benchmarks/node_overhead.py [--frames 40] [--rounds 3] [--imu-rate 200]
        [--node kiss_icp_node|rko_lio_node|evalio_node]

``--imu-rate``: the sequence has an IMU, carried in lockstep with the scans (KISS-ICP does
not subscribe to it: the cost of carrying; RKO-LIO takes it, in-process too).
``evalio_node``: evalio's KISS-ICP; in-process is its ``add_lidar`` alone (issue 25), and the
node's conversion of a cloud as it came beside one in another layout (copied).

- per scan: with ``replay.window`` 2 the next scan is already queued when the node finishes
  one, so the interval between odometry messages is the node's processing time per scan;
  with window 1 it is the full round trip (transport both ways included).
- interleaved: scan by scan, the window-1 round trip and the pipeline in-process on the same
  scan right after it, so slow changes of the machine's speed (minutes apart: 1.17-1.40 for
  the same code, issue 25) fall on both alike; an upper bound of the node's overhead.
- P1: one tuner trial on the sequence (``Evaluator.score``: set parameters, reset, lockstep
  replay, score) vs KissICP.register_frame in-process on the same frames.

``--same-process`` (kiss_icp_node): the node is ``timed_kiss_node.py``, the bundled node with a
service that registers the last trial's scans again in its own process; P1 is also given
against that, both sides in one process: the trial ÷ the mean of that in-process time just
before it and just after it.

Each round starts a fresh node and runs the in-process side in a fresh process of its own: the
same work in fresh processes takes 47-58 ms a scan here (issue 24), so a ratio of one pair of
processes carries that spread, and the median over rounds of fresh pairs averages it out.
"""

import argparse
import multiprocessing
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

from lidartune_ros.config import ObjectiveConfig, ReplayConfig, TargetConfig, TunerConfig
from lidartune_ros.data import point_time
from lidartune_ros.pipelines import pipeline_for
from lidartune_ros.pipelines.target import InProcessTarget
from lidartune_ros.ros.environment import apply_ros_environment, ros_environment
from lidartune_ros.simulate import simulate

NODES = {  # command, odometry topic, the voxel size parameter, threads parameter
    'kiss_icp_node': ('kiss-icp-node', '/kiss/odometry', 'mapping.voxel_size',
                      'registration.max_num_threads'),
    'rko_lio_node': ('rko-lio-node', '/rko_lio/odometry', 'voxel_size', 'max_num_threads'),
    'evalio_node': ('evalio-node', '/evalio/odometry', 'voxel_size', 'max_num_threads'),
}


def evalio_kiss():
    """evalio's KISS-ICP as evalio_node runs it here (voxel 1 m, one thread)."""
    from lidartune_ros.pipelines import evalio
    values = {n: t.default for n, t in evalio.tunables('kiss').items()}
    values |= {'voxel_size': 1.0, 'max_num_threads': 1}
    return evalio.EvalioPipeline('kiss', evalio.GEOMETRY, values)


def evalio_conversions(seq) -> list[tuple[float, float]]:
    """evalio_node's conversion of each scan as it came and copied from another layout
    (apart from ``Direct.step``, whose timings it would disturb)."""
    from lidartune_ros.pipelines import evalio
    pipeline, out = evalio_kiss(), []
    other = np.dtype(evalio.STANDARD.descr + [('reflectivity', '<u2')])
    for cloud, stamp in zip(seq.clouds, seq.stamps_ns):
        times_ns = point_time.absolute_times_ns(point_time.point_times(cloud, stamp)[0],
                                                int(stamp))
        copied = np.zeros(len(cloud), other)
        for name in cloud.dtype.names:
            copied[name] = cloud[name]
        took = []
        for points in (cloud, copied):
            start = time.perf_counter()
            pipeline.measurement(points, times_ns, int(stamp))
            took.append(time.perf_counter() - start)
        out.append(tuple(took))
    return out


class Direct:
    """The pipeline in-process, scan by scan: ``step(k)`` registers scan ``k`` through the
    in-process target (``target.mode: inprocess``: RKO-LIO with the IMU before it) and returns
    its time [s]; evalio's with its conversion before the clock (``evalio_conversions`` times
    that apart)."""

    PIPELINES = {'kiss_icp_node': 'kiss', 'rko_lio_node': 'rko_lio'}

    def __init__(self, seq, name: str) -> None:
        self.seq, self.name = seq, name
        _, _, voxel, threads = NODES[name]
        if name == 'evalio_node':
            self.odometry = evalio_kiss()
            return
        self.target = InProcessTarget(pipeline_for(self.PIPELINES[name]))
        self.target.start({voxel: 1.0, threads: 1})

    def step(self, k: int) -> float:
        if self.name != 'evalio_node':
            return self.target.register(self.seq, k)
        cloud, stamp = self.seq.clouds[k], int(self.seq.stamps_ns[k])
        scan = self.odometry.measurement(
            cloud, point_time.absolute_times_ns(point_time.point_times(cloud, stamp)[0], stamp),
            stamp)
        start = time.perf_counter()
        self.odometry.pipe.add_lidar(scan)
        return time.perf_counter() - start


def in_process(seq, name: str) -> list[float]:
    """Each scan's time in the pipeline itself."""
    direct = Direct(seq, name)
    return [direct.step(k) for k in range(len(seq.stamps_ns))]


def in_fresh_process(frames: int, imu_rate: float, name: str) -> list[float]:
    """``in_process`` on the same seeded scans, in a fresh (spawned) process."""
    context = multiprocessing.get_context('spawn')
    with ProcessPoolExecutor(1, mp_context=context) as pool:
        return pool.submit(simulate_and_time, frames, imu_rate, name).result()


def simulate_and_time(frames: int, imu_rate: float, name: str) -> list[float]:
    return in_process(scans(frames, imu_rate), name)


def scans(frames: int, imu_rate: float):
    return simulate('hdl64', 'urban', frames, seed=1, imu_rate=imu_rate)


def interleaved(seq, name: str, player, target) -> np.ndarray:
    """Per scan, the node's round trip (window 1) ÷ the pipeline in-process on the same scan
    right after it (run from the replay's progress callback, while the node waits), so both
    see the machine of the same moment; the callback's time is taken out of the interval."""
    direct, took, spent = Direct(seq, name), [], []

    def after(done: int) -> None:
        start = time.perf_counter()
        took.append(direct.step(done - 1))
        spent.append(time.perf_counter() - start)
    target.reset()
    played = player.play(seq, alive=target.alive, window=1, progress=after)
    trips = played.scan_times_s[1:] - np.array(spent[:-1])
    return trips / np.array(took[1:])


def time_in_node(client, executor) -> float:
    """``timed_kiss_node.py``'s in-process time of the scans of its last trial [s], asked
    through ``client`` (its ``~/time_in_process``, which outlives a restart of the node)."""
    client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(client.srv_type.Request())
    executor.spin_until_future_complete(future, timeout_sec=120.0)
    return float(future.result().message)


def rounds(ratios: list[float]) -> str:
    return 'rounds: ' + ', '.join(f'{r:.3f}' for r in ratios)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--frames', type=int, default=40)
    parser.add_argument('--rounds', type=int, default=3)
    parser.add_argument('--imu-rate', type=float, default=0.0)
    parser.add_argument('--node', choices=sorted(NODES), default='kiss_icp_node')
    parser.add_argument('--same-process', action='store_true',
                        help='also P1 against the pipeline in the node\'s own process')
    args = parser.parse_args()
    if args.node == 'rko_lio_node' and not args.imu_rate:
        parser.error('rko_lio_node needs an IMU: --imu-rate 200')
    if args.same_process and args.node != 'kiss_icp_node':
        parser.error('--same-process is for kiss_icp_node')
    seq = scans(args.frames, args.imu_rate)
    command, odom_topic, voxel, threads = NODES[args.node]
    command = ['lidartune', command, '--ros-args', '-r', 'pointcloud_topic:=/points',
               '-r', 'imu_topic:=/imu', '-p', f'{threads}:=1', '-p', 'pipeline:=kiss']
    if args.same_process:
        command[:2] = [sys.executable, str(Path(__file__).with_name('timed_kiss_node.py'))]
    values = {voxel: 1.0}
    apply_ros_environment(57)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_srvs.srv import Trigger

    from lidartune_ros.ros.replay import LockstepPlayer
    from lidartune_ros.ros.target import Target
    from lidartune_ros.tuning.evaluator import Evaluator
    rclpy.init()
    node = Node('overhead_benchmark')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    target_cfg = TargetConfig(node=f'/{args.node}', command=command, odom_topic=odom_topic)
    target = Target(node, target_cfg, ros_environment(), Path(tempfile.mkdtemp()))
    target.start()
    player = LockstepPlayer(node, '/points', odom_topic, 10.0)
    cfg = TunerConfig(target=target_cfg,
                      objective=ObjectiveConfig(metric='kitti', lengths=[10, 20, 30]))
    evaluators = {w: Evaluator(replace(cfg, replay=ReplayConfig(window=w)), target, player)
                  for w in (1, 2)}
    for evaluator in evaluators.values():
        evaluator.replay(seq)  # the player builds the messages once, as before trial 0
    per_scan, trial, carrying, scanwise = {1: [], 2: []}, {1: [], 2: []}, [], []
    same = []  # window-2 trial / the same scans in-process in the node's, around it
    if args.same_process:
        timer = node.create_client(Trigger, f'/{args.node}/time_in_process')
    try:
        for k in range(args.rounds):  # alternate, so both see the same machine load
            if k:  # a fresh node, warmed up as before trial 0
                target.start()
                evaluators[2].replay(seq)
            direct = in_fresh_process(args.frames, args.imu_rate, args.node)
            for window, evaluator in evaluators.items():
                target.reset()
                played = player.play(seq, alive=target.alive, window=window)
                per_scan[window].append(np.median(played.scan_times_s) / np.median(direct))
                bracket = args.same_process and window == 2  # the play's scans: the same
                before = time_in_node(timer, executor) if bracket else 0.0
                start = time.perf_counter()
                evaluator.score(seq, values)
                took = time.perf_counter() - start
                trial[window].append(took / sum(direct))
                if bracket:
                    same.append(took / np.mean([before, time_in_node(timer, executor)]))
            if args.imu_rate and args.node == 'kiss_icp_node':  # the same trial, no IMU
                start = time.perf_counter()
                evaluators[2].score(replace(seq, imu=None), values)
                carrying.append(trial[2][-1] * sum(direct) / (time.perf_counter() - start))
            scanwise.append(np.median(interleaved(seq, args.node, player, target)))
    finally:
        target.stop()
        node.destroy_node()
        rclpy.try_shutdown()
    imu = f', IMU at {args.imu_rate:g} Hz carried' if args.imu_rate else ''
    points = np.mean([len(c) for c in seq.clouds]) / 1e3
    print(f'{args.node}: {args.frames} HDL-64 scans (~{points:.0f} k points each){imu}, '
          f'{args.rounds} rounds, median ratios')
    print(f'per scan, publish -> odometry round trip (window 1) / in-process register_frame: '
          f'{np.median(per_scan[1]):.3f}')
    print(f'per scan, node processing time (odometry interval, window 2) / in-process: '
          f'{np.median(per_scan[2]):.3f}  (goal <= 1.10)')
    print(f'per scan, interleaved scan by scan: round trip (window 1) / in-process on the same '
          f'scan: {np.median(scanwise):.3f}  ({rounds(scanwise)})')
    for window, ratios in trial.items():
        print(f'P1 tuner trial (set, reset, replay, score), replay.window {window} / '
              f'in-process: {np.median(ratios):.3f}' + ('  (goal <= 1.05)' if window == 2 else '')
              + f'  ({rounds(ratios)})')
    if same:
        print(f'P1, replay.window 2 / in-process in the node\'s own process: '
              f'{np.median(same):.3f}  ({rounds(same)})')
    if carrying:
        print(f'the same trial carrying the IMU / without it (window 2): '
              f'{np.median(carrying):.3f}')
    if args.node == 'evalio_node':
        as_is, copied = np.median(evalio_conversions(seq), axis=0) * 1e3
        print(f'evalio_node conversion per scan, in-process: the cloud as it came '
              f'{as_is:.1f} ms, copied from another layout {copied:.1f} ms; add_lidar '
              f'{1e3 * np.median(direct):.1f} ms')


if __name__ == '__main__':
    main()
