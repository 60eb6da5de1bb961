"""container: several maglev nodes in one process on one lean executor.

The analogue of an rclcpp component container for this graph: every node
stays a separate rclpy Node with its own name, parameters and topics, but they
share one process and one :class:`~maglev_common.executor.LeanExecutor`, so a
lockstep sample costs no process wake-ups, and messages between them are
delivered in-process (as rclcpp's intra-process communication; still published
on DDS for the other processes).  ``MAGLEV_INTRA_PROCESS=0`` turns that off.  Usage::

    container --node maglev_plant.plant_node:PlantNode:plant_node:params/plant_node.yaml \\
              --node maglev_controllers.rlq_node:RlqNode:heave_rlq:params/heave_rlq.yaml ... \\
              [--namespace /maglev] [--ros-args ...]

Each ``--node`` is ``<module>:<Class>:<node name>:<params file>``: any rclpy Node class
whose constructor takes the node options (``cli_args``), as the plan's
:attr:`~maglev_bringup.compile.plan.NodeLaunch.plugin` names it.
"""

import argparse
import importlib
import sys

from maglev_common.node import run_nodes
from maglev_common.topics import NAMESPACE


def node_factory(spec, namespace, context=None):
    """A callable building the node described by ``<module>:<Class>:<node name>:<params file>`` (in
    ``context``, default rclpy's global one)."""
    try:
        module_name, class_name, name, params_file = spec.split(':', 3)
    except ValueError:
        raise SystemExit(f'container: bad --node {spec!r}; expected <module>:<Class>:<node name>:<params file>') \
            from None
    try:
        node_class = getattr(importlib.import_module(module_name), class_name)
    except (ImportError, AttributeError) as error:
        raise SystemExit(f'container: --node {spec!r}: no node class {module_name}:{class_name} ({error})') from None
    cli_args = ['--ros-args', '-r', f'__node:={name}', '-r', f'__ns:={namespace}',
                '--params-file', params_file, '-p', 'use_sim_time:=true']

    def build():
        return node_class(cli_args=cli_args) if context is None else node_class(cli_args=cli_args, context=context)
    build.__name__ = name
    return build


def main(argv=None):
    """Console script ``container``."""
    argv = sys.argv[1:] if argv is None else argv
    ros_args = []
    if '--ros-args' in argv:
        index = argv.index('--ros-args')
        argv, ros_args = argv[:index], argv[index:]
    parser = argparse.ArgumentParser(prog='container', description=__doc__.split('\n\n')[0])
    parser.add_argument('--node', action='append', required=True, help='<module>:<Class>:<node name>:<params file>')
    parser.add_argument('--namespace', default=NAMESPACE)
    args = parser.parse_args(argv)
    factories = [node_factory(spec, args.namespace) for spec in args.node]
    return run_nodes(factories, ['container'] + ros_args, intra_process=True, end_process=True)


if __name__ == '__main__':
    raise SystemExit(main())
