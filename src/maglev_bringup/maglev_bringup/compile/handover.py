"""Designs the runner makes for the nodes it starts, handed to them as parameters.

A node whose builder designs with python-control (rlq_node's lqr, measurement_node's velocity
filter) would import it at start-up, 2-4 s of CPU in each process on a small machine.  The runner
(``maglev run``) imports it anyway: compiling a scenario builds every stage.  So it designs here,
from the node's own parameter values, and writes the result into the node's params file
(``design: handed_over`` and ``gains``; ``velocity_filter: handed_over`` and its coefficients); the
node checks what it is given with numpy only (lengths, the loop with the delay stable, the filter
that of its cutoff and rate) and imports no python-control.  The floats are the design's, written
as YAML doubles (``repr``, which reads back exactly), so the node runs bit for bit what it would
have designed.  Started by itself without them (``ros2 run maglev_controllers rlq_node -p ...``)
a node designs on its own.

A controller type hands over through its ``ControllerType.hand_over`` (the registered types:
:func:`maglev_controllers.config.controller_types`).
"""

from maglev_controllers.config import controller_types
from maglev_sensors.config import hand_over_measurement


def hand_overs():
    """Node plugin (``module:Class``) -> ``hand_over(values) -> values`` with the runner's design: the
    registered controller types' that have one, and the measurement node's."""
    return {**{t.plugin: t.hand_over for t in controller_types().values() if t.hand_over},
            'maglev_sensors.measurement_node:MeasurementNode': hand_over_measurement}


def handed_over(launch):
    """The parameter values of ``launch`` (a :class:`~maglev_bringup.compile.plan.NodeLaunch`) with the design
    its node would make at start-up made here instead, if its plugin has one in :func:`hand_overs`."""
    hand_over = hand_overs().get(launch.plugin)
    return dict(launch.parameters if hand_over is None else hand_over(launch.parameters))
