"""``tuner``: the tuning run as a ROS 2 node (``/lidartune_tuner``), at the ROS edge."""

import json
import logging
import os
import signal
import subprocess
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import optuna
import rclpy
import yaml
from nav_msgs.msg import Path as PathMsg
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String
from std_srvs.srv import Trigger

from lidartune_ros.config.parser import load_config
from lidartune_ros.config.schema import TunerConfig
from lidartune_ros.errors import ConfigError
from lidartune_ros.ros.environment import with_shm_profile
from lidartune_ros.ros.messages import to_path_msg
from lidartune_ros.ros.network import network_mode, user_domain
from lidartune_ros.storage_url import STORAGE_ENV, mask_url
from lidartune_ros.study_attrs import CONTROL, FAIL_REASON
from lidartune_ros.tuning.workers import FILE_SCHEMES, spawn_workers, worker_seed

if TYPE_CHECKING:  # annotations only
    from lidartune_ros.tuning.study import Tuner

LOG = logging.getLogger('lidartune')
RUN, PAUSE, STOP = 'run', 'pause', 'stop'  # the study's steering attribute
SPIN_S = 0.1  # how long the tuner node's spinning waits for work before it looks to end
PATH_FRAME = 'map'  # of the paths: rviz's fixed frame (rviz/lidartune.rviz)
SETTINGS = {'config': '', 'n_trials': 0, 'storage': '', 'study': '', 'out': 'out', 'workers': 0,
            'new_study': False, 'force_resume': False, 'pool_worker': False, 'network': '',
            'timeout_min': 0.0}


class TunerNode(Node):
    """The tuner on the ROS graph: settings as read-only parameters, ``~/trial`` and
    ``~/best_params`` topics, ``~/stop``, ``~/pause`` and ``~/resume`` services; for rviz,
    the first training sequence's ``~/ground_truth/path``, the running trial's
    ``~/trial/path`` and the best trial's ``~/best/path`` (from this process's runs)."""

    def __init__(self, overrides: dict, **kwargs) -> None:
        super().__init__('lidartune_tuner', **kwargs)
        for name, default in SETTINGS.items():  # typed by us: -p n_trials:=5.0 is an error
            value = overrides.get(name) or default
            if name == 'storage':  # the URL may hold a password: the parameter shows it masked
                value = self._take_override(name, value)
                self.storage = value
                value = mask_url(value) if isinstance(value, str) else value
            self.declare_parameter(name, value, ParameterDescriptor(read_only=True,
                                                                    dynamic_typing=True),
                                   ignore_override=name == 'storage')
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             reliability=ReliabilityPolicy.RELIABLE)
        self.trial_pub = self.create_publisher(String, '~/trial', 100)
        self.best_pub = self.create_publisher(String, '~/best_params', latched)
        self.paths = {name: self.create_publisher(PathMsg, f'~/{name}/path', latched)
                      for name in ('ground_truth', 'trial', 'best')}
        self.shown = ''  # the sequence whose paths are published
        self.last_run: tuple[int, PathMsg] | None = None  # the latest trial's path of it
        self.steering = RUN  # with a study: its user attribute, seen by every worker
        self.study: optuna.Study | None = None
        self.create_service(Trigger, '~/stop', lambda req, res: self._steer(STOP, res))
        self.create_service(Trigger, '~/pause', lambda req, res: self._steer(PAUSE, res))
        self.create_service(Trigger, '~/resume', lambda req, res: self._steer(RUN, res))
        self.target_name = ''
        self.params_of = lambda trial: dict(trial.params)  # the tuner's: typed, fixed included
        self.out = Path('out')
        self.pool: list[subprocess.Popen] = []

    def _take_override(self, name: str, value):
        """``-p NAME:=VALUE`` of the command line, else ``value``; nothing left declared."""
        self.declare_parameter(name, value, ParameterDescriptor(dynamic_typing=True))
        value = self.get_parameter(name).value
        self.undeclare_parameter(name)
        return value

    def run_config(self) -> tuple[TunerConfig, str]:
        """The config with the settings applied, and how to resume (``api.tune``'s)."""
        if not self.setting('config'):
            raise ConfigError('no config given: lidartune tune FILE, or -p config:=FILE')
        cfg = effective_config(load_config(self.setting('config')), self)
        self.out = Path(self.setting('out')).resolve()
        return cfg, ('force' if self.setting('force_resume') else
                     'new' if self.setting('new_study') else 'check')

    def setting(self, name: str):
        """A setting, checked against the type and range of its default."""
        value, default = self.get_parameter(name).value, SETTINGS[name]
        if isinstance(default, float) and type(value) is int:  # -p timeout_min:=5
            value = float(value)
        if type(value) is not type(default):
            kind = {str: 'a string', int: 'a whole number', bool: 'true or false',
                    float: 'a number'}
            raise ConfigError(f'{name}: must be {kind[type(default)]}, got {value!r}')
        if isinstance(value, float) and not 0 <= value < float('inf'):
            raise ConfigError(f'{name}: must be >= 0 (0: the config\'s value), got {value}')
        if isinstance(value, int) and not isinstance(value, bool) and value < 0:
            raise ConfigError(f'{name}: must be >= 1 (0: the config\'s value), got {value}')
        return value

    def _steer(self, state: str, response):
        self.steering = state
        if self.study is not None:
            self.study.set_user_attr(CONTROL, state)
        response.success = True
        response.message = {STOP: 'stopping after the running trial',
                            PAUSE: 'paused after the running trial', RUN: 'resumed'}[state]
        return response

    def _state(self) -> str:
        if self.study is None or self.steering == STOP:
            return self.steering
        return self.study.user_attrs.get(CONTROL, RUN)

    # -- study.Control ------------------------------------------------------------------
    def started(self, tuner: 'Tuner') -> None:
        """Steer ``tuner``'s study; the pool workers start on it."""
        LOG.info('this tuner (%s) on ROS_DOMAIN_ID %d', self.get_fully_qualified_name(),
                 user_domain(os.environ))
        self.study, self.target_name = tuner.study, tuner.evaluator.target.name
        self.params_of = tuner.ros_params
        shown = tuner.data.train_raw[0]
        self.shown = shown.name
        if shown.gt is not None:
            self.paths['ground_truth'].publish(to_path_msg(shown.gt, PATH_FRAME))
        if not self.setting('pool_worker'):  # a rerun resumes: an earlier ~/stop is over
            tuner.study.set_user_attr(CONTROL, RUN)
            self.pool = spawn_workers(tuner.cfg.study.workers,
                                      worker_argv(self, tuner.cfg, self.out, tuner.study_name),
                                      self.out, {STORAGE_ENV: tuner.storage})

    def stopped(self, finished: bool) -> None:
        """The pool workers stop by themselves at n_trials; interrupted, they are told to."""
        for index, proc in enumerate(self.pool, 1):
            if not finished:
                proc.send_signal(signal.SIGINT)
            if proc.wait() not in (0, 2, 130):
                LOG.warning('worker %d exited with code %d (see %s)', index,
                            proc.returncode, self.out / f'worker{index}.log')

    def run_finished(self, trial, seq, score) -> None:
        if seq.name == self.shown:
            self.last_run = trial, to_path_msg(score.trajectory, PATH_FRAME)
            self.paths['trial'].publish(self.last_run[1])

    def trial_finished(self, study, trial, best) -> None:
        msg = {'number': trial.number, 'state': trial.state.name, 'values': trial.values,
               'params': trial.params, 'fail_reason': trial.user_attrs.get(FAIL_REASON, ''),
               'best_number': None if best is None else best.number,
               'best_value': None if best is None else best.values[0]}
        self.trial_pub.publish(String(data=json.dumps(msg)))
        if best is not None and best.number == trial.number:
            params = {self.target_name.lstrip('/'): {'ros__parameters': self.params_of(best)}}
            self.best_pub.publish(String(data=yaml.safe_dump(params)))
            if self.last_run is not None and self.last_run[0] == trial.number:
                self.paths['best'].publish(self.last_run[1])

    def hold(self) -> bool:
        while (state := self._state()) == PAUSE:  # the services answer in the spin thread
            time.sleep(0.5)
        return state == STOP


class RosoutHandler(logging.Handler):
    """The tuner's log lines through its rclpy logger too: ``ros2 topic echo /rosout``."""

    def __init__(self, node: Node) -> None:
        super().__init__()
        self.logger = node.get_logger()

    def emit(self, record: logging.LogRecord) -> None:
        # one call site per severity: rclpy keys its log contexts by the calling line and
        # refuses another severity from the same line
        text = self.format(record)
        try:
            if record.levelno >= logging.ERROR:
                self.logger.error(text)
            elif record.levelno >= logging.WARNING:
                self.logger.warning(text)
            elif record.levelno >= logging.INFO:
                self.logger.info(text)
            else:
                self.logger.debug(text)
        except Exception:  # noqa: BLE001, S110 - e.g. a context shut down: the terminal has it
            pass


def effective_config(cfg: TunerConfig, node: TunerNode) -> TunerConfig:
    study = cfg.study
    if node.setting('n_trials'):
        study = replace(study, n_trials=node.setting('n_trials'))
    if node.setting('study'):
        study = replace(study, name=node.setting('study'))
    node.setting('storage')  # its type
    storage = node.storage or os.environ.get(STORAGE_ENV, '') or _read_storage_file(cfg)
    if storage:
        study = replace(study, storage=storage)
    if node.setting('workers'):
        study = replace(study, workers=node.setting('workers'))
    if node.setting('timeout_min'):
        study = replace(study, timeout_min=float(node.setting('timeout_min')))
    if study.workers > 1 and not cfg.target.command and cfg.target.mode != 'inprocess':
        raise ConfigError('study.workers: each worker starts its own node: set target.command')
    target = cfg.target
    if node.setting('network'):
        target = replace(target, network=node.setting('network'))
    if target.mode != 'inprocess':
        target = replace(target, network=network_mode(target.network, bool(target.command)))
    if study.workers > 1 and target.network == 'inherit':
        raise ConfigError(f'study.workers: with target.network inherit every worker\'s '
                          f'{target.node} would share your ROS domain and name; use '
                          f'target.network: loopback (a private domain per worker)')
    remote = bool(study.storage) and not study.storage.startswith(FILE_SCHEMES)
    shared = bool(node.setting('pool_worker')) or remote  # other processes ask the same study
    study = replace(study, sampler=replace(study.sampler, seed=worker_seed(study.sampler.seed,
                                                                          shared)))
    return replace(cfg, study=study, target=target)


def _read_storage_file(cfg: TunerConfig) -> str:
    """The storage URL in ``study.storage_file`` (its first line), or ''."""
    if not cfg.study.storage_file:
        return ''
    path = cfg.resolve(cfg.study.storage_file)
    try:
        lines = [line.strip() for line in path.read_text().splitlines() if line.strip()]
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f'study.storage_file: cannot read {path}: '
                          f'{getattr(err, "strerror", None) or err}') from None
    if not lines:
        raise ConfigError(f'study.storage_file: {path} is empty')
    return lines[0]


def worker_argv(node: TunerNode, cfg: TunerConfig, out: Path, study_name: str) -> list[str]:
    """``lidartune tune`` arguments that make a pool worker run this same study (the storage
    URL goes through the environment, never a command line that ``ps`` shows)."""
    return [str(Path(node.setting('config')).resolve()), '--out', str(out),
            '--n-trials', str(cfg.study.n_trials), '--study', study_name,
            *(['--force-resume'] if node.setting('force_resume') else []),
            *(['--network', node.setting('network')] if node.setting('network') else []),
            *(['--timeout-min', str(cfg.study.timeout_min)] if cfg.study.timeout_min else [])]


def serve(study: Callable[[TunerNode], int], args: list[str] | None = None,
          overrides: dict | None = None) -> int:
    """Bring the tuner node up with its settings (``overrides`` from ``lidartune tune``,
    ``args`` may hold --ros-args), run ``study`` of it, and take the node down."""
    os.environ.update(with_shm_profile(os.environ))  # before the first DDS participant
    optuna.logging.set_verbosity(optuna.logging.ERROR)  # our own lines say what failed
    # Ctrl-C is ours (KeyboardInterrupt: the trial FAILs "interrupted", outputs written), also
    # when started with SIGINT ignored, as bash starts background jobs; rclpy's own handler
    # would shut its context under the running trial instead.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    # our log lines go to /rosout through the node's logger, but once on the terminal
    args = [*(args or []), '--ros-args', '--disable-stdout-logs']
    user_domain(os.environ)  # a malformed ROS_DOMAIN_ID is one line, not rcl's traceback
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = TunerNode(overrides or {})
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    # ~/stop, ~/pause, ~/resume and the parameters answer at any time, mid-trial too; the
    # spinning ends before the executor is shut down (its shutdown destroys what a spin
    # still waiting on a busy machine then touches: InvalidHandle in that thread)
    done = threading.Event()

    def spin() -> None:
        while not done.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_S)
    spinner = threading.Thread(target=spin, name='lidartune_tuner', daemon=True)
    spinner.start()
    rosout = RosoutHandler(node)
    LOG.addHandler(rosout)
    try:
        return study(node)
    finally:
        LOG.removeHandler(rosout)
        done.set()
        spinner.join()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
