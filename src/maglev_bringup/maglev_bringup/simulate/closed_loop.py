"""The scenario's closed loop in one Python process, without ROS.

The same model objects as the nodes, built by the same factories from the same
parameter values, stepped in the graph's data-flow order.  It is the floor
that the graph's speed is compared with, and the reference that a graph run
must match sample for sample (messages carry float64, so nothing is rounded
on the way).  The vehicle with RLQ controllers runs compiled whole
(:mod:`~maglev_bringup.simulate.compiled_loop`, identical sample for sample); every other plan
steps the Python objects here.
"""

from maglev_bringup.compile.stages import build_stages
from maglev_common.timebase import sample_stamp_ns, split_ns, stamp_seconds
from maglev_plant.plant import UnphysicalState

from .record import RunRecord


class ClosedLoop:
    """Every stage of a :class:`~maglev_bringup.compile.plan.GraphPlan`, as plain objects."""

    def __init__(self, plan, compiled=True):
        self.plan = plan
        self.compiled = compiled   # run the compiled chain where it covers the plan
        self.dofs = list(plan.dofs)
        self.gap_names = list(plan.gaps)
        stages = build_stages(plan)
        self.models = stages.models
        self.plant = self.models.plant
        sensors, process = self.models.sensors, self.models.process

        def measure(t, truth):
            return process(t, [stage.measure(t, truth) for stage in sensors])
        self._measure = measure
        self.controllers = stages.controllers
        self.allocation = stages.allocation
        self.failure = ''   # why the last run failed ('' if it did not)

    def compiled_loop(self):
        """The :class:`~maglev_bringup.simulate.compiled_loop.CompiledLoop` over these stages, or ``None`` where
        it does not cover the plan."""
        from .compiled_loop import compiled_loop  # numba: compiled into its cache by ./setup.sh
        return compiled_loop(self.plan, self.models, self.controllers, self.allocation)

    def run(self, record=None, progress=None):
        """Run to the plan's duration; returns the filled :class:`RunRecord`.

        A diverged (non-finite) state ends the record early, a result; a state that
        leaves the physical range, or a sensor-channel fault found by the measurement (whose
        node then publishes nothing more), ends it with :attr:`failure` set.
        """
        self.failure = ''
        if record is None and self.compiled:
            loop = self.compiled_loop()
            if loop is not None:
                record = loop.run(progress)
                self.failure = loop.failure
                return record
        record = record or RunRecord(self.dofs, self.gap_names, list(self.plan.controlled))
        rate = self.plan.control_rate_hz
        last = round(self.plan.duration_s * rate)
        for k in range(last + 1):
            t = stamp_seconds(*split_ns(sample_stamp_ns(k, rate)))
            truth = self.plant.sample(k)
            state = self._measure(t, truth)
            if state.fault:
                self.failure = f'the measurement found a sensor fault at sample {k}: {state.fault}'
                break
            positions = dict(zip(self.dofs, state.dof_position))
            positions.update(zip(self.gap_names, state.gap_position))
            rates = dict(zip(self.dofs, state.dof_velocity))
            rates.update(zip(self.gap_names, state.gap_velocity))
            efforts, references = [], []
            for dof, built in self.controllers:
                reference = built.reference.value_at(t)
                efforts.append(built.law.step(reference, positions[dof], rates[dof]))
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


def compile_kernels(plan):
    """Compile the vehicle's :mod:`~maglev_bringup.simulate.compiled_loop` into numba's cache by running
    ``plan``, a vehicle plan with RLQ controllers (10 ms is enough).  ``./setup.sh`` calls it after
    each build with the shipped ``costa_sensor_offset``: the first run of a machine would otherwise
    spend ~10 s compiling."""
    loop = ClosedLoop(plan).compiled_loop()
    if loop is None:
        raise ValueError(f'compile_kernels: scenario {plan.scenario!r} ({plan.rig}, {plan.controller}) '
                         'is not a vehicle plan with RLQ controllers')
    loop.run()
