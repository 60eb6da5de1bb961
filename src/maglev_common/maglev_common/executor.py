"""A lean single-threaded executor for the lockstep data path.

rclpy's stock executors rebuild a wait set over every entity of every node
(subscriptions, timers, the six parameter services and the type-description
service of each node, guard conditions) on every callback, and wrap each
callback in a task.  In a lockstep control loop with about a dozen message
callbacks per sample that bookkeeping, not DDS, is the cost (BENCHMARKS.md).

:class:`LeanExecutor` waits on the subscriptions and timers, takes each ready
message and calls the callbacks directly.  Everything else (parameter services,
guard conditions, clients, event handlers, timers with coroutine callbacks) is
served by a stock ``SingleThreadedExecutor`` holding the same nodes, polled
without blocking, because one such poll is dear: the stock executor rebuilds its
wait set over every entity (1.7-3.3 ms with the graph's dozen nodes on this
workspace's benchmark machine, half of it the QoS event handlers, three waitables
per endpoint; BENCHMARKS.md).  Every ``housekeeping_period_s`` a wait set of the
nodes' services, clients and stock timers alone (a few hundred microseconds)
tells whether a request (``ros2 param set``), a response or a due timer is
waiting, and only then is the stock executor polled; the rest only the stock
executor can tell ready, so it is also polled every ``housekeeping_period_s``
while a node has a guard condition or a waitable other than the QoS event
handlers, and otherwise only every ``events_period_s`` (an incompatible-QoS
warning comes that much later).  (The services are not in the lean loop's own
wait set: adding them costs ~2 us each on every turn.)  ``until()``, a change
of the nodes' entities and shutdown (SIGINT, SIGTERM, ``rclpy.shutdown``) end
:meth:`spin` within ``housekeeping_period_s``.

In-process delivery (``intra_process=True``, the composed container): a message
published by one of the executor's nodes on a topic that another of its nodes
subscribes is handed to that subscription's callback as the same Python
object, through a FIFO served by the loop, without serialisation or a DDS
round trip (as rclcpp's intra-process communication); a raw subscription
there (a recorder's) is handed the message's CDR bytes, serialised once.  It is
published on DDS too whenever a reader outside the executor is matched
(another process's node, ``ros2 topic echo``), and not otherwise.  The subscriptions served in-process
are taken over for the nodes' lifetime: their DDS readers are destroyed (Fast
DDS would otherwise deliver every DDS copy to them, ~11 us per reader and
message, only for it to be dropped), and a routed publisher's
``get_subscription_count`` counts them with the DDS readers.  Consequences,
named here because they matter when swapping nodes: inside one container, a
topic with an in-process publisher is served by that publisher only, and
graph introspection (``ros2 node info``) does not list those subscriptions;
if the in-process publisher goes, the subscription is re-created on DDS; a node
cannot destroy a subscription the executor has taken over (its callback stays
served).  The publishers keep their wrappers between spins (what is published
meanwhile is queued for the next spin) until :meth:`LeanExecutor.shutdown`;
what a node publishes before the first spin, while its subscribers still have
DDS readers, is lost with those readers.  :meth:`LeanExecutor.remove_node`
drops what is queued for the removed node's subscriptions and rebuilds the
routes at the next spin.
An in-process subscription in a :class:`BackgroundCallbackGroup` (a recorder's)
is served when the loop is otherwise idle: what is published to it waits in a
queue of its own until nothing else is queued or ready, and is then delivered a
few messages at a time (:data:`_BACKGROUND_SLICE`), so that it adds no latency to
the sample it records; past :data:`_BACKGROUND_LIMIT` messages waiting (a loop
that is never idle) it is served beside the rest, :data:`_DRAIN_BUDGET` messages
a turn (never the whole backlog at once).  Its order per topic is kept.
Subscribers must not modify a received message, and publishers must be called as
``publisher.publish(msg)`` at publish time: the executor wraps that method when
it starts, so a bound ``publish`` stored earlier would bypass in-process
delivery (the nodes of this workspace do neither).  A message published from
another thread (the serial driver's reader) is queued the same way and wakes
the loop through a guard condition of the executor's own, which is in the
loop's wait set with the DDS subscriptions.

The wait set and message take use ``rclpy.impl.implementation_singleton``,
which rclpy's own executors use but which is not a documented API.  The
module checks for exactly the calls it needs against the rclpy version it was
tested with (:data:`TESTED_RCLPY`); on any other version, or if a call is
missing, :func:`make_executor` warns and returns the stock executor.
"""

import inspect
import os
import threading
import time
import warnings
import xml.etree.ElementTree as ElementTree
from collections import deque
from contextlib import ExitStack
from dataclasses import dataclass

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.event_handler import EventHandler
from rclpy.exceptions import InvalidHandle
from rclpy.executors import (ConditionReachedException, ExternalShutdownException, ShutdownException,
                             SingleThreadedExecutor, TimeoutException)
from rclpy.guard_condition import GuardCondition
from rclpy.serialization import serialize_message
from rclpy.subscription import Subscription
from rclpy.timer import Timer
from rclpy.utilities import get_default_context

#: rclpy versions whose internals this module was tested against (test_executor.py).
TESTED_RCLPY = ('7.1.',)
_WAIT_TIMEOUT_NS = 10_000_000
_DRAIN_BUDGET = 64   # in-process messages between two polls of DDS
_HOUSEKEEPING_BUDGET = 16   # callbacks (service requests, guard conditions) served per housekeeping poll
_BACKGROUND_SLICE = 4       # background messages delivered per idle turn (~25 us each for a recorder)
_BACKGROUND_LIMIT = 5000    # background messages waiting beyond which they are delivered with the rest
#: A turn of the loop longer than this (it waits at most 10 ms) is a stall: the process was stopped or
#: starved, or a callback ran this long.  :attr:`LeanExecutor.on_stall` is told.
STALL_S = 0.1
_WAIT_SET_CALLS = ('clear_entities', 'add_subscription', 'add_guard_condition', 'add_timer', 'add_service',
                   'add_client', 'wait', 'get_ready_entities')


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
    missing = [name for name in ('call_timer', 'is_timer_ready') if not hasattr(_implementation().Timer, name)]
    if missing:
        return f'rclpy Timer lacks {", ".join(missing)}'
    return ''


def _lean_timer(timer):
    """True for a timer the lean loop calls itself (a plain function: a coroutine needs the stock executor)."""
    return isinstance(timer, Timer) and not inspect.iscoroutinefunction(timer.callback)


class _Housekeeping(SingleThreadedExecutor):
    """The stock executor for everything but subscriptions and plain-function timers (the lean loop
    owns those); the QoS event handlers only while :attr:`events_due`."""

    #: Whether this poll includes the QoS event handlers (:class:`rclpy.event_handler.EventHandler`).
    events_due = True

    def can_execute(self, entity):
        return (not isinstance(entity, Subscription) and not _lean_timer(entity)
                and (self.events_due or not isinstance(entity, EventHandler)) and super().can_execute(entity))


class BackgroundCallbackGroup(MutuallyExclusiveCallbackGroup):
    """The callback group of subscriptions that a :class:`LeanExecutor` serves in-process when it is
    otherwise idle (module docstring); to any other executor, a mutually exclusive group."""


@dataclass
class _Asks:
    """What the stock executor serves that a wait set of its own can tell ready cheaply: a service with
    a request, a client with a response, a stock timer (a coroutine's) that is due.  Guard conditions
    (a wait consumes their trigger) and waitables (an action's, say) only the stock executor can tell
    ready: while a node has one (``only_events`` false), the stock executor is polled every
    ``housekeeping_period_s``; otherwise, with only the QoS event handlers left to it, every
    ``events_period_s``, and whenever :meth:`ready`."""

    services: list
    clients: list
    timers: list
    only_events: bool
    wait_set: object = None

    def ready(self):
        """True if a service, client or stock timer is ready now (a wait without blocking)."""
        if not (self.services or self.clients or self.timers):
            return False
        wait_set = self.wait_set
        wait_set.clear_entities()
        for service in self.services:
            wait_set.add_service(service.handle)
        for client in self.clients:
            wait_set.add_client(client.handle)
        for timer in self.timers:
            wait_set.add_timer(timer.handle)
        wait_set.wait(0)
        return bool((self.services and wait_set.get_ready_entities('service'))
                    or (self.clients and wait_set.get_ready_entities('client'))
                    or (self.timers and wait_set.get_ready_entities('timer')))


@dataclass
class _Absorbed:
    """A subscription served in-process (its DDS reader destroyed), with what re-creates it."""

    node: object
    topic: str
    msg_type: type
    qos: object
    callback_group: object
    node_callback: object
    callback: object   # node_callback (given the CDR bytes if raw), timed when profiling
    raw: bool
    background: bool   # in a BackgroundCallbackGroup: served when the loop is idle


def _serialising(raw_callback):
    """The in-process callback of a raw reader (a recorder): it gets the message's CDR bytes, as from DDS."""
    def callback(msg):
        return raw_callback(serialize_message(msg))
    return callback


class LeanExecutor:
    """Waits on subscriptions and timers; serves every other entity through a stock executor.

    Parameters
    ----------
    context : rclpy.context.Context, optional
    housekeeping_period_s : float
        Longest wall time between two checks of ``until()`` and of the nodes' entities, and between two
        polls of the stock executor while a node has guard conditions or waitables (module docstring).
    events_period_s : float
        Longest wall time between two polls of the stock executor otherwise (the QoS event handlers).
    profile : bool
        Time every subscription callback (see :attr:`profile`).
    intra_process : bool
        Deliver messages between this executor's nodes in-process (module docstring).
    """

    def __init__(self, context=None, housekeeping_period_s=0.05, events_period_s=1.0, profile=False,
                 intra_process=False):
        self._context = context or get_default_context()
        #: ``{"<node> <- <topic>": [calls, seconds]}`` when profiling, else None.
        self.profile = {} if profile else None
        self._stock = _Housekeeping(context=self._context)
        self._nodes = []
        self._period = housekeeping_period_s
        self._events_period = events_period_s
        self._next_events = 0.0
        self._intra_process = intra_process
        self._queue = deque()
        self._background = deque()   # (callback, msg) for the background readers
        self._routed = {}   # id(publisher) -> (publisher, its own publish, its own get_subscription_count)
        self._matches = {}  # id(publisher) -> (its own get_subscription_count, [DDS readers matched])
        self._absorbed = []  # _Absorbed subscriptions, served in-process for the nodes' lifetime
        self._wake = GuardCondition(None, None, context=self._context)
        self._loop_thread = None
        self._stopped = False
        self._stop_requested = False
        #: ``on_stall(seconds)``, if set, is called (in the loop's thread) after a turn of the loop that
        #: took longer than :data:`STALL_S`, with its length: how a node says it was not scheduled.
        self.on_stall = None

    @property
    def context(self):
        """The context whose shutdown ends :meth:`spin` (as rclpy's executors)."""
        return self._context

    def add_node(self, node):
        """Serve ``node``; returns True as rclpy's executors do."""
        self._nodes.append(node)
        return self._stock.add_node(node)

    def remove_node(self, node):
        """Stop serving ``node`` (as rclpy's executors): its in-process subscriptions go, with what is
        queued for them; the routes are rebuilt at the next spin (a reader it fed in-process gets its
        DDS reader back)."""
        self._nodes.remove(node)
        self._stock.remove_node(node)
        gone = {id(e.callback) for e in self._absorbed if e.node is node}
        self._absorbed = [e for e in self._absorbed if e.node is not node]
        for queue in (self._queue, self._background):
            kept = [item for item in queue if id(item[0]) not in gone]
            queue.clear()            # (in place: the routed publishers hold these deques)
            queue.extend(kept)

    def _subscriptions(self):
        return [s for node in self._nodes for s in node.subscriptions]

    def _timers(self):
        return [t for node in self._nodes for t in node.timers if _lean_timer(t)]

    def _asks(self):
        """The nodes' :class:`_Asks` now."""
        nodes = self._nodes
        return _Asks([s for node in nodes for s in node.services], [c for node in nodes for c in node.clients],
                     [t for node in nodes for t in node.timers if not _lean_timer(t)],
                     not any(True for node in nodes for _ in node.guards)     # (node.guards is an iterator)
                     and all(isinstance(w, EventHandler) for node in nodes for w in node.waitables))

    def _entities(self):
        """Identities of the nodes' entities (subscriptions, publishers, timers, services, clients, guard
        conditions, waitables): a change means rebuilding the wait set and the routes."""
        return tuple(id(e) for node in self._nodes
                     for e in (*node.subscriptions, *node.publishers, *node.timers, *node.services, *node.clients,
                               *node.guards, *node.waitables))

    def _unroute(self, keep=()):
        """Give every wrapped publisher not in ``keep`` (ids) its own ``publish`` and
        ``get_subscription_count`` back."""
        for key in [k for k in self._routed if k not in keep]:
            publisher, _, _ = self._routed.pop(key)
            self._matches.pop(key, None)
            del publisher.publish, publisher.get_subscription_count

    def _route(self, subscriptions):
        """Wire in-process delivery; returns the subscriptions left to the DDS wait set."""
        if not self._intra_process:
            return subscriptions
        publishers = {}
        for node in self._nodes:
            for publisher in node.publishers:
                publishers.setdefault(publisher.topic_name, []).append(publisher)
        for s in subscriptions:
            if s.topic_name in publishers and s._callback_type is Subscription.CallbackType.MessageOnly:
                self._absorb(s)
        for entry in [e for e in self._absorbed if e.topic not in publishers]:
            self._restore(entry)   # its in-process publisher has gone: back to DDS
        targets = {}
        for entry in self._absorbed:
            foreground, background = targets.setdefault(entry.topic, ([], []))
            (background if entry.background else foreground).append(entry.callback)
        routed = {id(p) for topic in targets for p in publishers[topic]}
        self._unroute(keep=routed)
        for topic, (foreground, background) in targets.items():
            for publisher in publishers[topic]:
                # The wrappers stay between spins: what is published meanwhile waits in the queue.
                own = self._routed.get(id(publisher), (publisher, publisher.publish, publisher.get_subscription_count))
                self._routed[id(publisher)] = own
                publisher.publish, publisher.get_subscription_count = self._publisher(
                    id(publisher), own[1], own[2], tuple(foreground), tuple(background))
        return self._subscriptions()

    def _absorb(self, subscription):
        """Take over a subscription served in-process: its DDS reader is destroyed, since every
        message published to it in DDS would otherwise be delivered to it (and never taken)."""
        node = next(n for n in self._nodes if subscription in n.subscriptions)
        key = f'{node.get_fully_qualified_name()} <- {subscription.topic_name}'
        callback = _serialising(subscription.callback) if subscription.raw else subscription.callback
        self._absorbed.append(_Absorbed(node, subscription.topic_name, subscription.msg_type,
                                        subscription.qos_profile, subscription.callback_group,
                                        subscription.callback, self._callback(key, callback), subscription.raw,
                                        isinstance(subscription.callback_group, BackgroundCallbackGroup)))
        node.destroy_subscription(subscription)

    def _restore(self, entry):
        entry.node.create_subscription(entry.msg_type, entry.topic, entry.node_callback, entry.qos,
                                       callback_group=entry.callback_group, raw=entry.raw)
        self._absorbed.remove(entry)

    def _publisher(self, key, dds_publish, dds_count, targets, background):
        """``publish`` and ``get_subscription_count`` of a publisher with in-process readers (``targets``,
        and ``background`` ones): the message is queued for each of them and published on DDS only while
        a reader there is matched.  That count is read when the route is made and every
        ``housekeeping_period_s`` (:meth:`_refresh_matches`; a C call of ~1-3 us, too dear for every
        publication), so a reader matched in another process gets the publisher's messages within
        ``housekeeping_period_s`` of its match: as if discovery had taken that much longer."""
        queue, later, wake = self._queue, self._background, self._wake
        readers = len(targets) + len(background)
        matched = [dds_count()]
        self._matches[key] = (dds_count, matched)

        def publish(msg):
            for callback in targets:
                queue.append((callback, msg))
            for callback in background:
                later.append((callback, msg))
            if threading.get_ident() != self._loop_thread:
                wake.trigger()    # from another thread (the serial driver's reader): wake the loop
            if matched[0]:
                dds_publish(msg)

        def get_subscription_count():
            matched[0] = dds_count()
            return matched[0] + readers
        return publish, get_subscription_count

    def _refresh_matches(self):
        """Read again how many DDS readers each routed publisher has matched (none once it is destroyed:
        its route goes at the next spin)."""
        for dds_count, matched in self._matches.values():
            try:
                matched[0] = dds_count()
            except InvalidHandle:
                matched[0] = 0

    def _owners(self):
        return {id(s): node.get_fully_qualified_name() for node in self._nodes for s in node.subscriptions}

    def _callback(self, key, callback):
        return callback if self.profile is None else self._timed(key, callback)

    def _entries(self, subscriptions):
        owner = self._owners()
        return [(s.handle, s.handle.pointer, s.msg_type, s.raw, self._callback(f'{owner[id(s)]} <- {s.topic_name}', s.callback),
                 s._callback_type is Subscription.CallbackType.MessageOnly) for s in subscriptions]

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
        """Run until the context shuts down or ``until()`` is true (checked every ``housekeeping_period_s``).

        Unlike ``rclpy.spin``, a shutdown (SIGINT, SIGTERM) returns normally.
        Exceptions raised by callbacks propagate.
        """
        self._until = until or (lambda: False)
        self._loop_thread = threading.get_ident()
        implementation = _implementation()
        try:
            while self._context.ok() and not self._stopped and not self._stop_requested and not self._until():
                subscriptions = self._route(self._subscriptions())
                timers = self._timers()
                asks = self._asks()
                entities = self._entities()
                try:
                    with ExitStack() as stack:
                        for entity in subscriptions + timers + asks.services + asks.clients + asks.timers:
                            stack.enter_context(entity.handle)
                        stack.enter_context(self._wake.handle)
                        stack.enter_context(self._context.handle)
                        wait_set = implementation.WaitSet(len(subscriptions), 1, len(timers), 0, 0, 0,
                                                          self._context.handle)
                        asks.wait_set = implementation.WaitSet(0, 0, len(asks.timers), len(asks.clients),
                                                               len(asks.services), 0, self._context.handle)
                        self._serve(wait_set, subscriptions, timers, asks, entities)
                except implementation.RCLError:
                    if self._context.ok():
                        raise
                    return  # shut down (SIGINT, SIGTERM) while waiting, taking or publishing
        finally:
            self._loop_thread = None

    def _drain(self, deadline):
        """Deliver queued in-process messages until the queue is empty, :data:`_DRAIN_BUDGET` messages or
        ``deadline``; True if the queue is empty (DDS input and housekeeping get their turn between)."""
        queue = self._queue
        n = 0
        while queue:
            callback, msg = queue.popleft()
            callback(msg)
            n += 1
            if n >= _DRAIN_BUDGET or (not n % 16 and time.monotonic() >= deadline):
                return not queue
        return True

    def _drain_background(self, budget):
        """Deliver up to ``budget`` messages queued for the background readers."""
        queue = self._background
        for _ in range(min(budget, len(queue))):
            callback, msg = queue.popleft()
            callback(msg)

    def _serve(self, wait_set, subscriptions, timers, asks, entities):
        """The loop over one wait set: the subscriptions on DDS, the timers and the executor's wake-up
        guard condition (triggered by in-process messages from other threads), so it is never empty;
        every ``housekeeping_period_s``, the checks and :meth:`_Asks.ready`."""
        entries = self._entries(subscriptions)
        timer_entries = [(t.handle, t.handle.pointer, t.callback) for t in timers]
        wake = self._wake.handle
        poll_period = self._events_period if asks.only_events else self._period
        next_check = next_poll = 0.0
        context = self._context
        turn = time.monotonic()
        while context.ok() and not self._stopped and not self._stop_requested:
            # In-process messages first; while any are left, poll DDS without blocking.
            drained = self._drain(next_check)
            wait_set.clear_entities()
            for entry in entries:
                wait_set.add_subscription(entry[0])
            for handle, _, _ in timer_entries:
                wait_set.add_timer(handle)
            wait_set.add_guard_condition(wake)
            if drained and not self._queue and not self._background:
                wait_set.wait(min(_WAIT_TIMEOUT_NS, max(0, int((next_check - time.monotonic()) * 1e9))))
            else:
                # A poll: with nothing ready, rmw_wait(0) still sleeps (~90 us here, the kernel's timer
                # slack); with the wake-up condition triggered it returns at once with whatever is ready.
                self._wake.trigger()
                wait_set.wait(0)
            woke = time.monotonic()
            if woke - turn > STALL_S and self.on_stall is not None:
                self.on_stall(woke - turn)      # before what waited meanwhile: the first thing it says
            timers_ready = wait_set.get_ready_entities('timer') if timer_entries else ()
            if timers_ready:
                for handle, pointer, callback in timer_entries:
                    if pointer in timers_ready and handle.is_timer_ready():   # (an earlier callback may cancel it)
                        handle.call_timer()
                        callback()
            ready = wait_set.get_ready_entities('subscription') if entries else ()
            if self._background:
                if len(self._background) > _BACKGROUND_LIMIT:
                    self._drain_background(_DRAIN_BUDGET)    # a loop never idle: catch up by slices, not at once
                elif not (self._queue or timers_ready or ready):
                    self._drain_background(_BACKGROUND_SLICE)    # idle: nothing else queued or ready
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
            if now - woke > STALL_S and self.on_stall is not None:
                self.on_stall(now - woke)       # (a callback that long, or stopped within one)
            turn = now
            if now >= next_check:
                self._refresh_matches()
                if now >= next_poll or asks.ready():
                    self._housekeeping()
                    next_poll = time.monotonic() + poll_period
                if self._entities() != entities or self._until():
                    return  # done, or an entity was added or removed: rebuild the wait set and routes
                # (A service may block on purpose, a lifecycle transition: no stall of the loop's.)
                turn = time.monotonic()
                next_check = turn + self._period

    def _housekeeping(self):
        """Serve what is ready among the services, guard conditions and the rest of the stock
        executor's entities (up to ``_HOUSEKEEPING_BUDGET`` callbacks, without waiting); a shutdown
        meanwhile ends quietly.  This is ``SingleThreadedExecutor.spin_once(0)`` in a loop; the QoS event
        handlers are in it every ``events_period_s``."""
        now = time.monotonic()
        self._stock.events_due = now >= self._next_events
        if self._stock.events_due:
            self._next_events = now + self._events_period
        try:
            for _ in range(_HOUSEKEEPING_BUDGET):
                try:
                    handler, _, _ = self._stock.wait_for_ready_callbacks(0.0)
                except (TimeoutException, ShutdownException, ConditionReachedException):
                    return
                handler()
                if handler.exception() is not None:
                    raise handler.exception()
        except (ExternalShutdownException, _implementation().RCLError):
            if self._context.ok():
                raise

    def flush(self, budget=100_000):
        """Deliver what is queued in-process now, outside :meth:`spin` (what the callbacks publish
        meanwhile too, up to ``budget`` messages): a node stopping gives its in-process readers (a
        recorder) everything it published before the routes go.  Returns the messages left."""
        self._loop_thread = threading.get_ident()
        try:
            for _ in range(budget):
                queue = self._queue or self._background     # the samples' readers first, as in spin
                if not queue:
                    break
                callback, msg = queue.popleft()
                callback(msg)
        finally:
            self._loop_thread = None
        return len(self._queue) + len(self._background)

    def stop(self):
        """End :meth:`spin` within one wait (safe from a signal handler or another thread); the nodes,
        routes and context stay usable, so that the nodes can still publish (their final status)."""
        self._stop_requested = True
        if not self._stopped:
            self._wake.trigger()

    def shutdown(self, timeout_sec=None):
        """Stop :meth:`spin` (from any thread), give the publishers their own ``publish`` back, drop
        what is still queued, and shut the stock part down (nodes are left to their owner)."""
        if not self._stopped:
            self._stopped = True
            if self._loop_thread is not None:
                self._wake.trigger()    # spinning in another thread: end its wait now
            self._wake.destroy()        # (once the loop no longer holds it)
            self._unroute()
            self._queue.clear()
            self._background.clear()
        return self._stock.shutdown(timeout_sec)


def spin_until(executor, until, poll_period_s=0.05):
    """Spin ``executor`` (lean or stock) until ``until()`` is true or the context shuts down."""
    if isinstance(executor, LeanExecutor):
        executor.spin(until=until)
        return
    while executor.context.ok() and not until():
        executor.spin_once(timeout_sec=poll_period_s)


def make_executor(context=None, logger=None, profile=False, intra_process=False):
    """A :class:`LeanExecutor`, or the stock executor with a warning if the internals differ."""
    reason = lean_support()
    if reason:
        message = f'lean executor unavailable ({reason}); using rclpy SingleThreadedExecutor'
        if logger is not None:
            logger.warning(message)
        else:
            warnings.warn(message, RuntimeWarning, stacklevel=2)
        return SingleThreadedExecutor(context=context or get_default_context())
    return LeanExecutor(context, profile=profile, intra_process=intra_process)
