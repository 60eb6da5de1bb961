"""The live view: the graph's topics over the Foxglove WebSocket protocol (foxglove.websocket.v1)."""

import json
import os
import socket
import struct
import threading
import time

import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from maglev_bringup.analysis.bag import typestore
from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.run.live_view import LiveView, foxglove_layout
from maglev_common.topics import NAMESPACE
from maglev_common.validation import ConfigError

SUBPROTOCOL = 'foxglove.sdk.v1'   # the Foxglove WebSocket protocol as foxglove-sdk >= 0.2x names it (was foxglove.websocket.v1)
MESSAGE_DATA = 0x01   # binary opcode: u32 subscription id, u64 log time (ns), payload
LAYOUT_SCENARIOS = {'costa_vehicle': 'costa_sensor_offset', 'mota_ball': 'mota_ball_redesign',
                    'rabelo_beam': 'rabelo_beam_small_step', 'dasilva_plate': 'dasilva_plate_decoupled'}


class Viewer:
    """A minimal Foxglove client: reads the advertised channels, subscribes to one topic, collects its
    messages (``read=False``: subscribes and never reads, a viewer that has stalled)."""

    def __init__(self, port, topic, read=True, timeout_s=30.0):
        self.topic, self.read, self.messages, self.channel = topic, read, [], None
        self._port, self._timeout = port, timeout_s
        self.error = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _connect(self):
        deadline = time.monotonic() + self._timeout
        while True:
            try:
                return connect(f'ws://127.0.0.1:{self._port}', subprotocols=[SUBPROTOCOL], open_timeout=2)
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.05)

    def _run(self):
        try:
            with self._connect() as ws:
                deadline = time.monotonic() + self._timeout
                while self.channel is None and time.monotonic() < deadline:
                    frame = ws.recv(timeout=self._timeout)
                    if isinstance(frame, str):
                        body = json.loads(frame)
                        if body.get('op') == 'advertise':
                            self.channel = next((c for c in body['channels'] if c['topic'] == self.topic), None)
                ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [{'id': 7, 'channelId': self.channel['id']}]}))
                if not self.read:
                    time.sleep(self._timeout)
                    return
                while time.monotonic() < deadline:
                    frame = ws.recv(timeout=self._timeout)
                    if isinstance(frame, bytes) and frame[0] == MESSAGE_DATA:
                        subscription, log_time = struct.unpack_from('<IQ', frame, 1)
                        self.messages.append((subscription, log_time, frame[13:]))
        except ConnectionClosed:
            pass   # the run ended and stopped its server
        except Exception as error:   # noqa: BLE001 -- reported by the test, with the connection closed
            self.error = error


def _free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def test_a_viewer_subscribes_and_decodes_a_maglev_message():
    store = typestore()
    view = LiveView(port=0)
    try:
        view.add_topic('/maglev/dof_state', 'maglev_msgs/msg/DofState')
        viewer = Viewer(view.port, '/maglev/dof_state', timeout_s=5.0)
        DofState = store.types['maglev_msgs/msg/DofState']
        Header, Time = store.types['std_msgs/msg/Header'], store.types['builtin_interfaces/msg/Time']
        msg = DofState(header=Header(stamp=Time(sec=1, nanosec=5), frame_id=''), sample=42, names=['heave'],
                       position=np.array([7.5e-3]), velocity=np.array([0.0]))
        data = store.serialize_cdr(msg, 'maglev_msgs/msg/DofState')
        deadline = time.monotonic() + 5.0
        while not viewer.messages and time.monotonic() < deadline and viewer.error is None:
            view.write('/maglev/dof_state', 123, data)
            time.sleep(0.02)
    finally:
        view.close()
    assert viewer.error is None and viewer.messages, viewer.error
    assert viewer.channel['encoding'] == 'cdr' and viewer.channel['schemaEncoding'] == 'ros2msg'
    assert 'MSG: builtin_interfaces/Time' in viewer.channel['schema']
    subscription, log_time, payload = viewer.messages[0]
    decoded = store.deserialize_cdr(payload, 'maglev_msgs/msg/DofState')
    assert (subscription, log_time, decoded.sample, decoded.names) == (7, 123, 42, ['heave'])
    assert decoded.position[0] == 7.5e-3


def test_a_port_in_use_is_refused_by_name():
    with socket.socket() as busy:
        busy.bind(('127.0.0.1', 0))
        busy.listen()
        with pytest.raises(ConfigError, match=r'^--live-port: cannot serve on 127.0.0.1:\d+'):
            LiveView(port=busy.getsockname()[1])


@pytest.mark.parametrize('rig', sorted(LAYOUT_SCENARIOS))
def test_the_shipped_layouts_are_the_rigs_and_name_real_fields(rig):
    plan = compile_scenario(os.path.join('config', 'scenarios', f'{LAYOUT_SCENARIOS[rig]}.yaml'))
    with open(os.path.join('config', 'foxglove', f'{rig}.json'), encoding='utf-8') as stream:
        shipped = json.load(stream)
    assert shipped == json.loads(foxglove_layout(plan, NAMESPACE).to_json()), \
        'regenerate: python scripts/foxglove_layouts.py'
    store = typestore()
    topic_types = {f'{NAMESPACE}/gap_state': 'DofState', f'{NAMESPACE}/dof_state': 'DofState',
                   f'{NAMESPACE}/truth': 'PlantTruth', f'{NAMESPACE}/coil_command': 'CoilCommand',
                   **{f'{NAMESPACE}/{dof}/effort': 'DofEffort' for dof in plan.controlled}}
    def panels(content):
        if content['type'] == 'split':
            return [p for item in content['items'] for p in panels(item['content'])]
        return [content]
    plotted = [p for p in panels(shipped['content']) if p['panelType'] == 'Plot']
    assert len(plotted) == 3 and {p['panelType'] for p in panels(shipped['content'])} == {'Plot', 'DiagnosticsSummary'}
    for panel in plotted:
        for path in panel['config']['paths']:
            topic, _, field = path['value'].partition('.')
            fields = dict(store.fielddefs[f'maglev_msgs/msg/{topic_types[topic]}'][1])
            assert field.split('[')[0] in fields, path['value']


@pytest.mark.graph
def test_a_live_run_serves_every_sample_and_a_stalled_viewer_costs_it_nothing(scenario_file, tmp_path):
    """4001 samples: more than a viewer's backlog (1024), so the viewer that never reads has its oldest
    frames dropped while the run, its record and its bag lose nothing; and seconds of loop for the
    viewers (threads of the run's own process, behind its loop for the interpreter) to subscribe on
    a busy machine."""
    from maglev_bringup.run.graph import run_graph
    plan = compile_scenario(scenario_file('costa_sensor_offset', duration_s=4.0, disturbances=None, metrics=None))
    port = _free_port()
    viewer = Viewer(port, f'{NAMESPACE}/dof_state', timeout_s=60.0)
    stalled = Viewer(port, f'{NAMESPACE}/gap_sensors/volts', read=False, timeout_s=60.0)
    result = run_graph(plan, str(tmp_path), composed=True, bag_path=str(tmp_path / 'bag'), live_port=port)
    assert result.completed, result.failure    # the record and the bag hold every sample
    assert stalled.error is None
    samples = {typestore().deserialize_cdr(payload, 'maglev_msgs/msg/DofState').sample
               for _, _, payload in viewer.messages}
    assert viewer.error is None and samples, viewer.error
    assert max(samples) == 4000    # a viewer subscribed gets them to the last sample
    assert len(samples) > 1000
