"""What a compiled scenario is made of: nodes with roles, and what a rig kind contributes.

These are plain data types, shared by the scenario compiler
(:mod:`~maglev_bringup.compile.scenario`), the rig kinds (:mod:`~maglev_bringup.compile.rigs`),
the no-ROS loop, the graph runner, the container and the HIL runner.  A node's
role says what it is in the loop, so that no runner matches node names or
labels: the HIL runner replaces the :attr:`Role.PLANT` and :attr:`Role.SENSOR`
nodes by the DAQ driver, the graph runner sets the plant's lockstep values.
"""

import enum
from dataclasses import dataclass, field
from typing import Callable


class Role(enum.Enum):
    """What a node is in the loop, in data-flow order."""

    PLANT = 'plant'
    SENSOR = 'sensor'
    MEASUREMENT = 'measurement'
    CONTROLLER = 'controller'
    ALLOCATION = 'allocation'
    DRIVER = 'driver'             # a DAQ driver standing in for the plant and the sensor models
    RECORDER = 'recorder'         # a run's recorder loaded beside the nodes (not a stage of the loop)


#: The roles a DAQ driver stands in for on a real rig (or through the emulated device).
SIMULATED_ROLES = (Role.PLANT, Role.SENSOR)


@dataclass(kw_only=True)
class NodeLaunch:
    """One node of the graph: what it is, how it is started and its parameter values.

    ``plugin`` (``package.module:Class``) is the node class the container builds; a
    node with an installed executable (``package`` and ``executable``) runs as
    ``ros2 run <package> <executable>`` in a process of its own, one without runs in
    a container of its own (a rig kind from outside the installed packages).
    """

    name: str                 # node name (parameter files are keyed by it)
    role: Role
    plugin: str               # 'package.module:Class'
    parameters: dict
    topic: str                # its output topic, relative to the graph's namespace
    stage: str                # what it is, in words, for messages ('gap sensors')
    package: str = None
    executable: str = None
    dof: str = None           # the coordinate a controller node controls


@dataclass
class GraphPlan:
    """A compiled scenario: nodes in data-flow order plus what to measure."""

    scenario: str
    rig: str
    controller: str
    duration_s: float
    control_rate_hz: float
    nodes: list
    kind: str                                       # the rig kind's name (:mod:`maglev_bringup.compile.rigs`)
    actuation: str = 'next_tick'                    # when a command takes effect (maglev_common.actuation)
    metrics: dict = field(default_factory=dict)
    dofs: list = field(default_factory=list)        # measured coordinates (dof_state)
    controlled: list = field(default_factory=list)  # those with a controller (rigid set: no torsion)
    gaps: list = field(default_factory=list)        # measured gaps (gap_state)
    sensor_geometry: list = field(default_factory=list)   # S: gaps = S q
    gap_range: tuple = (0.0, 1.0)                   # m, the sensors' range (stability check)
    gap_stops: tuple = (0.0, 1.0)                   # m (the beam: rad), a magnet gap's mechanical stops
    gap_unit: str = 'mm'                            # display unit of the gaps (the beam's: mrad)

    def node(self, name):
        """The :class:`NodeLaunch` called ``name``."""
        return next(n for n in self.nodes if n.name == name)

    def role(self, role):
        """The nodes of ``role``, in data-flow order."""
        return [n for n in self.nodes if n.role is role]

    def plant(self):
        """The plant's :class:`NodeLaunch`."""
        return self.role(Role.PLANT)[0]

    def allocation(self):
        """The allocation's :class:`NodeLaunch`."""
        return self.role(Role.ALLOCATION)[0]

    def controller_nodes(self):
        """The controller nodes, in the order of ``controlled``."""
        return self.role(Role.CONTROLLER)

    @property
    def sensor_topics(self):
        """SensorSample topics of the sensor models (relative), in the order the measurement takes them."""
        return [n.topic for n in self.role(Role.SENSOR)]


@dataclass
class RunSettings:
    """The scenario's run-wide values a rig kind's stages take."""

    rate_hz: float          # control rate, Hz
    duration_s: float
    ideal: bool             # ``sensors: ideal``: exact readings, no noise or quantisation
    noise_seed: int
    timeouts: dict          # {'startup_s', 'command_s'} as given
    actuation: str = 'next_tick'   # when a command takes effect (maglev_common.actuation)


@dataclass
class RigStages:
    """What a rig kind contributes to a plan: its plant, sensing and measurement nodes and coordinates."""

    nodes: list                 # NodeLaunch: plant, sensor models, measurement
    dofs: list                  # coordinates on dof_state
    gaps: list                  # gaps on gap_state
    sensor_geometry: list       # S, gaps = S q
    start: dict                 # initial value of every coordinate and gap
    initial_effort: dict        # effort holding the start (equilibrium), per controllable name
    gap_stops: tuple            # (min, max) m: the mechanical stops
    gap_range: tuple            # (min, max) m: the sensors' range, for the stability check
    allocations: dict           # controlled names (tuple) -> allocation method
    gap_unit: str = 'mm'        # how the gaps are shown: mm (m x 1e3) or mrad (the beam's angle)
    allocation_defaults: dict = field(default_factory=dict)   # allocation values the rig supplies


@dataclass
class SensorStage:
    """One sensor-model node as a plain object: its channels and how it measures."""

    channel_ids: list
    measure: Callable       # measure(t, truth) -> volts, one per channel
    model: object           # the node's sensor model (what ``measure`` reads)


@dataclass
class RigModels:
    """The plant, the sensor stages and the measurement of a plan, built as its nodes build them."""

    plant: object
    sensors: list           # SensorStage, in the order of the plan's sensor nodes
    process: Callable       # process(t, [volts of each sensor stage]) -> measurement state
    measurement: object     # the measurement node's model (what ``process`` updates)


@dataclass(frozen=True)
class RigKind:
    """A kind of rig, declared once (see :mod:`maglev_bringup.compile.rigs`).

    Attributes
    ----------
    name : str
        The ``kind`` a rig file names.
    sections : tuple of str
        The rig file's sections besides ``name``, ``description``, ``extends``, ``kind``.
    stages : callable
        ``stages(spec, rig, settings) -> RigStages``: the scenario ``spec`` (dict), the
        merged rig file (dict) and the :class:`RunSettings`; raises ConfigError naming the field.
    models : callable
        ``models(plan) -> RigModels``: the plan's plant, sensor and measurement
        objects built from its node parameters, as its nodes build them (the
        no-ROS loop and the emulated device use them).
    """

    name: str
    sections: tuple
    stages: Callable
    models: Callable
