"""Faults injected into a running wall-clock graph (:func:`maglev_bringup.run.hil.run_hil`).

A :class:`Fault` acts on one process of the graph ``at_s`` seconds (wall clock) after the
first sample:

- ``kill``: SIGKILL (the process ends at once, as on a crash);
- ``stop``: SIGSTOP, then SIGCONT after ``duration_s`` (a process that stalls: a page fault storm,
  a debugger, a scheduler starving it);
- ``nan``: the node (a controller) is stopped and an impostor publishes its output for every
  sample from then on with the effort NaN, as a controller whose numbers went bad would.

Faults of the device (it disconnects, or goes silent mid-stream) are the emulator's own options,
and sensor faults (stuck, dropped) are the scenario's (``sensor_faults``).
"""

import math
import os
import signal
import time
from dataclasses import dataclass

from maglev_msgs.msg import DofEffort, SensorSample

from maglev_bringup.compile.plan import Role
from maglev_common.node import SAMPLE_QOS
from maglev_common.topics import NAMESPACE
from maglev_common.validation import ConfigError

KINDS = ('kill', 'stop', 'nan')


@dataclass(frozen=True)
class Fault:
    """One fault: ``kind`` (:data:`KINDS`) on the process ``target`` (a node's name, or
    ``container`` for a composed graph), ``at_s`` s after the first sample, for ``duration_s`` s
    (``stop`` only)."""

    kind: str
    target: str
    at_s: float
    duration_s: float = 0.0

    def check(self, plan, processes):
        """Refuse a fault that cannot be injected into this graph, naming the field."""
        if self.kind not in KINDS:
            raise ConfigError('fault.kind', f'must be one of {", ".join(KINDS)}, got {self.kind!r}')
        if self.target not in processes:
            raise ConfigError('fault.target', f'{self.target!r} is not a process of this graph '
                                              f'({", ".join(processes)})')
        if self.kind == 'nan' and self.target not in [n.name for n in plan.role(Role.CONTROLLER)]:
            raise ConfigError('fault.target', f'nan replaces a controller\'s output; {self.target} is not one')
        if not (math.isfinite(self.at_s) and self.at_s >= 0.0 and math.isfinite(self.duration_s)
                and self.duration_s >= 0.0):
            raise ConfigError('fault.at_s', 'at_s and duration_s must be finite and >= 0')


class FaultInjector:
    """Injects ``fault`` into ``processes`` (name -> Popen) once it is due; ``injected_at`` is
    then its time.monotonic()."""

    def __init__(self, node, plan, processes, fault):
        fault.check(plan, processes)
        self.node, self.plan, self.processes, self.fault = node, plan, processes, fault
        self.injected_at = None
        self._resume_at = None
        self._impostor = None

    def poll(self, streaming_since):
        """Act if due (call it while the loop runs; ``streaming_since``: the first sample's time)."""
        now = time.monotonic()
        fault, process = self.fault, self.processes[self.fault.target]
        if self.injected_at is None and now >= streaming_since + fault.at_s:
            self.injected_at = now
            if process.poll() is None:
                os.kill(process.pid, signal.SIGKILL if fault.kind == 'kill' else signal.SIGSTOP)
            if fault.kind == 'stop':
                self._resume_at = now + fault.duration_s
            elif fault.kind == 'nan':
                self._start_impostor()
        if self._resume_at is not None and now >= self._resume_at:
            self._resume_at = None
            if process.poll() is None:
                os.kill(process.pid, signal.SIGCONT)

    def release(self):
        """Let a stopped process go on (before the run stops it)."""
        process = self.processes[self.fault.target]
        if self.fault.kind in ('stop', 'nan') and self.injected_at is not None and process.poll() is None:
            os.kill(process.pid, signal.SIGCONT)

    def _start_impostor(self):
        launch = self.plan.node(self.fault.target)
        publisher = self.node.create_publisher(DofEffort, f'{NAMESPACE}/{launch.topic}', SAMPLE_QOS)

        def on_sample(msg):
            publisher.publish(DofEffort(header=msg.header, sample=msg.sample, dof=launch.dof, effort=math.nan,
                                        reference=math.nan, error=math.nan))
        self._impostor = self.node.create_subscription(SensorSample, f'{NAMESPACE}/{self.plan.sensor_topics[0]}',
                                                       on_sample, SAMPLE_QOS)
