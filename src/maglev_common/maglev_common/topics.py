"""The graph's names: its namespace and the topics every stage publishes and takes (REP 144 style).

Each name is defined here once. Node code uses the relative names (a node runs in the graph's
namespace, ``/maglev`` by the runner's ``--ros-args -r __ns:=``); the runner and the recorders, which
see the graph from outside, use :func:`qualified`.
"""

#: The namespace the runner starts every node of a graph in.
NAMESPACE = '/maglev'

#: The sample topics, relative to the namespace, by the stage that publishes them.
TRUTH = 'truth'                                 # maglev_msgs/PlantTruth: the plant's state (simulation only)
GAP_SENSOR_VOLTS = 'gap_sensors/volts'          # maglev_msgs/SensorSample: the vehicle's inductive gap sensors
ACCELEROMETER_VOLTS = 'accelerometers/volts'    # maglev_msgs/SensorSample: the vehicle's accelerometers
POSITION_SENSOR_VOLTS = 'position_sensors/volts'   # maglev_msgs/SensorSample: a one-coil rig's or the plate's sensors
DOF_STATE = 'dof_state'                         # maglev_msgs/DofState: the measured coordinates
GAP_STATE = 'gap_state'                         # maglev_msgs/DofState: the measured gaps
COIL_COMMAND = 'coil_command'                   # maglev_msgs/CoilCommand: the allocation's coil voltages
#: The lockstep's flow control: how far the run's recorder holds every sample (maglev_msgs/RecordProgress).
RECORD_PROGRESS = 'record_progress'
#: The emulated device's log, rig side to control side, once per wall-clock run (std_msgs/String).
DEVICE_LOG = 'device_log'
#: The ROS-wide topics the graph uses (absolute names).
CLOCK = '/clock'
DIAGNOSTICS = '/diagnostics'


def effort(dof):
    """The controller of ``dof``'s output (maglev_msgs/DofEffort), relative to the namespace."""
    return f'{dof}/effort'


def qualified(topic, namespace=NAMESPACE):
    """``topic`` as seen from outside the graph: under ``namespace`` unless it is absolute."""
    return topic if topic.startswith('/') else f'{namespace}/{topic}'
