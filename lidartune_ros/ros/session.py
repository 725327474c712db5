"""The ROS side of a study whose target is a ROS node: the node on the network the config
names, and the player that talks to it from an rclpy node of its own."""

import logging
import os
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from lidartune_ros.config.schema import TunerConfig
from lidartune_ros.ros.network import Network, network_mode, target_network
from lidartune_ros.ros.replay import LockstepPlayer
from lidartune_ros.ros.target import Target

LOG = logging.getLogger('lidartune')


@contextmanager
def target_side(network: Network) -> Iterator[Node]:
    """The rclpy node that talks to the target, with an executor of its own: in the default
    context (``inherit``; initialised here if it is not), or on loopback in a context of its
    own on the private domain, found only on this host."""
    context = None
    with ExitStack() as stack:
        if network.domain_id is None and not rclpy.ok():  # from Python, not the tuner node
            rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
            stack.callback(rclpy.try_shutdown)
        if network.domain_id is not None:
            context = Context()
            _init_loopback(context, network.domain_id)
            stack.callback(rclpy.try_shutdown, context=context)
        node = Node('lidartune_player', context=context)
        stack.callback(node.destroy_node)
        executor = SingleThreadedExecutor(context=context)  # the node keeps a weak reference
        executor.add_node(node)
        yield node


def _init_loopback(context: Context, domain_id: int) -> None:
    saved = {var: os.environ.get(var) for var in ('ROS_AUTOMATIC_DISCOVERY_RANGE',
                                                  'ROS_STATIC_PEERS')}
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'  # rcl reads both at init
    os.environ.pop('ROS_STATIC_PEERS', None)
    try:
        rclpy.init(context=context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
    finally:
        for var, value in saved.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value


@contextmanager
def ros_ports(cfg: TunerConfig, out: Path) -> Iterator[tuple[Target, LockstepPlayer]]:
    """``cfg``'s node (started if ``target.command`` says how) and its player; the node is
    stopped and the private domain released at exit."""
    mode = network_mode(cfg.target.network, bool(cfg.target.command))
    with ExitStack() as stack:
        network = target_network(mode)
        stack.callback(network.release)
        side = stack.enter_context(target_side(network))
        LOG.info('%s on %s', cfg.target.node, 'your ROS network' if network.domain_id is None
                 else f'loopback, ROS_DOMAIN_ID {network.domain_id} (private)')
        target = Target(side, cfg.target, network.env, out,
                        shared_domain=network.domain_id is None)
        stack.callback(target.stop)
        yield target, LockstepPlayer(side, cfg.target.input_topic, cfg.target.odom_topic,
                                     cfg.replay.scan_timeout_s, target_node=target.name,
                                     clock=cfg.replay.clock)
