"""rosbag2 bags (MCAP storage, metadata.yaml) written and read with the rosbags library.

There are no rosbag2 wheels on PyPI, so bags are written here with rosbags,
which produces the standard layout ``<bag>/metadata.yaml`` +
``<bag>/<bag>_0.mcap`` that ``ros2 bag info/play`` read.  Messages are stored
as the CDR bytes received from DDS (subscriptions are raw), and every
connection carries its full message definition: the maglev_msgs ``.msg``
files are registered in the type store, so the MCAP schemas let any MCAP
tool decode the custom messages.  Bags written by ``ros2 bag record`` (MCAP or
sqlite3) are read by the same :func:`read_messages`.

A bag whose writer was killed (``kill -9`` of a run) has an MCAP file without
its summary and no metadata.yaml, which no reader opens; :func:`recover` (``maglev
bag recover``, and ``maglev report`` by itself) rebuilds it from the complete
records in the file, as ``ros2 bag reindex`` does for rosbag2's own bags.

Every topic carries the QoS profiles its publishers offer (``offered_qos_profiles``,
:func:`offered_qos`), so that ``ros2 bag play`` publishes with their reliability and
durability.

A run's recorder writes through :class:`BagWriterProcess`: the storage (rosbags' MCAP
writer, ~3-7 us a message on the benchmark machine) runs in a process of its own, as
rosbag2's recorder writes from a thread of its own, and the recording callback only hands
the message's CDR bytes over (a few hundred ns, in batches).  A Python thread would hold the
interpreter's lock for the write; a process runs on another core.  The writer closes the
bag when its input ends, so a run killed without its writer still leaves a closed bag; a
writer killed too leaves one for :func:`recover`.
"""

import glob
import os
import pickle
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer, WriterError
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from maglev_common.validation import ConfigError, require_module

MAGLEV_MSGS = 'maglev_msgs'


def maglev_message_definitions(share_dir=None):
    """``{'maglev_msgs/msg/<Name>': fields}`` parsed from the installed ``.msg`` files."""
    if share_dir is None:
        from ament_index_python.packages import get_package_share_directory
        share_dir = get_package_share_directory(MAGLEV_MSGS)
    types = {}
    for path in sorted(glob.glob(os.path.join(share_dir, 'msg', '*.msg'))):
        name = f'{MAGLEV_MSGS}/msg/{os.path.splitext(os.path.basename(path))[0]}'
        with open(path, encoding='utf-8') as stream:
            types.update(get_types_from_msg(stream.read(), name))
    return types


def typestore():
    """A ROS 2 Jazzy type store that also knows maglev_msgs."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(maglev_message_definitions())
    return store


def offered_qos(profile):
    """The rosbags ``Qos`` of an rclpy ``QoSProfile``, as ``offered_qos_profiles`` hold it: each policy by
    name, each duration in s and ns (an infinite one as rosbag2 writes it, 9223372036 s 854775807 ns)."""
    def time(duration):
        return QosTime(*divmod(duration.nanoseconds, 1_000_000_000))
    return Qos(history=QosHistory[profile.history.name], depth=profile.depth,
               reliability=QosReliability[profile.reliability.name], durability=QosDurability[profile.durability.name],
               deadline=time(profile.deadline), lifespan=time(profile.lifespan),
               liveliness=QosLiveliness[profile.liveliness.name],
               liveliness_lease_duration=time(profile.liveliness_lease_duration),
               avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


class BagWriter:
    """Append raw (CDR) messages to a new rosbag2 bag.

    Parameters
    ----------
    path : str
        Bag directory to create (must not exist).
    """

    def __init__(self, path):
        self.path = path
        self.store = typestore()
        self._writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._connections = {}
        self.count = 0

    def add_topic(self, topic, msgtype, qos=()):
        """Register ``topic`` of ``msgtype`` (e.g. ``maglev_msgs/msg/PlantTruth``) once.

        ``qos``: the profiles its publishers offer (rosbags ``Qos``, :func:`offered_qos`), written as the
        topic's ``offered_qos_profiles`` in metadata.yaml and the MCAP channel, from which ``ros2 bag
        play`` takes the publishers' reliability and durability.
        """
        if topic not in self._connections:
            self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=self.store,
                                                                   offered_qos_profiles=list(qos))

    @property
    def topics(self):
        """The topics registered so far."""
        return list(self._connections)

    def write(self, topic, timestamp_ns, data):
        """Write one serialized message received at ``timestamp_ns``."""
        self._writer.write(self._connections[topic], timestamp_ns, data)
        self.count += 1

    def close(self):
        """Close the storage and write metadata.yaml (idempotent)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None


#: The module the child of :class:`BagWriterProcess` runs (``python -m``).
WRITER_MODULE = 'maglev_bringup.analysis.bag'


def is_bag_writer(argv):
    """True for the command line of a :class:`BagWriterProcess`'s child."""
    return WRITER_MODULE in argv[1:3] and '-m' in argv[1:3]


class BagWriterProcess:
    """:class:`BagWriter`'s interface, the writing done by a child process (module docstring).

    Messages are handed over in batches of ``batch`` (and at :meth:`close`); a child that cannot keep up
    makes :meth:`write` wait (nothing is dropped), and one that failed makes :meth:`write` and
    :meth:`close` raise :class:`WriterError` with its error.  The child ignores SIGINT: on Ctrl-C the
    runner closes the bag, and the child writes what it was handed, then metadata.yaml.

    Parameters
    ----------
    path : str
        Bag directory to create (must not exist; its parent must exist).
    batch : int
        Messages handed over at a time.
    """

    def __init__(self, path, batch=64):
        if os.path.exists(path):
            raise WriterError(f'{path} exists already, not overwriting.')
        os.mkdir(path)    # what the child's writer will do: its OSError here, not later in the child
        os.rmdir(path)
        self.path = path
        self.count = 0
        self._batch = batch
        self._pending = []
        self._connections = {}
        # Its errors into a file, not a pipe: a child blocked on a full pipe nobody reads would block the run.
        self._errors = tempfile.TemporaryFile()
        self._child = subprocess.Popen([sys.executable, '-m', WRITER_MODULE, path], stdin=subprocess.PIPE,
                                       stderr=self._errors)

    def add_topic(self, topic, msgtype, qos=()):
        """Register ``topic`` of ``msgtype`` once (:meth:`BagWriter.add_topic`)."""
        if topic not in self._connections:
            self._connections[topic] = len(self._connections)
            self._pending.append((topic, msgtype, list(qos)))

    @property
    def topics(self):
        """The topics registered so far."""
        return list(self._connections)

    def write(self, topic, timestamp_ns, data):
        """Write one serialized message received at ``timestamp_ns`` (:meth:`BagWriter.write`)."""
        self._pending.append((self._connections[topic], timestamp_ns, bytes(data)))
        self.count += 1
        if len(self._pending) >= self._batch:
            self._send()

    def _send(self):
        batch, self._pending = self._pending, []
        try:
            pickle.dump(batch, self._child.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            self._child.stdin.flush()
        except (BrokenPipeError, ValueError):
            raise WriterError(f'the bag writer of {self.path} stopped: {self._failure()}') from None

    def _failure(self):
        self._child.wait()
        self._errors.seek(0)
        error = self._errors.read().decode(errors='replace').strip()
        return error.splitlines()[-1] if error else f'exit status {self._child.returncode}'

    def close(self):
        """Hand over what is left, end the child's input and wait for it to close the bag (idempotent)."""
        if self._child.stdin.closed:
            return
        try:
            if self._pending:
                self._send()
        finally:
            try:
                self._child.stdin.close()
            except BrokenPipeError:
                pass
        if self._child.wait() != 0:
            raise WriterError(f'the bag writer of {self.path} failed: {self._failure()}')
        self._errors.close()


def serve_writes(path, stream):
    """The child of :class:`BagWriterProcess`: write the batches read from ``stream`` to a new bag at
    ``path`` until the stream ends, then close the bag."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # the runner closes the bag on Ctrl-C: write until it does
    writer = BagWriter(path)
    topics = []
    try:
        while True:
            try:
                batch = pickle.load(stream)
            except (EOFError, pickle.UnpicklingError):
                return    # the input ended (a batch cut short: its runner was killed while handing it over)
            for item in batch:
                if isinstance(item[0], str):
                    writer.add_topic(*item)
                    topics.append(item[0])
                else:
                    writer.write(topics[item[0]], item[1], item[2])
    finally:
        writer.close()


def open_output_bag(field, path):
    """A :class:`BagWriter` on the ``path`` a node's parameter ``field`` names, or that field's
    :class:`ConfigError`: the path is required, must not exist yet (rosbags' ``WriterError``) and must be
    creatable (``OSError``)."""
    if not path:
        raise ConfigError(field, 'is required: the bag directory to create')
    try:
        return BagWriterProcess(path)
    except (WriterError, OSError) as error:
        raise ConfigError(field, str(error)) from None


def read_messages(path, topics=None, progress=None):
    """Yield ``(topic, msgtype, timestamp_ns, message)`` from a rosbag2 bag, in time order.

    Works for MCAP and sqlite3 bags, ours or ``ros2 bag record``'s.  ``progress``
    is called as ``progress(done, total)`` every 5000 messages and at the end.
    """
    store = typestore()
    with Reader(path) as reader:
        connections = [c for c in reader.connections if topics is None or c.topic in topics]
        total = sum(c.msgcount for c in connections)
        for done, (connection, timestamp, data) in enumerate(reader.messages(connections=connections), 1):
            if progress is not None and (done % 5000 == 0 or done == total):
                progress(done, total)
            yield connection.topic, connection.msgtype, timestamp, store.deserialize_cdr(data, connection.msgtype)


@dataclass
class Recovery:
    """What :func:`recover` kept of a damaged bag."""

    messages: int          # complete messages written to the rebuilt bag
    topics: int
    truncated: bool        # the file ended inside a record (what followed the last complete one is lost)
    damaged: str           # where the damaged original was moved

    def __str__(self):
        return (f'its writer did not close it (the run was killed); rebuilt from its {self.messages} complete '
                f'messages, the original kept in {self.damaged}')


def bag_of(path):
    """The bag of ``path``: a run directory's ``bag/``, or ``path`` itself (a bag directory)."""
    return os.path.join(path, 'bag') if os.path.isdir(os.path.join(path, 'bag')) else path


def readable_bag(path):
    """``(bag, recovery)``: the bag of ``path`` (:func:`bag_of`), first rebuilt by :func:`recover` if its
    writer was killed (``recovery``: the :class:`Recovery`, or None)."""
    bag = bag_of(path)
    return bag, (recover(bag) if needs_recovery(bag) else None)


def needs_recovery(path):
    """True for a bag directory holding an MCAP file but no metadata.yaml (its writer did not close it)."""
    return (os.path.isdir(path) and not os.path.exists(os.path.join(path, 'metadata.yaml'))
            and bool(glob.glob(os.path.join(path, '*.mcap'))))


def recover(path):
    """Rebuild the bag at ``path`` from the complete records of its MCAP file; returns a :class:`Recovery`.

    The damaged directory is kept beside it as ``<path>.damaged``; the rebuilt bag (metadata.yaml
    and a complete MCAP file) takes its place, with every complete message in its order.
    """
    McapError = require_module('mcap.exceptions', 'bag recover').McapError
    records = require_module('mcap.records', 'bag recover')
    Channel, Message, Schema = records.Channel, records.Message, records.Schema
    StreamReader = require_module('mcap.stream_reader', 'bag recover').StreamReader
    if not needs_recovery(path):
        raise ValueError(f'{path} is not a bag that needs recovery (no MCAP file, or metadata.yaml present)')
    damaged = os.path.normpath(path) + '.damaged'
    if os.path.exists(damaged):
        raise ValueError(f'{damaged} exists already: move it away first')
    os.rename(path, damaged)
    writer = BagWriter(path)
    schemas, channels, truncated = {}, {}, False
    try:
        for mcap_path in sorted(glob.glob(os.path.join(damaged, '*.mcap'))):
            with open(mcap_path, 'rb') as stream:
                try:
                    for record in StreamReader(stream).records:
                        if isinstance(record, Schema):
                            schemas[record.id] = record.name
                        elif isinstance(record, Channel):
                            channels[record.id] = (record.topic, schemas[record.schema_id],
                                                   parse_qos(record.metadata.get('offered_qos_profiles', '[]')))
                        elif isinstance(record, Message) and record.channel_id in channels:
                            topic, msgtype, qos = channels[record.channel_id]
                            writer.add_topic(topic, msgtype, qos)
                            writer.write(topic, record.log_time, record.data)
                except (McapError, EOFError, ValueError, KeyError):
                    truncated = True   # the writer died inside a record: the rest of the file is not whole
    finally:
        writer.close()
    return Recovery(messages=writer.count, topics=len(writer.topics), truncated=truncated, damaged=damaged)


if __name__ == '__main__':
    serve_writes(sys.argv[1], sys.stdin.buffer)
