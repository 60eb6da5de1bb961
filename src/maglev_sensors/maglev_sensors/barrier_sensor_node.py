"""barrier_sensor_node: optical light-barrier position sensors (seeds 002, 003) as a node.

Subscribes ``truth`` (true gaps at the sensors, m) and publishes
``position_sensors/volts`` (maglev_msgs/SensorSample, one channel per barrier, V).
"""

from maglev_common.node import run_node
from maglev_common.topics import POSITION_SENSOR_VOLTS

from .config import BARRIER_PARAMETERS, build_barriers
from .sensor_node import SensorModelNode


class BarrierSensorNode(SensorModelNode):
    """Light-barrier model node (see :mod:`maglev_sensors.barrier_sensor`)."""

    def __init__(self, **node_options):
        super().__init__('barrier_sensor_node', BARRIER_PARAMETERS, build_barriers,
                         'sensor_gaps', POSITION_SENSOR_VOLTS, **node_options)


def main(args=None):
    """Console script ``barrier_sensor_node``."""
    return run_node(BarrierSensorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
