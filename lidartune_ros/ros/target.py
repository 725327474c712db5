"""The black box: the odometry node's process and its ROS parameter services."""

import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml
from rcl_interfaces.msg import ParameterType
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from std_srvs.srv import Trigger

from lidartune_ros.config.schema import TargetConfig
from lidartune_ros.errors import NodeError
from lidartune_ros.guard import die_with_parent
from lidartune_ros.ports import ParamInfo, as_declared
from lidartune_ros.storage_url import STORAGE_ENV

# How long a new participant may take to discover a node already on its domain: measured
# 0.01-1 s on an idle 2-core machine, up to 3 s with both cores busy.
DISCOVERY_S = 5.0
# On a domain of the study's own, once the node answers: all it offers was announced before it
# spun (the shipped profiles announce every 250 ms), so a reset service not seen by then is not
# coming; a second covers the announcements in flight.
OWN_DOMAIN_DISCOVERY_S = 1.0
ERROR_WORDS = re.compile(r'error|fail|exception|abort|fatal|segmentation', re.IGNORECASE)
TYPE_NAMES = {ParameterType.PARAMETER_BOOL: 'bool', ParameterType.PARAMETER_INTEGER: 'integer',
              ParameterType.PARAMETER_DOUBLE: 'double', ParameterType.PARAMETER_STRING: 'string'}


def find_executable(name: str) -> str | None:
    """``name`` on PATH, or beside this interpreter (an un-activated venv)."""
    found = shutil.which(name)
    if found:
        return found
    local = Path(sys.executable).parent / name
    return str(local) if local.is_file() and os.access(local, os.X_OK) else None


def resolve_command(command: Sequence[str]) -> list[str] | None:
    """``command`` with its executable found; ``lidartune`` is this package itself
    (``python -m lidartune_ros``) where no script of that name is installed (colcon)."""
    exe = find_executable(command[0])
    if exe is not None:
        return [exe, *command[1:]]
    if command[0] == 'lidartune':
        return [sys.executable, '-m', 'lidartune_ros', *command[1:]]
    return None


def params_file(node_name: str, values: Mapping[str, Any], directory: Path) -> Path:
    """Write ``values`` as a ROS params file for ``node_name``."""
    fd, name = tempfile.mkstemp(prefix='params_', suffix='.yaml', dir=directory)
    os.close(fd)
    path = Path(name)
    path.write_text(yaml.safe_dump({node_name.lstrip('/'): {'ros__parameters': dict(values)}}))
    return path


class NodeProcess:
    """A node started from an argument list (never a shell) behind :mod:`guard`: it and
    whatever it starts die with the tuner, whichever way the tuner ends. It is somebody
    else's code: its environment holds no secret of ours (the storage URL)."""

    def __init__(self, command: Sequence[str], env: Mapping[str, str],
                 log_path: Path | None = None) -> None:
        resolved = resolve_command(command)
        if resolved is None:
            raise NodeError(f'target.command: {command[0]!r} not found on PATH')
        self.log_path = log_path
        self._log = open(log_path, 'ab') if log_path else subprocess.DEVNULL
        self._log_start = self._log.tell() if log_path else 0  # this run's part of the log
        self.proc = subprocess.Popen([sys.executable, '-m', 'lidartune_ros.guard', *resolved],
                                     env={k: v for k, v in env.items() if k != STORAGE_ENV},
                                     stdin=subprocess.DEVNULL,
                                     stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True, preexec_fn=die_with_parent)

    def alive(self) -> bool:
        return self.proc.poll() is None

    def last_words(self) -> str:
        """The last error line this run wrote to its log (else its last line), or ''."""
        if self.log_path is None:
            return ''
        try:
            with open(self.log_path, 'rb') as log:
                log.seek(self._log_start)
                lines = [' '.join(line.split()) for line in
                         log.read().decode(errors='replace').splitlines() if line.strip()]
        except OSError:
            return ''
        errors = [line for line in lines if ERROR_WORDS.search(line)]
        return (errors or lines or [''])[-1][:300]

    def stop(self, timeout_s: float = 5.0) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if not self.alive():
                break
            try:
                os.killpg(self.proc.pid, sig)
                if sig != signal.SIGKILL:  # a stopped node (SIGSTOP, a debugger) acts on it
                    os.killpg(self.proc.pid, signal.SIGCONT)  # once continued, as kill(1) does
            except ProcessLookupError:
                break
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                continue
        if self._log is not subprocess.DEVNULL:
            self._log.close()


class Target:
    """The node under tuning, reached through ``node`` (the tuner's own rclpy node)."""

    def __init__(self, node: Node, cfg: TargetConfig, env: Mapping[str, str],
                 work_dir: Path, shared_domain: bool = True) -> None:
        """``shared_domain`` False: ``env`` is a domain of this study's own (no foreign node)."""
        self.node, self.cfg, self.env, self.work_dir = node, cfg, env, work_dir
        self.shared_domain = shared_domain
        self.name = cfg.node if cfg.node.startswith('/') else '/' + cfg.node
        self.process: NodeProcess | None = None
        self.params = AsyncParameterClient(node, self.name)
        reset = cfg.reset_service or f'{self.name}/reset'
        self.reset_client = node.create_client(Trigger, reset)
        self.types: dict[str, str] = {}

    # -- process ------------------------------------------------------------------------
    def start(self, values: Mapping[str, Any] | None = None) -> None:
        """Start ``target.command`` (with ``values`` as a params file: ``--params-file``, or
        ``target.launch``'s argument) and wait for it."""
        if not self.cfg.command:
            raise NodeError(f'{self.name} is not reachable and target.command is empty')
        command = list(self.cfg.command)
        if values:
            values = {k: self.ros_value(k, v) for k, v in values.items()}
            path = params_file(self.name, values, self.work_dir)
            if self.cfg.launch.file:  # through the argument the user's launch file declares
                command += [f'{self.cfg.launch.params_argument}:={path}']
            else:
                command += ([] if '--ros-args' in command else ['--ros-args'])
                command += ['--params-file', str(path)]
        self.stop()
        try:
            self.process = NodeProcess(command, self.env, self.work_dir / 'node.log')
            self.wait_ready(self.cfg.startup_timeout_s)
        finally:  # read at start-up: once the node answers (or failed), it is not needed
            if values:
                path.unlink(missing_ok=True)

    def alive(self) -> bool:
        return self.process is None or self.process.alive()

    def death_note(self) -> str:
        """`` (see node.log: its last error line)`` when the node we started has died."""
        if self.process is None or self.process.alive():
            return ''
        words = self.process.last_words()
        return f' (see {self.process.log_path}' + (f': {words})' if words else ')')

    def wait_ready(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process is not None and not self.process.alive():
                code = self.process.proc.returncode
                how = f'died (signal {-code})' if code < 0 else f'exited with code {code}'
                raise NodeError(f'{self.name} {how} during start-up '
                                f'(see {self.work_dir / "node.log"})')
            if self.params.wait_for_services(timeout_sec=0.2) and self._answers():
                return
        raise NodeError(f'{self.name} not reachable within {timeout_s:g} s '
                        f'(target.startup_timeout_s)')

    def _answers(self, timeout_s: float = 1.0) -> bool:
        """Whether the node answers a parameter request (discovery may still list a dead one)."""
        try:
            self._call(self.params.list_parameters(), 'list_parameters', timeout_s)
        except NodeError:
            return False
        return True

    def ensure_live(self) -> None:
        """live mode: start ``target.command`` once, or use the running node when there is none.

        With a command the node is the tuner's own: a node of that name already answering on
        this ROS domain (another tuner's?) would be shared, its trials mixed with ours.
        """
        if self.process is not None and self.process.alive():
            return
        if self.process is None:
            if not self.cfg.command:
                if self.params.wait_for_services(timeout_sec=self.cfg.startup_timeout_s) \
                        and self._answers():
                    return
            else:
                self.refuse_foreign_node()
        self.start()

    def refuse_foreign_node(self) -> None:
        """Raise NodeError when a node of the target's name already answers on this domain:
        ours (started from ``target.command``) would share its name, and the trials mix."""
        if not self.shared_domain:
            return
        patience = min(DISCOVERY_S, self.cfg.startup_timeout_s)
        if self.params.wait_for_services(timeout_sec=patience) and self._answers():
            raise NodeError(f'{self.name} already runs on ROS_DOMAIN_ID '
                            f'{self.env.get("ROS_DOMAIN_ID", "0")} (another tuner\'s node?); '
                            f'target.command would share it: stop it, set target.network: '
                            f'loopback, or empty target.command to tune that node')

    def stop(self) -> None:
        if self.process is not None:
            self.process.stop()
            self.process = None

    # -- parameters ---------------------------------------------------------------------
    def _call(self, future, what: str, timeout_s: float = 10.0):
        executor = self.node.executor
        deadline = time.monotonic() + timeout_s
        while not future.done():
            if time.monotonic() > deadline or not self.alive():
                future.cancel()
                raise NodeError(f'{self.name}: {what} did not answer'
                                + ('' if self.alive() else ' (node died)'))
            executor.spin_once(timeout_sec=0.05)
        return future.result()

    def describe(self) -> dict[str, ParamInfo]:
        """Every parameter with type, value, bounds and read-only flag."""
        names = list(self._call(self.params.list_parameters(), 'list_parameters').result.names)
        descs = self._call(self.params.describe_parameters(names), 'describe_parameters')
        values = self._call(self.params.get_parameters(names), 'get_parameters')
        out = {}
        for name, d, v in zip(names, descs.descriptors, values.values):
            # by the name asked for: a node may declare with a descriptor of another name
            rng = (d.floating_point_range or d.integer_range or [None])[0]
            out[name] = ParamInfo(
                name, TYPE_NAMES.get(d.type, 'other'), parameter_value_to_python(v),
                d.read_only, None if rng is None else rng.from_value,
                None if rng is None else rng.to_value, d.description)
        self.types = {name: info.type for name, info in out.items()}
        return out

    def get(self, names: Sequence[str]) -> dict[str, Any]:
        values = self._call(self.params.get_parameters(list(names)), 'get_parameters')
        return {n: parameter_value_to_python(v) for n, v in zip(names, values.values)}

    def set(self, values: Mapping[str, Any]) -> None:
        """Set all ``values`` atomically; a rejection raises NodeError with the reason."""
        params = [Parameter(name, value=self.ros_value(name, value))
                  for name, value in values.items()]
        result = self._call(self.params.set_parameters_atomically(params),
                            'set_parameters_atomically').result
        if not result.successful:
            raise NodeError(f'{self.name} rejected {dict(values)}: {result.reason}')

    def has_reset(self) -> bool:
        patience = DISCOVERY_S if self.shared_domain else OWN_DOMAIN_DISCOVERY_S
        return self.reset_client.wait_for_service(timeout_sec=patience)

    def reset(self) -> None:
        if not self.reset_client.wait_for_service(timeout_sec=5.0):
            raise NodeError(f'{self.reset_client.srv_name}: reset service not available')
        response = self._call(self.reset_client.call_async(Trigger.Request()), 'reset')
        if not response.success:
            raise NodeError(f'{self.reset_client.srv_name}: {response.message}')

    def verify(self, values: Mapping[str, Any]) -> None:
        """Check that the node runs with ``values`` (respawn mode)."""
        actual = self.get(list(values))
        wrong = {k: (v, actual[k]) for k, v in values.items()
                 if actual[k] != self.ros_value(k, v)}
        if wrong:
            raise NodeError(f'{self.name} ignored parameters (wanted, got): {wrong}')

    def ros_value(self, name: str, value: Any) -> Any:
        """``value`` in the type the node declares for ``name`` (YAML 100 -> 100.0)."""
        return as_declared(value, self.types.get(name))
