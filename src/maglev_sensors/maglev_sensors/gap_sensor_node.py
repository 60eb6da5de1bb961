"""gap_sensor_node: inductive gap sensors of seed 001 (Annex B) as a node.

Subscribes ``truth`` (true gaps at the sensors, m) and publishes
``gap_sensors/volts`` (maglev_msgs/SensorSample, channels gap_1..gap_4, V).
"""

from maglev_common.node import run_node
from maglev_common.topics import GAP_SENSOR_VOLTS

from .config import GAP_SENSOR_PARAMETERS, build_gap_sensors
from .sensor_node import SensorModelNode


class GapSensorNode(SensorModelNode):
    """Gap sensor model node (see :mod:`maglev_sensors.gap_sensor`)."""

    def __init__(self, **node_options):
        super().__init__('gap_sensor_node', GAP_SENSOR_PARAMETERS, build_gap_sensors,
                         'sensor_gaps', GAP_SENSOR_VOLTS, **node_options)


def main(args=None):
    """Console script ``gap_sensor_node``."""
    return run_node(GapSensorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
