"""One run's session: its ROS context and domain, the runner's node and executor, the processes it
starts with their logs, and the ordered stop.

Every runner is a composition over one session: the lockstep graph and the rig side of a split run
(:mod:`~maglev_bringup.run.graph`), the wall-clock graph and the device side of a split run
(:mod:`~maglev_bringup.run.hil`)::

    with RunSession('maglev_run', domain_id) as session:
        session.start(commands, logs_dir)
        session.spin_until(done, timeout_s=60.0)
        session.stop()
    failure = failure or session.close_failure

The stop order is fixed here, for every runner: the processes first (SIGINT, then SIGTERM, then
SIGKILL, while the executor spins, so that their final statuses and flushed messages are taken), then
what was registered with :meth:`RunSession.on_close`, last registered first (a composed graph's nodes,
then the bag writer), then the executor, the runner's node and the context.
"""

import os
import time

import rclpy

from maglev_bringup.analysis.bag import WriterError
from maglev_common.executor import make_executor, spin_until
from maglev_common.node import write_callback_profile
from maglev_common.topics import NAMESPACE

from .launcher import run_environment, start_process, stop_processes

#: Wall time allowed for the nodes' final statuses (their counts) once they are asked to stop.
FINALS_TIMEOUT_S = 5.0


class RunSession:
    """The ROS side and the processes of one run (module docstring).

    Parameters
    ----------
    name : str
        The runner's node name, in the graph's namespace.
    domain_id : int, optional
        The DDS domain of the run and of every process it starts (default: ``ROS_DOMAIN_ID`` of the
        environment, else 0).  Two runs at once need different domains.
    intra_process : bool
        Deliver messages in-process between the nodes added to :attr:`executor` (a composed graph).
    profile : bool
        Time every subscription callback (``MAGLEV_PROFILE_DIR``), written at :meth:`close`.
    stop_grace_s : dict, optional
        ``{process name: s}`` each stop signal waits for that process before the next one.
    """

    def __init__(self, name, domain_id=None, intra_process=False, profile=False, stop_grace_s=None):
        self.env = run_environment(domain_id)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(self.env.get('ROS_DOMAIN_ID', '0') or 0))
        self.processes = {}         # process name -> Popen
        self.close_failure = ''     # what the first closer that failed said ('' when none did)
        self._stop_grace_s = stop_grace_s
        self._logs, self._closers = [], []
        self.node = self.executor = None
        try:
            self.node = rclpy.create_node(name, namespace=NAMESPACE, context=self.context)
            self.executor = make_executor(self.context, logger=self.node.get_logger(), profile=profile,
                                          intra_process=intra_process)
            self.executor.add_node(self.node)
        except BaseException:
            self._shut_down()
            raise

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()
        return False

    def start(self, commands, logs_dir):
        """Start every command of ``commands`` ({process name: argv}) with its output in
        ``logs_dir/<name>.log``, in the session's environment."""
        for name, command in commands.items():
            log = open(os.path.join(logs_dir, f'{name}.log'), 'w', encoding='utf-8')
            self._logs.append(log)
            self.processes[name] = start_process(command, log, self.env)

    def spin_until(self, until, timeout_s=None):
        """Spin the executor until ``until()`` is true or ``timeout_s`` (s of wall clock) has passed;
        returns ``until()``."""
        if timeout_s is None:
            spin_until(self.executor, until)
        else:
            deadline = time.monotonic() + timeout_s
            spin_until(self.executor, lambda: until() or time.monotonic() > deadline)
        return until()

    def exited(self, names=None):
        """``{name: exit status}`` of the processes (of ``names``, default all) that have ended."""
        return {name: p.returncode for name, p in self.processes.items()
                if (names is None or name in names) and p.poll() is not None}

    def exit_codes(self):
        """``{name: exit status}`` of every process started (None for one still running)."""
        return {name: p.poll() for name, p in self.processes.items()}

    def stop(self):
        """Stop every process still running (SIGINT, SIGTERM, SIGKILL), spinning meanwhile."""
        stop_processes(self.processes, self.executor, self._stop_grace_s)

    def on_close(self, close):
        """Call ``close()`` at :meth:`close`, once the processes are stopped; it returns '' or what failed
        (kept in :attr:`close_failure` if it is the first)."""
        self._closers.append(close)

    def close(self):
        """The ordered stop (module docstring).  Idempotent."""
        try:
            self.stop()
            while self._closers:
                failure = self._closers.pop()()
                self.close_failure = self.close_failure or failure or ''
        finally:
            for log in self._logs:
                log.close()
            self._logs = []
            self._shut_down()

    def _shut_down(self):
        if self.executor is not None:
            self.executor.shutdown()
            write_callback_profile(self.executor)
            self.executor = None
        if self.node is not None:
            self.node.destroy_node()
            self.node = None
        if self.context.ok():
            rclpy.shutdown(context=self.context)


def close_bag(bag):
    """Close the run's bag; '' or the bag writer's failure."""
    try:
        bag.close()
    except WriterError as error:
        return str(error)
    return ''
