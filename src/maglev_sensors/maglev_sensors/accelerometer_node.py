"""accelerometer_node: ADXL105 accelerometers of seed 001 (ch. 2) as a node.

Subscribes ``truth`` (corner accelerations, m/s^2, positive down) and
publishes ``accelerometers/volts`` (maglev_msgs/SensorSample, channels
accel_1..accel_4, V).
"""

from maglev_common.node import run_node
from maglev_common.topics import ACCELEROMETER_VOLTS

from .config import ACCELEROMETER_PARAMETERS, build_accelerometers
from .sensor_node import SensorModelNode


class AccelerometerNode(SensorModelNode):
    """Accelerometer model node (see :mod:`maglev_sensors.accelerometer`)."""

    def __init__(self, **node_options):
        super().__init__('accelerometer_node', ACCELEROMETER_PARAMETERS, build_accelerometers,
                         'sensor_accelerations', ACCELEROMETER_VOLTS, **node_options)


def main(args=None):
    """Console script ``accelerometer_node``."""
    return run_node(AccelerometerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
