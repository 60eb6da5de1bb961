"""The scenario's closed loop in one Python process, without ROS.

The same model objects as the nodes, built by the same factories from the same
parameter values, stepped in the graph's data-flow order.  It is the floor
that the graph's speed is compared with, and the reference that a graph run
must match sample for sample (messages carry float64, so nothing is rounded
on the way).
"""

from dataclasses import dataclass

from maglev_common.timebase import sample_stamp_ns, split_ns, stamp_seconds
from maglev_controllers.config import CONTROLLER_TYPES, build_allocation
from maglev_plant.config import build_ball_plant, build_beam_plant, build_plant, build_plate_plant
from maglev_plant.plant import UnphysicalState
from maglev_sensors.config import (build_accelerometers, build_barriers, build_gap_sensors, build_hall,
                                   build_measurement, build_position_measurement)

from .record import RunRecord


@dataclass
class SensorStage:
    """One sensor-model node as a plain object: the topic it publishes and how it measures."""

    topic: str            # SensorSample topic, relative (e.g. gap_sensors/volts)
    channel_ids: list
    measure: object       # measure(t, truth) -> volts, one per channel


@dataclass
class RigModels:
    """The plant, the sensor stages and the measurement of a plan, built as its nodes build them."""

    plant: object
    sensors: list         # SensorStage, in the order the measurement takes them
    process: object       # process(t, [volts of each sensor stage]) -> measurement state


def rig_models(plan):
    """:class:`RigModels` of a :class:`~maglev_bringup.scenario.GraphPlan` (every rig kind)."""
    params = {n.name: n.parameters for n in plan.nodes}
    if plan.kind == 'ems_vehicle':
        gaps = build_gap_sensors(params['gap_sensor_node'])
        accels = build_accelerometers(params['accelerometer_node'])
        measurement = build_measurement(params['measurement_node'])
        return RigModels(
            plant=build_plant(params['plant_node']),
            sensors=[SensorStage('gap_sensors/volts', list(params['gap_sensor_node']['channel_ids']),
                                 lambda t, truth: gaps.measure(truth.sensor_gaps, t)),
                     SensorStage('accelerometers/volts', list(params['accelerometer_node']['channel_ids']),
                                 lambda t, truth: accels.measure(truth.sensor_accelerations, t))],
            process=lambda t, volts: measurement.update(t, *volts))
    position = build_position_measurement(params['position_measurement_node'])
    if plan.kind == 'pivoted_beam':
        hall = build_hall(params['hall_sensor_node'])
        plant = build_beam_plant(params['plant_node'])
        stage = SensorStage('position_sensors/volts', list(params['hall_sensor_node']['channel_ids']),
                            lambda t, truth: hall.measure(truth.sensor_gaps, t, truth.coil_currents))
    else:
        barriers = build_barriers(params['barrier_sensor_node'])
        plant = (build_ball_plant if plan.kind == 'levitated_ball' else build_plate_plant)(params['plant_node'])
        stage = SensorStage('position_sensors/volts', list(params['barrier_sensor_node']['channel_ids']),
                            lambda t, truth: barriers.measure(truth.sensor_gaps, t))
    return RigModels(plant=plant, sensors=[stage], process=lambda t, volts: position.update(volts[0]))


class ClosedLoop:
    """Every stage of a :class:`~maglev_bringup.scenario.GraphPlan`, as plain objects."""

    def __init__(self, plan):
        self.plan = plan
        self.dofs = list(plan.dofs)
        self.gap_names = list(plan.gaps)
        models = rig_models(plan)
        self.plant = models.plant
        sensors, process = models.sensors, models.process

        def measure(t, truth):
            return process(t, [stage.measure(t, truth) for stage in sensors])
        self._measure = measure
        factories = {executable: build for executable, _, build in CONTROLLER_TYPES.values()}
        self.controllers = [(n.dof, factories[n.executable](n.parameters)) for n in plan.controller_nodes()]
        self.allocation = build_allocation(plan.node('allocation_node').parameters)
        self.failure = ''   # why the last run failed ('' if it did not)

    def run(self, record=None, progress=None):
        """Run to the plan's duration; returns the filled :class:`RunRecord`.

        A diverged (non-finite) state ends the record early, a result; a state that
        leaves the physical range ends it with :attr:`failure` set.
        """
        self.failure = ''
        record = record or RunRecord(self.dofs, self.gap_names, list(self.plan.controlled))
        rate = self.plan.control_rate_hz
        last = round(self.plan.duration_s * rate)
        for k in range(last + 1):
            t = stamp_seconds(*split_ns(sample_stamp_ns(k, rate)))
            truth = self.plant.sample(k)
            state = self._measure(t, truth)
            positions = dict(zip(self.dofs, state.dof_position))
            positions.update(zip(self.gap_names, state.gap_position))
            rates = dict(zip(self.dofs, state.dof_velocity))
            rates.update(zip(self.gap_names, state.gap_velocity))
            efforts, references = [], []
            for dof, (controller, _, schedule) in self.controllers:
                reference = schedule.value_at(t)
                efforts.append(controller.step(reference, positions[dof], rates[dof]))
                references.append(reference)
            volts = self.allocation.volts(efforts, state.gap_position)
            for column, value in (('time', t), ('true_position', truth.position),
                                  ('true_velocity', truth.velocity), ('true_sensor_gaps', truth.sensor_gaps),
                                  ('magnet_gaps', truth.magnet_gaps), ('at_stop', truth.at_stop),
                                  ('coil_currents', truth.coil_currents),
                                  ('measured_position', state.dof_position),
                                  ('measured_velocity', state.dof_velocity),
                                  ('measured_gaps', state.gap_position), ('reference', references),
                                  ('effort', efforts), ('coil_volts', volts)):
                record.add(k, column, value)
            if k < last:
                try:
                    self.plant.advance(volts)
                except UnphysicalState as error:
                    self.failure = f'the plant left the physical range at sample {k + 1}: {error}'
                    break
                if not self.plant.body.is_finite():
                    break
            if progress is not None:
                progress(k, last)
        return record
