"""allocation_node: per-DOF efforts to coil voltages (seed 001 sec. 3.3, Annex D).

Subscribes ``<dof>/effort`` for every DOF in ``dofs`` (maglev_msgs/DofEffort)
and ``gap_state`` (maglev_msgs/DofState, measured gaps), waits until all of
sample ``k`` are in, and publishes ``coil_command`` (maglev_msgs/CoilCommand):
the exact inverse (3.41) then ``v_i = z_i sqrt(F_i / k_v,i)`` limited to
``0..max_volts``.

If a sample stays incomplete for ``input_timeout_s`` (wall time), the node
reports the missing inputs on /diagnostics and commands ``safe_volts`` for
that sample (``safe_state: true``) instead of leaving the coils on the last
command.  The sample stays open: if its inputs still arrive (the lockstep's
re-send after a slow start), its command is computed and sent after the safe one.
"""

import math

from diagnostic_msgs.msg import DiagnosticStatus
from maglev_msgs.msg import CoilCommand, DofEffort, DofState
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from maglev_common.messages import MessageBuilder
from maglev_common.node import SAMPLE_QOS, SampleAssembler, SampleCache, StageDiagnostics, declare_parameters, run_node
from maglev_common.topics import COIL_COMMAND, GAP_STATE, effort
from maglev_common.validation import ConfigError

from .config import ALLOCATION_PARAMETERS, build_allocation

_GAPS = GAP_STATE
build_command = MessageBuilder(CoilCommand)


class AllocationNode(Node):
    """Thin ROS wrapper of :class:`maglev_controllers.allocation.ExactInverseAllocation`."""

    def __init__(self, **node_options):
        super().__init__('allocation_node', **node_options)
        self.values = declare_parameters(self, ALLOCATION_PARAMETERS)
        self.allocation = build_allocation(self.values)
        self._dofs = list(self.values['dofs'])
        self._gap_names = list(self.values['gap_names'])
        self._inputs = SampleAssembler(self._dofs + [_GAPS])
        self._publisher = self.create_publisher(CoilCommand, COIL_COMMAND, SAMPLE_QOS)
        for dof in self._dofs:
            self.create_subscription(DofEffort, effort(dof),
                                     lambda msg, dof=dof: self._on_effort(dof, msg), SAMPLE_QOS)
        self.create_subscription(DofState, _GAPS, self._on_gaps, SAMPLE_QOS)
        self.diagnostics = StageDiagnostics(self)
        self._cache = SampleCache(self.diagnostics)
        self.create_timer(0.05, self._check_inputs, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_effort(self, dof, msg):
        if msg.dof != dof:
            self._reject(msg.sample, f'{dof}/effort carries the effort of {msg.dof!r}')
            return
        self._on_input(dof, msg, msg.effort)

    def _on_gaps(self, msg):
        if list(msg.names) != self._gap_names or len(msg.position) != len(self._gap_names):
            self._reject(msg.sample, f'gap_state must carry {self._gap_names}, got {list(msg.names)} '
                                     f'with {len(msg.position)} positions')
            return
        self._on_input(_GAPS, msg, list(msg.position))

    def _on_input(self, key, msg, value):
        if self._cache.replay(msg.sample):
            return
        values = value if isinstance(value, list) else [value]
        if not all(map(math.isfinite, values)):
            self._reject(msg.sample, f'{key} is not finite: {values}')
            return
        inputs = self._inputs.add(msg.sample, key, (msg.header, value))
        if inputs is None:
            return
        header, gaps = inputs[_GAPS]
        try:
            volts = self.allocation.volts([inputs[d][1] for d in self._dofs], gaps)
        except ConfigError as error:
            self._reject(msg.sample, str(error))
            return
        self._command(header, msg.sample, volts)
        self.diagnostics.running(msg.sample)

    def _command(self, header, sample, volts, safe_state=False):
        out = build_command(header=header, sample=sample, volts=volts, safe_state=safe_state)
        if safe_state:
            # Not the sample's answer: should its inputs still come (a lockstep re-send), the command follows.
            self._publisher.publish(out)
            self.diagnostics.count(self._publisher, 'fallback')
        else:
            self._cache.publish(sample, (self._publisher, out))

    def _reject(self, sample, reason):
        self.diagnostics.reject(self.get_logger(), sample, reason, self._cache.sample)

    def _check_inputs(self):
        pending = self._inputs.pending()
        if not pending or pending[2] <= self.values['input_timeout_s']:
            return
        sample, missing, age = pending
        message = f'lost input {", ".join(missing)}: sample {sample} incomplete for {age:.2f} s, safe command sent'
        self.get_logger().error(message)
        self.diagnostics.set(DiagnosticStatus.ERROR, message, last_sample=self._cache.sample)
        header = next(iter(self._inputs.abandon(sample).values()))[0]
        self._command(header, sample, list(self.values['safe_volts']), safe_state=True)


def main(args=None):
    """Console script ``allocation_node``."""
    return run_node(AllocationNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
