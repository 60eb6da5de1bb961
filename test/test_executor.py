"""The lean executor: pinned to the rclpy internals it uses, and still a full executor.

If rclpy changes, ``lean_support()`` reports it and ``make_executor`` falls back
to the stock executor; these tests then fail here first, naming the change.
"""

import threading
import time

import pytest
import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64

from maglev_common import executor as lean

pytestmark = pytest.mark.graph


def test_the_installed_rclpy_is_the_tested_one():
    assert lean.lean_support() == ''
    assert lean.rclpy_version().startswith(lean.TESTED_RCLPY)


def test_an_untested_rclpy_falls_back_to_the_stock_executor_with_a_warning(monkeypatch):
    monkeypatch.setattr(lean, 'rclpy_version', lambda: '99.0.0')
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        with pytest.warns(RuntimeWarning, match='lean executor unavailable .rclpy 99.0.0'):
            chosen = lean.make_executor(context)
        assert isinstance(chosen, SingleThreadedExecutor)
    finally:
        rclpy.shutdown(context=context)


@pytest.fixture
def spinning():
    """Two nodes on one LeanExecutor spinning in a thread, plus a client node on a stock executor."""
    context = rclpy.Context()
    rclpy.init(context=context)
    echo = rclpy.create_node('echo', context=context)
    client = rclpy.create_node('client', context=context)
    executor = lean.make_executor(context)
    assert isinstance(executor, lean.LeanExecutor)
    executor.add_node(echo)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    stock = SingleThreadedExecutor(context=context)
    stock.add_node(client)
    yield context, echo, client, stock, thread
    if context.ok():
        rclpy.shutdown(context=context)
    thread.join(timeout=5)


@pytest.fixture
def two_contexts():
    """Two initialised contexts: the executor's, and one standing for another process."""
    context, outside = rclpy.Context(), rclpy.Context()
    rclpy.init(context=context)
    rclpy.init(context=outside)
    yield context, outside
    for each in (context, outside):
        if each.ok():
            rclpy.shutdown(context=each)


def _spin_until(stock, condition, timeout=10.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not condition():
        stock.spin_once(timeout_sec=0.02)
    return condition()


def test_messages_timers_parameters_and_shutdown(spinning):
    context, echo, client, stock, thread = spinning
    # Messages: an echo through the lean loop.
    out = echo.create_publisher(Float64, 'pong', 10)
    echo.create_subscription(Float64, 'ping', lambda m: out.publish(Float64(data=2 * m.data)), 10)
    ticks = []
    echo.create_timer(0.05, lambda: ticks.append(time.monotonic()))
    echo.declare_parameter('gain', 1.0)
    received = []
    client.create_subscription(Float64, 'pong', lambda m: received.append(m.data), 10)
    ping = client.create_publisher(Float64, 'ping', 10)

    deadline = time.monotonic() + 10.0
    while not received and time.monotonic() < deadline:   # re-send until matched
        ping.publish(Float64(data=21.0))
        _spin_until(stock, lambda: bool(received), 0.2)
    assert received and received[0] == 42.0
    # Timers keep firing, when due, not only at the housekeeping period (50 ms).
    assert _spin_until(stock, lambda: len(ticks) >= 5, 5.0)
    periods = [b - a for a, b in zip(ticks, ticks[1:])]
    assert max(periods) < 0.05 + 0.05
    fast = []
    echo.create_timer(0.02, lambda: fast.append(1))
    time.sleep(1.0)
    assert len(fast) >= 35            # 50 at 20 ms; 20 if it were served every 50 ms only
    # Parameter services answer.
    service = client.create_client(SetParameters, '/echo/set_parameters')
    assert _spin_until(stock, service.service_is_ready)
    future = service.call_async(SetParameters.Request(parameters=[ParameterMsg(
        name='gain', value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=3.0))]))
    assert _spin_until(stock, future.done)
    assert future.result().results[0].successful and echo.get_parameter('gain').value == 3.0
    # Shutdown ends spin promptly.
    rclpy.shutdown(context=context)
    thread.join(timeout=2.0)
    assert not thread.is_alive()


def test_a_guard_condition_is_served(spinning):
    context, echo, client, stock, thread = spinning
    fired = threading.Event()
    guard = echo.create_guard_condition(fired.set)
    guard.trigger()
    assert fired.wait(timeout=2.0)


def test_in_process_delivery_hands_over_the_object_once_and_still_publishes_on_dds(two_contexts):
    """Composed mode: the subscriber in the same executor gets the publisher's object itself,
    exactly once (its DDS copy is not taken); a raw subscriber in the same executor (a recorder)
    gets the message's CDR bytes, as DDS would give them; a reader in another process (here:
    another context) still receives every message over DDS."""
    context, outside = two_contexts
    sender = rclpy.create_node('sender', context=context)
    receiver = rclpy.create_node('receiver', context=context)
    publisher = sender.create_publisher(Float64, 'x', 10)
    objects, raw, remote = [], [], []
    receiver.create_subscription(Float64, 'x', objects.append, 10)
    receiver.create_subscription(Float64, 'x', raw.append, 10, raw=True)
    other = rclpy.create_node('other', context=outside)
    other.create_subscription(Float64, 'x', remote.append, 10, raw=True)
    outside_executor = SingleThreadedExecutor(context=outside)
    outside_executor.add_node(other)
    executor = lean.LeanExecutor(context, intra_process=True)
    executor.add_node(sender)
    executor.add_node(receiver)
    sent = []

    def tick():
        if len(sent) < 5 and publisher.get_subscription_count() >= 3:
            sent.append(Float64(data=float(len(sent))))
            publisher.publish(sent[-1])
        outside_executor.spin_once(timeout_sec=0)
    sender.create_timer(0.02, tick)
    deadline = time.monotonic() + 5.0
    executor.spin(until=lambda: len(remote) >= 5 or time.monotonic() > deadline)
    settle = time.monotonic() + 0.3
    executor.spin(until=lambda: time.monotonic() > settle)   # any late duplicate would arrive now
    assert len(objects) == 5 and all(a is b for a, b in zip(objects, sent))
    assert raw == [serialize_message(m) for m in sent]
    assert remote == raw
    executor.shutdown()
    outside_executor.shutdown()


def test_a_reader_matched_in_another_process_while_the_loop_runs_gets_every_message_from_then_on(two_contexts):
    """A routed publisher reads its DDS match count at each housekeeping, not at every publication: a
    reader in another process (here: another context) that matches after the routes were made, while
    the publisher never asks for its count, still gets the messages, in order and none missing after
    the first."""
    context, outside = two_contexts
    sender, receiver, executor = _pair(context)
    publisher = sender.create_publisher(Float64, 'x', 10)
    receiver.create_subscription(Float64, 'x', lambda m: None, 10)
    _one_pass(executor)                                  # routed, with no DDS reader matched
    other = rclpy.create_node('other', context=outside)
    remote = []
    other.create_subscription(Float64, 'x', lambda m: remote.append(m.data), 100)
    outside_executor = SingleThreadedExecutor(context=outside)
    outside_executor.add_node(other)
    sent = []

    def tick():
        sent.append(float(len(sent)))
        publisher.publish(Float64(data=sent[-1]))
        outside_executor.spin_once(timeout_sec=0)
    sender.create_timer(0.005, tick)
    deadline = time.monotonic() + 10.0
    executor.spin(until=lambda: len(remote) >= 20 or time.monotonic() > deadline)
    assert len(remote) >= 20, f'the reader matched outside got {len(remote)} of {len(sent)} messages'
    first = sent.index(remote[0])
    assert remote == sent[first:first + len(remote)]
    executor.shutdown()
    outside_executor.shutdown()


def test_the_stock_executor_is_polled_when_a_request_comes_and_otherwise_only_every_events_period():
    """With nothing but services and the QoS event handlers left to the stock executor, it is polled
    every ``events_period_s`` (here 0.5 s: three polls in 1.2 s, not the 24 of a 50 ms period), and a
    QoS event (a subscription asking for a reliable topic offered best effort) is heard at one of them;
    a parameter request is answered in the turn it arrives (well before the next such poll)."""
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('events', context=context)
        node.declare_parameter('gain', 1.0)
        heard = []
        node.create_publisher(Float64, 'y', QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        node.create_subscription(Float64, 'y', lambda m: None,
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE),
                                 event_callbacks=SubscriptionEventCallbacks(incompatible_qos=heard.append))
        executor = lean.LeanExecutor(context, events_period_s=0.5)
        executor.add_node(node)
        polls = []
        poll = executor._housekeeping

        def counted():
            polls.append(time.monotonic())
            poll()
        executor._housekeeping = counted
        start = time.monotonic()
        executor.spin(until=lambda: time.monotonic() > start + 1.2)
        assert heard and heard[0].total_count >= 1
        assert 2 <= len(polls) <= 4, polls
        client_node = rclpy.create_node('asker', context=context)
        service = client_node.create_client(SetParameters, '/events/set_parameters')
        stock = SingleThreadedExecutor(context=context)
        stock.add_node(client_node)
        thread = threading.Thread(target=executor.spin, daemon=True)
        executor._events_period = 5.0           # the next periodic poll: 5 s after this spin's first
        thread.start()
        assert _spin_until(stock, service.service_is_ready)
        time.sleep(0.3)
        asked = time.monotonic()
        future = service.call_async(SetParameters.Request(parameters=[ParameterMsg(
            name='gain', value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=3.0))]))
        assert _spin_until(stock, future.done)
        assert time.monotonic() - asked < 2.5 and node.get_parameter('gain').value == 3.0
        rclpy.shutdown(context=context)
        thread.join(timeout=5)
    finally:
        if context.ok():
            rclpy.shutdown(context=context)


def test_a_removed_node_gets_nothing_more_and_its_readers_go_back_to_dds():
    """``remove_node`` (the composed graph's end): what was queued for the removed node's callbacks
    is dropped, what it published is still delivered, and a reader it fed in-process is back on DDS."""
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        sender, receiver, executor = _pair(context)
        to_receiver = sender.create_publisher(Float64, 'x', 10)
        to_sender = receiver.create_publisher(Float64, 'y', 10)
        got_receiver, got_sender = [], []
        receiver.create_subscription(Float64, 'x', got_receiver.append, 10)
        sender.create_subscription(Float64, 'y', got_sender.append, 10)
        _one_pass(executor)                          # routes both topics in-process
        assert not list(receiver.subscriptions) and not list(sender.subscriptions)
        to_receiver.publish(Float64(data=1.0))       # queued for the receiver, which stays
        to_sender.publish(Float64(data=2.0))         # queued for the sender, which is removed
        executor.remove_node(sender)
        _one_pass(executor)
        assert [m.data for m in got_receiver] == [1.0] and got_sender == []
        assert len(list(receiver.subscriptions)) == 1   # its publisher's node is gone: back on DDS
        executor.shutdown()
    finally:
        rclpy.shutdown(context=context)


def test_an_endless_in_process_chain_still_serves_timers_and_ends_cleanly_on_shutdown():
    """Two nodes ping-ponging in-process never leave the queue empty; timers still fire and a
    shutdown from another thread (as rclpy's SIGTERM handler does) ends spin() without raising."""
    context = rclpy.Context()
    rclpy.init(context=context)
    ping, pong, to_pong, to_ping = _ping_pong(context)
    hops = []
    ping.create_subscription(Float64, 'pong', lambda m: (hops.append(1), to_pong.publish(m)), 10)
    pong.create_subscription(Float64, 'ping', lambda m: to_ping.publish(m), 10)
    ticks = []
    ping.create_timer(0.02, lambda: ticks.append(1) or (len(ticks) == 1 and to_pong.publish(Float64())))
    executor = lean.LeanExecutor(context, intra_process=True)
    executor.add_node(ping)
    executor.add_node(pong)
    threading.Timer(0.6, lambda: rclpy.shutdown(context=context)).start()
    executor.spin()   # returns, does not raise
    assert len(hops) > 1000 and len(ticks) >= 10
    executor.shutdown()


def _ping_pong(context):
    """Nodes ``ping`` and ``pong`` with their publishers to each other (topics ``ping`` and ``pong``)."""
    ping = rclpy.create_node('ping', context=context)
    pong = rclpy.create_node('pong', context=context)
    return ping, pong, ping.create_publisher(Float64, 'ping', 10), pong.create_publisher(Float64, 'pong', 10)


def _pair(context):
    sender = rclpy.create_node('sender', context=context)
    receiver = rclpy.create_node('receiver', context=context)
    executor = lean.LeanExecutor(context, intra_process=True)
    executor.add_node(sender)
    executor.add_node(receiver)
    return sender, receiver, executor


def test_an_in_process_subscription_has_no_dds_reader_until_its_publisher_goes(two_contexts):
    """The subscription served in-process loses its DDS reader (it would be handed every DDS copy);
    the publisher still counts it, and what it publishes between two spins is delivered at the next;
    once the in-process publisher is destroyed the subscription is back on DDS and hears another
    process (here: another context)."""
    context, outside = two_contexts
    sender, receiver, executor = _pair(context)
    publisher = sender.create_publisher(Float64, 'x', 10)
    got = []
    receiver.create_subscription(Float64, 'x', got.append, 10)
    other = rclpy.create_node('other', context=outside)
    remote = other.create_publisher(Float64, 'x', 10)

    def dds_readers():
        return other.count_subscribers('/x')
    assert _wait(lambda: dds_readers() == 1)
    counts = []
    _one_pass(executor, lambda: counts.append(publisher.get_subscription_count()))  # routes, takes it over
    assert counts and set(counts) == {1}         # while spinning, the publisher counts its in-process reader
    assert _wait(lambda: dds_readers() == 0) and not list(receiver.subscriptions)
    assert remote.get_subscription_count() == 0
    between = Float64(data=3.0)
    publisher.publish(between)                   # between two spins: queued for the next
    _one_pass(executor)
    assert len(got) == 1 and got[0] is between
    got.clear()
    sender.destroy_publisher(publisher)
    _one_pass(executor)
    assert len(list(receiver.subscriptions)) == 1 and _wait(lambda: dds_readers() == 1)
    deadline = time.monotonic() + 5.0
    executor.spin(until=lambda: bool(got) or (remote.publish(Float64(data=7.0)) or time.monotonic() > deadline))
    assert got and got[0].data == 7.0
    executor.shutdown()


def test_a_message_published_from_another_thread_is_delivered_in_the_loop():
    """A node's own thread (the serial driver's reader) publishes: the subscriber in the same
    executor gets the object itself, in the loop's thread, woken by the executor's guard condition."""
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        sender, receiver, executor = _pair(context)
        publisher = sender.create_publisher(Float64, 'x', 10)
        got, threads = [], set()
        receiver.create_subscription(Float64, 'x', lambda m: (got.append(m), threads.add(threading.get_ident())), 10)
        sent = [Float64(data=float(i)) for i in range(5)]

        def produce():
            time.sleep(0.3)
            for msg in sent:
                publisher.publish(msg)
                time.sleep(0.01)
        producer = threading.Thread(target=produce)
        producer.start()
        deadline = time.monotonic() + 5.0
        executor.spin(until=lambda: len(got) == 5 or time.monotonic() > deadline)
        producer.join()
        assert len(got) == 5 and all(a is b for a, b in zip(got, sent))
        assert threads == {threading.get_ident()}
        executor.shutdown()
    finally:
        rclpy.shutdown(context=context)


def _one_pass(executor, during=lambda: None):
    """Spin until the first housekeeping (the wait set and the routes are built), calling ``during`` then."""
    calls = []
    executor.spin(until=lambda: calls.append(1) or (len(calls) > 1 and (during() or True)))


def _wait(condition, timeout=5.0):
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.02)
    return condition()


def test_a_background_reader_gets_every_message_in_order_once_the_loop_is_idle():
    """A reader in a BackgroundCallbackGroup (a recorder's) is served after the in-process chain its
    messages start has run to the end (the sample's answer is never held up by its record), in order;
    ``flush`` delivers what is still queued for it."""
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        sender, receiver, executor = _pair(context)
        recorder = rclpy.create_node('recorder', context=context)
        executor.add_node(recorder)
        publisher = sender.create_publisher(Float64, 'x', 10)
        answer = receiver.create_publisher(Float64, 'y', 10)
        events = []
        receiver.create_subscription(Float64, 'x', lambda m: (events.append(('stage', m.data)), answer.publish(m)), 10)
        sender.create_subscription(Float64, 'y', lambda m: events.append(('answer', m.data)), 10)
        group = lean.BackgroundCallbackGroup()
        for topic in ('x', 'y'):
            recorder.create_subscription(Float64, topic, lambda m, topic=topic: events.append((f'record {topic}', m.data)),
                                         10, callback_group=group)
        _one_pass(executor)
        for value in (1.0, 2.0, 3.0):
            publisher.publish(Float64(data=value))
        deadline = time.monotonic() + 5.0
        executor.spin(until=lambda: len(events) == 12 or time.monotonic() > deadline)
        kinds = [kind for kind, _ in events]
        assert kinds[:6] == ['stage'] * 3 + ['answer'] * 3            # the chain first, whole
        assert sorted(kinds[6:]) == ['record x'] * 3 + ['record y'] * 3  # then every record
        for topic in ('x', 'y'):
            assert [v for kind, v in events if kind == f'record {topic}'] == [1.0, 2.0, 3.0]
        events.clear()
        publisher.publish(Float64(data=4.0))       # between spins: queued, then flushed whole
        assert executor.flush() == 0
        assert sorted(events) == [('answer', 4.0), ('record x', 4.0), ('record y', 4.0), ('stage', 4.0)]
        events.clear()
        publisher.publish(Float64(data=5.0))       # a budget of 3: the chain first, then one record
        assert executor.flush(budget=3) == 1
        assert events[:2] == [('stage', 5.0), ('answer', 5.0)] and len(events) == 3
        assert executor.flush() == 0 and len(events) == 4
        executor.shutdown()
    finally:
        rclpy.shutdown(context=context)


def test_a_loop_that_is_never_idle_still_serves_its_background_reader(monkeypatch):
    """Past the background limit the background reader is served with the rest: an endless
    in-process chain does not starve its recorder nor grow its queue without bound."""
    monkeypatch.setattr(lean, '_BACKGROUND_LIMIT', 50)
    context = rclpy.Context()
    rclpy.init(context=context)
    ping, pong, to_pong, to_ping = _ping_pong(context)
    ping.create_subscription(Float64, 'pong', lambda m: to_pong.publish(Float64(data=m.data + 1.0)), 10)
    pong.create_subscription(Float64, 'ping', lambda m: to_ping.publish(m), 10)
    recorded = []
    pong.create_subscription(Float64, 'pong', lambda m: recorded.append(m.data), 10,
                             callback_group=lean.BackgroundCallbackGroup())
    ping.create_timer(0.02, lambda: not recorded and to_pong.publish(Float64()))
    executor = lean.LeanExecutor(context, intra_process=True)
    executor.add_node(ping)
    executor.add_node(pong)
    waits = []
    executor.spin(until=lambda: waits.append(1) or len(recorded) > 500)
    assert recorded[:500] == [float(i) for i in range(500)]
    assert len(executor._background) <= lean._BACKGROUND_LIMIT + lean._DRAIN_BUDGET
    executor.shutdown()
    rclpy.shutdown(context=context)


def test_the_nodes_spin_with_their_start_up_heap_frozen():
    """``spin_nodes`` freezes what start-up made (the collector's full passes skip it) and gives it back."""
    import gc
    from maglev_common.node import spin_nodes
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('frozen', context=context)
    seen = []
    node.create_timer(0.01, lambda: seen.append(gc.get_freeze_count()) or rclpy.shutdown(context=context))
    spin_nodes([node], context=context)
    assert seen and seen[0] > 1000 and gc.get_freeze_count() == 0
    node.destroy_node()


def test_a_node_that_was_not_scheduled_says_so_once_it_runs_again():
    """A turn of the loop longer than STALL_S (a SIGSTOP, a starved process, a callback that long) is
    reported on each node's /diagnostics at WARN, without hiding an ERROR already there."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from maglev_common.node import StageDiagnostics, spin_nodes
    context = rclpy.Context()
    rclpy.init(context=context)
    quiet, failed = rclpy.create_node('quiet', context=context), rclpy.create_node('failed', context=context)
    quiet.diagnostics, failed.diagnostics = StageDiagnostics(quiet), StageDiagnostics(failed)
    failed.diagnostics.set(DiagnosticStatus.ERROR, 'safe state: sensor fault')
    ticks = []

    def tick():
        ticks.append(time.monotonic())
        if len(ticks) == 3:
            time.sleep(2 * lean.STALL_S)       # as if the process had been stopped
        elif len(ticks) == 6:
            rclpy.shutdown(context=context)
    quiet.create_timer(0.01, tick)
    spin_nodes([quiet, failed], context=context)
    assert quiet.diagnostics.level == DiagnosticStatus.WARN
    stalled_ms = quiet.diagnostics.values['last_stall_ms']
    assert stalled_ms >= 2000 * lean.STALL_S
    assert quiet.diagnostics.message == f'not scheduled for {stalled_ms} ms (its process stopped or starved)'
    assert failed.diagnostics.level == DiagnosticStatus.ERROR
    assert failed.diagnostics.message == 'safe state: sensor fault'
    assert failed.diagnostics.values['last_stall_ms'] == quiet.diagnostics.values['last_stall_ms']
    for node in (quiet, failed):
        node.destroy_node()
