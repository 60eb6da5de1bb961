"""Live view: the graph's topics served over the Foxglove WebSocket protocol while a run goes on.

``maglev run ... --live [--live-port 8765]`` hands the runner a :class:`LiveView` beside its
bag (:class:`Sinks`): every message the runner receives (lockstep and wall clock alike) goes
out unchanged, CDR as it came off DDS, on a channel of its topic whose schema is the type's
``ros2msg`` definition (the one the bag's MCAP channels carry), so Foxglove decodes the
maglev_msgs types without a ROS install.  Connect Foxglove to ``ws://localhost:8765`` and open
a layout from ``config/foxglove/``.

The server (foxglove-sdk; the protocol ``foxglove.sdk.v1``, formerly ``foxglove.websocket.v1``) runs on threads of its own: logging a
message only queues it.  Each viewer has a backlog of ``backlog`` messages; when a slow viewer's
backlog is full its oldest message is dropped, so the run never waits for a viewer and the bag
and the record lose nothing.
"""

import sys

from maglev_bringup.analysis.bag import typestore
from maglev_common.topics import COIL_COMMAND, DIAGNOSTICS, DOF_STATE, GAP_STATE, TRUTH, effort, qualified
from maglev_common.validation import ConfigError, integer, require_module

DEFAULT_PORT = 8765


class LiveView:
    """A Foxglove WebSocket server with one channel per topic; the bag's ``add_topic``/``write``/``close``.

    Parameters
    ----------
    port : int
        TCP port (0: any free port; :attr:`port` says which).
    host : str
        Address to bind (``127.0.0.1``: this machine only; ``0.0.0.0`` for a viewer elsewhere).
    backlog : int
        Messages queued per viewer before its oldest is dropped.
    """

    def __init__(self, port=DEFAULT_PORT, host='127.0.0.1', backlog=1024):
        self._foxglove = require_module('foxglove', '--live', 'foxglove-sdk')
        port = integer('--live-port', port, 0, 65535)
        self._store = typestore()
        self._channels = {}
        try:
            self.server = self._foxglove.start_server(name='maglev', host=host, port=port,
                                                      message_backlog_size=integer('live.backlog', backlog, 1, 10 ** 7))
        except RuntimeError as error:
            raise ConfigError('--live-port', f'cannot serve on {host}:{port}: {error}') from None
        self.port = self.server.port

    def add_topic(self, topic, msgtype, qos=()):
        """Advertise ``topic`` of ``msgtype`` (``pkg/msg/Type``) once; ``qos`` is the bag's, unused here."""
        if topic not in self._channels:
            definition, _ = self._store.generate_msgdef(msgtype, ros_version=2)
            schema = self._foxglove.Schema(name=msgtype, encoding='ros2msg', data=definition.encode())
            self._channels[topic] = self._foxglove.Channel(topic, schema=schema, message_encoding='cdr')

    def write(self, topic, timestamp_ns, data):
        """Queue one serialized message received at ``timestamp_ns`` for every subscribed viewer."""
        self._channels[topic].log(bytes(data), log_time=timestamp_ns)

    def close(self):
        """Stop the server (idempotent)."""
        if self.server is not None:
            for channel in self._channels.values():
                channel.close()
            self.server.stop()
            self.server = None


class Sinks:
    """Several message sinks (the bag, the live view) as one; ``None`` entries are left out."""

    def __init__(self, *sinks):
        self.sinks = [sink for sink in sinks if sink is not None]

    def add_topic(self, topic, msgtype, qos=()):
        for sink in self.sinks:
            sink.add_topic(topic, msgtype, qos)

    def write(self, topic, timestamp_ns, data):
        for sink in self.sinks:
            sink.write(topic, timestamp_ns, data)

    def close(self):
        for sink in self.sinks:
            sink.close()


def live_view(port):
    """A :class:`LiveView` on ``port`` (announced on stderr), or ``None`` for no live view."""
    if port is None:
        return None
    view = LiveView(port)
    print(f'maglev run: live view on ws://127.0.0.1:{view.port} (Foxglove WebSocket, foxglove.sdk.v1)',
          file=sys.stderr)
    return view


def message_sink(bag, live):
    """The sink a runner writes to: the bag, the live view, both (:class:`Sinks`) or ``None``."""
    if bag is not None and live is not None:
        return Sinks(bag, live)
    return bag if bag is not None else live


def foxglove_layout(plan, namespace):
    """The Foxglove layout of ``plan``'s rig (``foxglove.layouts``; ``.to_json()`` is the app's file): measured
    gaps (and, simulated, the true ones), the controlled coordinates with their references, the coil
    commands, and the stages' /diagnostics.

    Plot series index the graph's messages (``<ns>/gap_state.position[0]``: maglev_msgs DofState,
    DofEffort, CoilCommand, PlantTruth) against their header stamps.
    """
    layouts = require_module('foxglove.layouts', 'foxglove layouts', 'foxglove-sdk')

    def plot(title, unit, series):
        return layouts.PlotPanel(title=f'{title} [{unit}]', config=layouts.PlotConfig(paths=[
            layouts.PlotSeries(value=value, label=label, timestamp_method='headerStamp') for value, label in series]))

    def path(topic, field):   # a message field of a graph topic, as Foxglove's plots name it
        return f'{qualified(topic, namespace)}.{field}'

    gaps = [(path(GAP_STATE, f'position[{i}]'), f'{gap} measured') for i, gap in enumerate(plan.gaps)]
    gaps += [(path(TRUTH, f'sensor_gaps[{i}]'), f'{gap} true') for i, gap in enumerate(plan.gaps)]
    coordinates = [(path(DOF_STATE, f'position[{plan.dofs.index(c)}]') if c in plan.dofs else
                    path(GAP_STATE, f'position[{plan.gaps.index(c)}]'), f'{c} measured') for c in plan.controlled]
    coordinates += [(path(effort(c), 'reference'), f'{c} reference') for c in plan.controlled]
    volts = [(path(COIL_COMMAND, f'volts[{i}]'), f'coil {i + 1}') for i in range(len(plan.gaps))]
    plots = [plot('gaps', 'rad' if plan.gap_unit == 'mrad' else 'm', gaps),
             plot('controlled coordinates and references', 'm or rad', coordinates),
             plot('coil commands', 'V', volts)]
    diagnostics = layouts.DiagnosticsSummaryPanel(title='stages', config=layouts.DiagnosticsSummaryConfig(
        topic_to_render=DIAGNOSTICS, sort_by_level=True))
    return layouts.Layout(content=layouts.SplitContainer(direction='row', items=[
        layouts.SplitItem(proportion=2, content=layouts.SplitContainer(
            direction='column', items=[layouts.SplitItem(content=p) for p in plots])),
        layouts.SplitItem(proportion=1, content=diagnostics)]))
