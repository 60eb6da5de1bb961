"""A lean single-threaded executor for the lockstep data path.

rclpy's stock executors rebuild a wait set over every entity of every node
(subscriptions, timers, the six parameter services and the type-description
service of each node, guard conditions) on every callback, and wrap each
callback in a task.  In a lockstep control loop with about a dozen message
callbacks per sample that bookkeeping, not DDS, is the cost
(``shared/notes/rclpy-speed.md``).

:class:`LeanExecutor` waits on the subscriptions only, takes each ready
message and calls the callback directly.  Everything else (timers, parameter
services, guard conditions, clients) is served by a stock
``SingleThreadedExecutor`` holding the same nodes, polled without blocking at
least every ``housekeeping_period_s``: timers keep their period to within
that, ``ros2 param set`` keeps working, and shutdown (SIGINT, SIGTERM,
``rclpy.shutdown``) ends :meth:`spin` within one wait timeout.

The wait set and message take use ``rclpy.impl.implementation_singleton``,
which rclpy's own executors use but which is not a documented API.  The
module checks for exactly the calls it needs against the rclpy version it was
tested with (:data:`TESTED_RCLPY`); on any other version, or if a call is
missing, :func:`make_executor` warns and returns the stock executor.
"""

import os
import time
import warnings
import xml.etree.ElementTree as ElementTree
from contextlib import ExitStack

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.subscription import Subscription
from rclpy.utilities import get_default_context

#: rclpy versions whose internals this module was tested against (test_executor.py).
TESTED_RCLPY = ('7.1.',)
_WAIT_TIMEOUT_NS = 10_000_000
_WAIT_SET_CALLS = ('clear_entities', 'add_subscription', 'wait', 'get_ready_entities')


def _implementation():
    from rclpy.impl.implementation_singleton import rclpy_implementation
    return rclpy_implementation


def rclpy_version():
    """Installed rclpy version from its package.xml in the ament index ('' if unknown)."""
    try:
        share = get_package_share_directory('rclpy')
        return ElementTree.parse(os.path.join(share, 'package.xml')).findtext('version') or ''
    except (PackageNotFoundError, OSError, ElementTree.ParseError):
        return ''


def lean_support():
    """``''`` if the rclpy internals needed are present and tested, else the reason."""
    version = rclpy_version()
    if not version.startswith(TESTED_RCLPY):
        return f'rclpy {version or "(unknown version)"} is not one of the tested {TESTED_RCLPY}'
    try:
        wait_set_type = _implementation().WaitSet
    except (ImportError, AttributeError) as error:
        return f'rclpy implementation has no WaitSet ({error})'
    missing = [name for name in _WAIT_SET_CALLS if not hasattr(wait_set_type, name)]
    if missing:
        return f'rclpy WaitSet lacks {", ".join(missing)}'
    return ''


class LeanExecutor:
    """Waits on subscriptions only; serves every other entity through a stock executor.

    Parameters
    ----------
    context : rclpy.context.Context, optional
    housekeeping_period_s : float
        Longest wall time between two polls of timers and services.
    profile : bool
        Time every subscription callback (see :attr:`profile`).
    """

    def __init__(self, context=None, housekeeping_period_s=0.01, profile=False):
        self._context = context or get_default_context()
        #: ``{"<node> <- <topic>": [calls, seconds]}`` when profiling, else None.
        self.profile = {} if profile else None
        self._stock = SingleThreadedExecutor(context=self._context)
        self._nodes = []
        self._period = housekeeping_period_s

    def add_node(self, node):
        """Serve ``node``; returns True as rclpy's executors do."""
        self._nodes.append(node)
        return self._stock.add_node(node)

    def _subscriptions(self):
        return [s for node in self._nodes for s in node.subscriptions]

    def _entries(self, subscriptions):
        owner = {id(s): node.get_fully_qualified_name() for node in self._nodes for s in node.subscriptions}
        entries = []
        for s in subscriptions:
            callback = s.callback
            if self.profile is not None:
                callback = self._timed(f'{owner[id(s)]} <- {s.topic_name}', callback)
            entries.append((s.handle, s.handle.pointer, s.msg_type, s.raw, callback,
                            s._callback_type is Subscription.CallbackType.MessageOnly))
        return entries

    def _timed(self, key, callback):
        totals = self.profile.setdefault(key, [0, 0.0])

        def timed(*args):
            start = time.perf_counter()
            try:
                return callback(*args)
            finally:
                totals[0] += 1
                totals[1] += time.perf_counter() - start
        return timed

    def spin(self, until=None):
        """Run until the context shuts down or ``until()`` is true (checked at each housekeeping).

        Unlike ``rclpy.spin``, a shutdown (SIGINT, SIGTERM) returns normally.
        Exceptions raised by callbacks propagate.
        """
        self._until = until or (lambda: False)
        implementation = _implementation()
        while self._context.ok() and not self._until():
            subscriptions = self._subscriptions()
            if not subscriptions:
                # rcl refuses an empty wait set: serve the rest until a subscription appears.
                self._housekeeping(_WAIT_TIMEOUT_NS * 1e-9)
                continue
            if self._until():
                return
            with ExitStack() as stack:
                for subscription in subscriptions:
                    stack.enter_context(subscription.handle)
                stack.enter_context(self._context.handle)
                try:
                    wait_set = implementation.WaitSet(len(subscriptions), 0, 0, 0, 0, 0, self._context.handle)
                    self._serve(wait_set, subscriptions)
                except implementation.RCLError:
                    if self._context.ok():
                        raise
                    return  # shut down while waiting or taking

    def _serve(self, wait_set, subscriptions):
        entries = self._entries(subscriptions)
        count = len(subscriptions)
        next_housekeeping = 0.0
        context = self._context
        while context.ok():
            wait_set.clear_entities()
            for entry in entries:
                wait_set.add_subscription(entry[0])
            wait_set.wait(_WAIT_TIMEOUT_NS)
            ready = wait_set.get_ready_entities('subscription')
            if ready:
                for handle, pointer, msg_type, raw, callback, message_only in entries:
                    if pointer in ready:
                        taken = handle.take_message(msg_type, raw)
                        if taken is not None:
                            if message_only:
                                callback(taken[0])
                            else:
                                callback(*taken)
            now = time.monotonic()
            if now >= next_housekeeping:
                next_housekeeping = now + self._period
                self._housekeeping(0.0)
                if len(self._subscriptions()) != count or self._until():
                    return  # done, or a subscription was added or removed: rebuild the wait set

    def _housekeeping(self, timeout_sec):
        """Serve timers, services and guard conditions; a shutdown meanwhile ends quietly."""
        try:
            self._stock.spin_once(timeout_sec=timeout_sec)
        except (ExternalShutdownException, _implementation().RCLError):
            if self._context.ok():
                raise

    def shutdown(self, timeout_sec=None):
        """Shut the stock part down (nodes are left to their owner)."""
        return self._stock.shutdown(timeout_sec)


def spin_until(executor, until, poll_period_s=0.05):
    """Spin ``executor`` (lean or stock) until ``until()`` is true or the context shuts down."""
    if isinstance(executor, LeanExecutor):
        executor.spin(until=until)
        return
    while executor.context.ok() and not until():
        executor.spin_once(timeout_sec=poll_period_s)


def make_executor(context=None, logger=None, profile=False):
    """A :class:`LeanExecutor`, or the stock executor with a warning if the internals differ."""
    reason = lean_support()
    if reason:
        message = f'lean executor unavailable ({reason}); using rclpy SingleThreadedExecutor'
        if logger is not None:
            logger.warning(message)
        else:
            warnings.warn(message, RuntimeWarning, stacklevel=2)
        return SingleThreadedExecutor(context=context or get_default_context())
    return LeanExecutor(context, profile=profile)
