"""``maglev export``: a run's bag as one table per topic, for MATLAB (.mat), CSV or Parquet.

Every message of a topic is a row, decoded by :func:`~maglev_bringup.analysis.bag.read_messages`.
Columns, in the message's field order after the two times:

* ``time_s``: the message's header stamp in seconds (``/clock``: its clock; a
  message with neither: the bag's time), and ``bag_time_ns``, the time the
  recorder received it (integer ns);
* every other field flattened: a nested message's fields as ``<field>_<sub>``,
  a numeric, boolean or string array as one column per element, named after
  the element where the message names its elements (``position_heave_m``,
  ``volts_gap_1_V``: ``names``, ``dof_names``, ``channel_ids``, which are then
  no column) and by a 1-based index otherwise (``magnet_gaps_1_m``);
* the SI unit at the end of the name, for the fields of the maglev messages
  (:class:`Units`: it depends on the rig, so the run's scenario is read): ``m``,
  ``rad``, ``m_per_s``, ``rad_per_s``, ``m_per_s2``, ``rad_per_s2``, ``N``, ``N_m``,
  ``V``, ``A``, ``kg``; no suffix for counts, flags and text.

A topic's element names and array lengths must stay the same over the topic (they
do in every maglev graph).  A topic whose messages hold arrays of messages
(``/diagnostics``: the nodes' status key/values) is not a table and is left out,
named in what :func:`export_run` returns.  Tables are named after their topics as
MATLAB identifiers (``/maglev/gap_sensors/volts`` -> ``maglev_gap_sensors_volts``):
the struct of a ``.mat`` file (``scipy.io.savemat``, columns as column vectors, text
as cell arrays, plus ``topic_names``: identifier -> topic), the file of a CSV or
Parquet directory (``<name>.csv``, ``<name>.parquet``; CSV floats are written to the
last digit, and read back exactly by ``pandas.read_csv``).  Flags are booleans, which
a ``.mat`` file holds as uint8.
"""

import dataclasses
import os
import re
import sys

import numpy as np

from maglev_bringup.compile.scenario import compile_scenario
from maglev_common.timebase import stamp_seconds
from maglev_common.validation import ConfigError, require_module

from .bag import read_messages, readable_bag

FORMATS = ('mat', 'csv', 'parquet')
#: MATLAB's namelengthmax: the longest struct and field name.
MAX_NAME = 63
HEADER = 'std_msgs/msg/Header'
TIME = 'builtin_interfaces/msg/Time'
TRUTH, STATE, EFFORT = 'maglev_msgs/msg/PlantTruth', 'maglev_msgs/msg/DofState', 'maglev_msgs/msg/DofEffort'
SENSORS, COMMAND = 'maglev_msgs/msg/SensorSample', 'maglev_msgs/msg/CoilCommand'

#: The string array naming the elements of an array field, per (message type, field).
ELEMENT_NAMES = {(TRUTH, 'dof_position'): 'dof_names', (TRUTH, 'dof_velocity'): 'dof_names',
                 (STATE, 'position'): 'names', (STATE, 'velocity'): 'names', (SENSORS, 'volts'): 'channel_ids'}

#: What each field of the maglev messages is (:meth:`Units.unit`): a coordinate (the unit of the
#: element's coordinate, or the message's ``dof``), its rate, a gap or its acceleration, a force
#: (a torque where the gaps are angles), an effort, or a fixed unit.
QUANTITIES = {
    TRUTH: {'dof_position': 'coordinate', 'dof_velocity': 'coordinate rate', 'magnet_gaps': 'gap',
            'sensor_gaps': 'gap', 'sensor_accelerations': 'gap acceleration', 'coil_volts': 'V',
            'magnet_forces': 'force', 'coil_currents': 'A', 'added_mass': 'kg'},
    STATE: {'position': 'coordinate', 'velocity': 'coordinate rate'},
    EFFORT: {'effort': 'effort', 'reference': 'coordinate', 'error': 'coordinate'},
    SENSORS: {'volts': 'V'},
    COMMAND: {'volts': 'V'},
}


class Units:
    """SI units of the maglev messages' fields in one run (they depend on its rig and controller set).

    Parameters
    ----------
    plan : GraphPlan
        The run's compiled scenario: its gaps (lengths, or the beam's angle) and its allocation
        (``direct``: the efforts are coil or driver voltages).
    """

    def __init__(self, plan):
        self.gaps = set(plan.gaps)
        self.gap = 'rad' if plan.gap_unit == 'mrad' else 'm'
        self.direct_efforts = plan.allocation().parameters['method'] == 'direct'

    def coordinate(self, name):
        """``m`` or ``rad``: heave and the gaps (but the beam's, an angle) are lengths, the others angles."""
        if name == 'heave':
            return 'm'
        return self.gap if name in self.gaps else 'rad'

    def unit(self, msgtype, field, element, message):
        """The unit suffix of ``field`` of a ``msgtype`` message (element ``element`` of an array, or None);
        ``''`` for a field without one."""
        quantity = QUANTITIES.get(msgtype, {}).get(field, '')
        if quantity in ('coordinate', 'coordinate rate'):
            base = self.coordinate(element if element is not None else message.dof)
            return base + ('_per_s' if quantity == 'coordinate rate' else '')
        if quantity == 'gap':
            return self.gap
        if quantity == 'gap acceleration':
            return self.gap + '_per_s2'
        if quantity == 'force':
            return 'N' if self.gap == 'm' else 'N_m'
        if quantity == 'effort':
            return 'V' if self.direct_efforts else ('N' if self.coordinate(message.dof) == 'm' else 'N_m')
        return quantity


@dataclasses.dataclass
class Table:
    """One topic's messages as columns."""

    topic: str
    msgtype: str
    name: str              # MATLAB identifier, and the file name of CSV and Parquet
    columns: dict          # column name -> numpy array, one value per message


def table_name(topic):
    """The MATLAB identifier of ``topic``: ``/maglev/heave/effort`` -> ``maglev_heave_effort``."""
    name = re.sub(r'[^A-Za-z0-9]+', '_', topic).strip('_')
    name = name if re.match(r'[A-Za-z]', name) else f't_{name}'
    if len(name) > MAX_NAME:
        raise ConfigError('topic', f'{topic!r} makes the identifier {name!r}, longer than {MAX_NAME} characters')
    return name


def _fields(message):
    return [f.name for f in dataclasses.fields(message) if not f.name.startswith('__')]


def _row(message, units, timestamp_ns):
    """``(time_s, [(column, value)])`` of one message, or None if it holds an array of messages."""
    msgtype = message.__msgtype__
    fields = _fields(message)
    time_field = next((f for f in fields if getattr(getattr(message, f), '__msgtype__', None) in (HEADER, TIME)),
                      None)
    if time_field is None:
        time_s = timestamp_ns * 1e-9
    else:
        stamp = getattr(message, time_field)
        stamp = stamp.stamp if stamp.__msgtype__ == HEADER else stamp
        time_s = stamp_seconds(stamp.sec, stamp.nanosec)
    named = {ELEMENT_NAMES[(msgtype, f)] for f in fields if (msgtype, f) in ELEMENT_NAMES}
    columns = []
    for field in fields:
        value = getattr(message, field)
        if field == time_field:
            if value.__msgtype__ == HEADER:
                columns.append(('frame_id', value.frame_id))
        elif field not in named:
            flat = _flatten(field, value, message, units)
            if flat is None:
                return None
            columns += flat
    return time_s, columns


def _flatten(field, value, message, units):
    """``[(column, value)]`` of ``field`` of ``message``; None for an array of messages."""
    msgtype = message.__msgtype__
    if dataclasses.is_dataclass(value):
        columns = []
        for sub in _fields(value):
            flat = _flatten(sub, getattr(value, sub), value, units)
            if flat is None:
                return None
            columns += [(f'{field}_{name}', v) for name, v in flat]
        return columns
    if isinstance(value, (list, np.ndarray)):
        if isinstance(value, list) and any(dataclasses.is_dataclass(v) for v in value):
            return None
        names_field = ELEMENT_NAMES.get((msgtype, field))
        elements = getattr(message, names_field) if names_field else [str(i + 1) for i in range(len(value))]
        if len(elements) != len(value):
            raise ConfigError(f'{msgtype}.{field}', f'has {len(value)} elements, {names_field} names {len(elements)}')
        return [(_column(f'{field}_{element}', units.unit(msgtype, field, element, message)), v)
                for element, v in zip(elements, value)]
    return [(_column(field, units.unit(msgtype, field, None, message)), value)]


def _column(name, unit):
    return f'{name}_{unit}' if unit else name


def topic_tables(bag, units):
    """``(tables, left_out)``: a :class:`Table` per topic of ``bag`` (in the bag's order of first messages), and
    ``{topic: msgtype}`` of the topics whose messages hold arrays of messages."""
    rows, types, left_out = {}, {}, {}
    for topic, msgtype, timestamp, message in read_messages(bag):
        if topic in left_out:
            continue
        row = _row(message, units, timestamp)
        if row is None:
            left_out[topic] = msgtype
            rows.pop(topic, None)
            continue
        time_s, columns = row
        names = ['time_s', 'bag_time_ns'] + [c for c, _ in columns]
        if topic not in rows:
            rows[topic] = (names, [])
            types[topic] = msgtype
        elif rows[topic][0] != names:
            raise ConfigError(topic, f'message {len(rows[topic][1])} has the columns {names[2:]}, the first had '
                                     f'{rows[topic][0][2:]}: the topic is not one table')
        rows[topic][1].append([time_s, timestamp] + [v for _, v in columns])
    tables, seen = [], {}
    for topic, (names, values) in rows.items():
        name = table_name(topic)
        if name in seen:
            raise ConfigError(topic, f'makes the same identifier {name!r} as {seen[name]!r}')
        seen[name] = topic
        columns = {}
        for i, column in enumerate(names):
            data = [row[i] for row in values]
            columns[column] = np.array(data, dtype=object if isinstance(data[0], str) else None)
        tables.append(Table(topic, types[topic], name, columns))
    return tables, left_out


def write_mat(tables, path):
    """One struct per topic into the MATLAB file ``path``, and ``topic_names`` (identifier -> topic)."""
    from scipy.io import savemat
    data = {t.name: t.columns for t in tables}
    if 'topic_names' in data:
        raise ConfigError('topic', "a topic makes the identifier 'topic_names', which the file keeps for the "
                                   'topic names')
    data['topic_names'] = {t.name: t.topic for t in tables}
    for table in tables:
        long = [c for c in table.columns if len(c) > MAX_NAME]
        if long:
            raise ConfigError(table.topic, f'the column {long[0]!r} is longer than the {MAX_NAME} characters of a '
                                           'MATLAB field name (export it as csv or parquet)')
    savemat(path, data, long_field_names=True, oned_as='column', do_compression=True)


def write_frames(tables, directory, extension):
    """One ``<name>.<extension>`` (csv or parquet) per topic into ``directory``."""
    pd = require_module('pandas', 'export.format')
    if extension == 'parquet':
        require_module('pyarrow', 'export.format')
    os.makedirs(directory, exist_ok=True)
    for table in tables:
        frame = pd.DataFrame(table.columns)
        path = os.path.join(directory, f'{table.name}.{extension}')
        if extension == 'csv':
            frame.to_csv(path, index=False)
        else:
            frame.to_parquet(path, index=False)


def export_run(run, fmt, out, scenario=None):
    """Export the bag of ``run`` (a run directory, or a bag with ``scenario``) as ``fmt`` into ``out`` (the
    .mat file, or the CSV or Parquet directory); returns ``(tables, left_out)`` as :func:`topic_tables`.

    ``scenario``: the run's scenario (default ``<run>/scenario.yaml``), which gives the units.
    """
    if fmt not in FORMATS:
        raise ConfigError('--format', f'{fmt!r} is not one of {", ".join(FORMATS)}')
    scenario = scenario or os.path.join(run, 'scenario.yaml')
    if not os.path.exists(scenario):
        raise ConfigError('--scenario', f'{scenario} does not exist: the scenario of the run gives the units '
                                        '(pass --scenario)')
    units = Units(compile_scenario(scenario))
    bag, recovery = readable_bag(run)
    if not os.path.exists(os.path.join(bag, 'metadata.yaml')):
        raise ConfigError('run', f'{run} has no bag (bag/metadata.yaml): a --no-ros or --no-bag run records none')
    if recovery:
        print(f'  {bag}: {recovery}', file=sys.stderr)
    tables, left_out = topic_tables(bag, units)
    if fmt == 'mat':
        write_mat(tables, out)
    else:
        write_frames(tables, out, fmt)
    return tables, left_out


def command_export(args):
    """``maglev export``."""
    try:
        tables, left_out = export_run(args.run, args.format, args.out, args.scenario)
    except ConfigError as error:
        print(f'maglev export: {error}', file=sys.stderr)
        return 2
    for table in tables:
        rows = len(table.columns['time_s'])
        print(f'  {table.topic} -> {table.name}: {rows} rows, {len(table.columns)} columns')
    for topic, msgtype in left_out.items():
        print(f'  {topic} ({msgtype}) left out: its messages hold arrays of messages, not a table')
    print(f'wrote {args.out}')
    return 0
