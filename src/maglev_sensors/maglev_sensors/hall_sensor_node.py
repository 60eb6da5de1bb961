"""hall_sensor_node: the beam's linear Hall sensor (seed 000) as a node.

Subscribes ``truth`` (the beam angle, rad, and the coil current for the optional
crosstalk) and publishes ``position_sensors/volts`` (maglev_msgs/SensorSample,
channel ``hall_1``, V).
"""

from maglev_common.node import run_node
from maglev_common.topics import POSITION_SENSOR_VOLTS

from .config import HALL_PARAMETERS, build_hall
from .sensor_node import SensorModelNode


class HallSensorNode(SensorModelNode):
    """Hall sensor model node (see :mod:`maglev_sensors.hall_sensor`)."""

    def __init__(self, **node_options):
        super().__init__('hall_sensor_node', HALL_PARAMETERS, build_hall, 'sensor_gaps',
                         POSITION_SENSOR_VOLTS, extra_field='coil_currents', **node_options)


def main(args=None):
    """Console script ``hall_sensor_node``."""
    return run_node(HallSensorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
