"""A rig behind a DAQ, as plain objects: the firmware side of the protocol, with the plant inside.

:class:`EmulatedDevice` is what the emulator (``device_emulator``) runs on the
other end of a pseudo-terminal: each tick it measures the plan's plant with the
plan's sensor models (the same objects as the simulated graph) and converts the
sensor volts to A/D codes.  When the D/A command of a tick takes effect is the plan's
``actuation`` (:mod:`maglev_common.actuation`, the timing contract of docs/hardware.md):

* ``next_tick``: the command of tick ``k`` is latched at tick ``k + 1`` and held one period; the
  plant is integrated over each period as soon as its sample is sent (the command in force is
  known then), so the next sample is ready on time.  The device, the lockstep plant and the
  no-ROS loop are then one discrete-time loop, whatever the command's latency;
* ``on_arrival``: it takes effect when it arrives (zero-order hold from the arrival on: the
  plant is integrated with the previous command up to that instant and with the new one after
  it, at once, so that the next sample is ready on time).

A command that misses its deadline (not arrived by the next tick) is late and the previous one
is held.  Like real
firmware it has its own watchdog: without a command for ``watchdog_s`` (at least a tick)
the coils go to 0 V; until the loop has answered (:data:`ARM_COMMANDS` commands in time,
counted in total, so that a loop that is often late gets there too) the allowance is the
longer :data:`STARTUP_WATCHDOG_S`, for a graph's slow first messages.  Once tripped it holds
the coils off until STOP (a rig that has dropped is not lifted again by the next command of a
loop that wound up meanwhile; the next START starts afresh).  It is short (30 ms
by default) against the open-loop instability of a levitated gap: held on its last command,
an EMS gap diverges with a time constant of tens of ms (the ball's sqrt(x0 / 2 g) ~ 25 ms
at 12 mm, the vehicle's ~16 ms at 5 mm), and a command that pulled the rig up pulls it into
the rail.
"""

from maglev_bringup.compile.stages import rig_models
from maglev_common.actuation import NEXT_TICK
from maglev_hardware.protocol import VERSION, Converter, DeviceInfo

#: Converters of the emulated DAQ: 16-bit A/D over +-20 V (every rig's sensor outputs fit, the
#: vehicle's ideal gap sensors reach ~12.4 V at 8.5 mm); 16-bit D/A from 0 V to the allocation's limit.
ADC_RANGE = (-20.0, 20.0)
WATCHDOG_S = 0.03           # the firmware's watchdog, s (see the module's docstring)
ARM_COMMANDS = 25           # commands in time that arm it
STARTUP_WATCHDOG_S = 0.25   # until then, the longer allowance for a graph's slow first commands
ADC_BITS = 16
DAC_BITS = 16


class EmulatedDevice:
    """The plant and sensors of a :class:`~maglev_bringup.compile.plan.GraphPlan` behind A/D and D/A codes.

    Parameters
    ----------
    plan : GraphPlan
    watchdog_s : float
        Time without a command after which the device switches its coils off, s (rounded to
        whole ticks, at least one).
    """

    def __init__(self, plan, watchdog_s=WATCHDOG_S):
        models = rig_models(plan)
        self.plant = models.plant
        self.next_tick = self.plant.actuation == NEXT_TICK
        self.sensors = models.sensors
        self.channel_ids = [c for stage in self.sensors for c in stage.channel_ids]
        self.coils = len(self.plant.body.coil_volts)
        max_volts = plan.allocation().parameters['max_volts']
        self.info = DeviceInfo(version=VERSION, channels=len(self.channel_ids), coils=self.coils, adc_bits=ADC_BITS,
                               dac_bits=DAC_BITS, rate_hz=plan.control_rate_hz, adc_range=ADC_RANGE,
                               dac_range=(0.0, max_volts))
        self.adc = Converter(*ADC_RANGE, ADC_BITS, signed=True)
        self.dac = Converter(0.0, max_volts, DAC_BITS, signed=False)
        self.watchdog_ticks = max(1, round(watchdog_s * plan.control_rate_hz))
        self.startup_ticks = max(self.watchdog_ticks, round(STARTUP_WATCHDOG_S * plan.control_rate_hz))
        self.tick = 0
        self.truth = None
        self._since_command = 0
        self._answered = 0            # commands in time since START (armed from ARM_COMMANDS on)
        self.tripped_at = None        # s, device time at which the watchdog switched the coils off (latched)
        self._advanced = False
        self.held = list(self.plant.body.coil_volts)   # the command in force
        self._pending = None                            # next_tick: the command latched at the next tick
        # The checks every tick makes, once before the clock runs: their first call loads compiled code
        # (~10 ms), which at tick 1 delayed it past tick 2's due time (a missed deadline at the start).
        self.plant.body.is_finite()
        self.plant.body.physical_violation()

    def sample(self):
        """A/D codes of every channel at the current tick (and keeps the plant's truth of it)."""
        self.truth = self.plant.sample(self.tick)
        t = self.plant.time(self.tick)
        volts = [v for stage in self.sensors for v in stage.measure(t, self.truth)]
        return [self.adc.to_code(v) for v in volts]

    def command(self, codes, fraction=0.0):
        """Take the D/A command of the current tick, arrived ``fraction`` (0..1) of a period after its
        sample.  ``next_tick``: it is latched at the next tick (:meth:`advance`).  ``on_arrival``: the
        plant is integrated at once to the next tick, with the held command up to the arrival and the
        new one after it, so that the next tick's sample is ready when it is due (the device's own
        delay stays that of its sensor models, as on a DAQ).  Once the watchdog has tripped the coils
        stay off whatever comes (:attr:`tripped_at`), until STOP."""
        volts = [self.dac.to_volts(c) for c in codes] if self.tripped_at is None else [0.0] * self.coils
        self._since_command = 0
        self._answered += 1
        if self.next_tick:
            self._pending = volts
            return
        fraction = min(max(fraction, 0.0), 1.0)
        body, period = self.plant.body, self.plant.period
        if fraction > 0.0:
            body.advance(self.held, fraction * period)
        self.held = volts
        body.advance(self.held, (1.0 - fraction) * period)
        self._advanced = True

    def integrate(self):
        """``next_tick``: integrate the plant over the current period on the command in force (called once
        the tick's sample is out); ``on_arrival`` integrates in :meth:`command` or :meth:`advance`."""
        if self.next_tick:
            self.plant.body.advance(self.held, self.plant.period)

    def switch_off(self):
        """Coils to 0 V from now on (STOP); the watchdog's start-up allowance holds again."""
        self.held = [0.0] * self.coils
        self._pending = None
        self._answered = 0
        self.tripped_at = None

    def advance(self):
        """Go to the next tick.  ``next_tick``: the plant is already there (:meth:`integrate`); the
        command that came for the tick just ended is latched, else the held one stays (a missed
        deadline).  ``on_arrival``: the plant is already there if a command came in time
        (:meth:`command`), else it is integrated over the whole period on the held command.  Without
        commands the watchdog switches the coils to 0 V (:data:`STARTUP_WATCHDOG_S` until
        :data:`ARM_COMMANDS` commands have come in time, ``watchdog_s`` from then on)."""
        commanded = self._pending is not None if self.next_tick else self._advanced
        if not commanded:
            self._since_command += 1
            limit = self.watchdog_ticks if self._answered >= ARM_COMMANDS else self.startup_ticks
            if self._since_command >= limit and self.tripped_at is None:   # that many ticks without a command
                self.held = [0.0] * self.coils
                self.tripped_at = self.plant.time(self.tick)
            if not self.next_tick:
                self.plant.body.advance(self.held, self.plant.period)
        elif self.next_tick:
            self.held = self._pending if self.tripped_at is None else [0.0] * self.coils
        self._pending = None
        self._advanced = False
        self.tick += 1
