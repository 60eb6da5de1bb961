"""The scenario's closed loop in one Python process, without ROS.

The same model objects as the nodes, built by the same factories from the same
parameter values, stepped in the graph's data-flow order.  It is the floor
that the graph's speed is compared with, and the reference that a graph run
must match sample for sample (messages carry float64, so nothing is rounded
on the way).
"""

from maglev_common.timebase import sample_stamp_ns, split_ns, stamp_seconds
from maglev_controllers.config import CONTROLLER_TYPES, build_allocation
from maglev_plant.config import build_ball_plant, build_beam_plant, build_plant, build_plate_plant
from maglev_sensors.config import (build_accelerometers, build_barriers, build_gap_sensors, build_hall,
                                   build_measurement, build_position_measurement)

from .record import RunRecord


class ClosedLoop:
    """Every stage of a :class:`~maglev_bringup.scenario.GraphPlan`, as plain objects."""

    def __init__(self, plan):
        self.plan = plan
        self.dofs = list(plan.dofs)
        self.gap_names = list(plan.gaps)
        if plan.kind == 'ems_vehicle':
            self.plant = build_plant(plan.node('plant_node').parameters)
            gap_sensors = build_gap_sensors(plan.node('gap_sensor_node').parameters)
            accelerometers = build_accelerometers(plan.node('accelerometer_node').parameters)
            measurement = build_measurement(plan.node('measurement_node').parameters)

            def measure(t, truth):
                return measurement.update(t, gap_sensors.measure(truth.sensor_gaps, t),
                                          accelerometers.measure(truth.sensor_accelerations, t))
        elif plan.kind in ('levitated_ball', 'triangular_plate'):
            build = build_ball_plant if plan.kind == 'levitated_ball' else build_plate_plant
            self.plant = build(plan.node('plant_node').parameters)
            barriers = build_barriers(plan.node('barrier_sensor_node').parameters)
            position = build_position_measurement(plan.node('position_measurement_node').parameters)

            def measure(t, truth):
                return position.update(barriers.measure(truth.sensor_gaps, t))
        else:
            self.plant = build_beam_plant(plan.node('plant_node').parameters)
            hall = build_hall(plan.node('hall_sensor_node').parameters)
            position = build_position_measurement(plan.node('position_measurement_node').parameters)

            def measure(t, truth):
                return position.update(hall.measure(truth.sensor_gaps, t, truth.coil_currents))
        self._measure = measure
        factories = {executable: build for executable, _, build in CONTROLLER_TYPES.values()}
        self.controllers = [(n.dof, factories[n.executable](n.parameters)) for n in plan.controller_nodes()]
        self.allocation = build_allocation(plan.node('allocation_node').parameters)

    def run(self, record=None, progress=None):
        """Run to the plan's duration; returns the filled :class:`RunRecord`."""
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
                self.plant.advance(volts)
                if not self.plant.body.is_finite():
                    break
            if progress is not None:
                progress(k, last)
        return record
