"""A rig behind a DAQ, as plain objects: the firmware's core around the plant and sensor models.

:class:`EmulatedDevice` is what the emulator (``device_emulator``) runs on the other end of a
pseudo-terminal and what the lockstep twin (:mod:`maglev_bringup.analysis.device_twin`) steps: the
firmware's own device logic (``firmware/core``, through :mod:`.firmware`: the frames, the ticks, the
start handshake, the watchdog, when a command takes effect) with the plan's plant and sensor models
behind its converters, the same objects as the simulated graph's.  When the D/A command of a tick
takes effect is the plan's ``actuation`` (:mod:`maglev_common.actuation`, the timing contract of
docs/hardware.md):

* ``next_tick``: the command of tick ``k`` is latched at tick ``k + 1`` and held one period; the
  plant is integrated over each period as soon as its sample is out (the command in force is known
  then), so the next sample is ready on time.  The device, the lockstep plant and the no-ROS loop
  are then one discrete-time loop, whatever the command's latency;
* ``on_arrival``: it takes effect when it arrives (zero-order hold from the arrival on: the plant is
  integrated with the previous command up to that instant and with the new one after it, at once,
  so that the next sample is ready on time).

A command that misses its deadline (not arrived by the next tick) is late and the previous one is
held.  The firmware's watchdog switches the coils off after ``watchdog_s`` without a command (at
least a tick); until the loop has answered (:data:`ARM_COMMANDS` commands in time, counted in
total, so that a loop that is often late gets there too) the allowance is the longer
:data:`STARTUP_WATCHDOG_S`, for a graph's slow first messages.  Once tripped it holds the coils off
until STOP (a rig that has dropped is not lifted again by the next command of a loop that wound up
meanwhile; the next START starts afresh).  In the start handshake, once a command is in force, the
allowance between answers is :data:`HANDSHAKE_WATCHDOG_S` (the graph's first passes are its slowest;
the plant does not move while the device waits).  It is short (30 ms by default) against the open-loop
instability of a levitated gap: held on its last command, an EMS gap diverges with a time constant
of tens of ms (the ball's sqrt(x0 / 2 g) ~ 25 ms at 12 mm, the vehicle's ~16 ms at 5 mm), and a
command that pulled the rig up pulls it into the rail.

The D/A outputs start at the scenario's initial coil volts, quantised to codes (a rig's power
stages at rest; the simulated graph starts from the same volts unquantised, a difference below one
D/A step for the first period).
"""

from maglev_bringup.compile.stages import rig_models
from maglev_common.actuation import NEXT_TICK
from maglev_hardware.protocol import VERSION, Converter, DeviceInfo

from . import firmware

#: Converters of the emulated DAQ: 16-bit A/D over +-20 V (every rig's sensor outputs fit, the
#: vehicle's ideal gap sensors reach ~12.4 V at 8.5 mm); 16-bit D/A from 0 V to the allocation's limit.
ADC_RANGE = (-20.0, 20.0)
WATCHDOG_S = 0.03           # the firmware's watchdog, s (see the module's docstring)
ARM_COMMANDS = 25           # commands in time that arm it
STARTUP_WATCHDOG_S = 0.25   # until then, the longer allowance for a graph's slow first commands
HANDSHAKE_TICKS = 10        # ticks stepped in lockstep before the clock starts (the start handshake)
HANDSHAKE_RESEND_S = 0.1    # a handshake tick's sample is sent again this often until its command arrives
HANDSHAKE_WATCHDOG_S = 1.0  # in the handshake, once a command is in force: the longest wait for the next answer
ADC_BITS = 16
DAC_BITS = 16


class EmulatedDevice:
    """The plant and sensors of a :class:`~maglev_bringup.compile.plan.GraphPlan` behind the firmware's core.

    Its hardware layer: every received frame goes to :meth:`on_frame`, every period of the tick
    timer to :meth:`on_period`; both return the core's flags (:mod:`.firmware`), and the frames to
    send are in :attr:`outbox` after each call.  On a tick it latches, samples the sensors, sends
    SAMPLES and (``next_tick``) integrates the plant over the period; on a command taken in time
    (``on_arrival``) it integrates the plant to the next tick, split at the arrival.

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
        rate = plan.control_rate_hz
        watchdog_ticks = max(1, round(watchdog_s * rate))
        self.core = firmware.DeviceCore(
            self.info, firmware.NEXT_TICK if self.next_tick else firmware.ON_ARRIVAL, watchdog_ticks=watchdog_ticks,
            startup_ticks=max(watchdog_ticks, round(STARTUP_WATCHDOG_S * rate)), arm_commands=ARM_COMMANDS,
            handshake_ticks=HANDSHAKE_TICKS, resend_periods=max(1, round(HANDSHAKE_RESEND_S * rate)),
            handshake_watchdog_periods=max(1, round(HANDSHAKE_WATCHDOG_S * rate)),
            initial_codes=[self.dac.to_code(v) for v in self.plant.body.coil_volts])
        self.held = self._volts()       # the command in force, V (what the plant is integrated with)
        self.truth = None               # the plant's truth at the latest sample
        self.codes = None               # the A/D codes of the latest sample
        self.outbox = []                # the frames the latest call has to send
        self.failure = None             # the plant left its range: {'diverged': None} or {'unphysical': reason}
        self._integrated = False        # on_arrival: the plant is at the next tick already
        # The checks every tick makes, once before the clock runs: their first call loads compiled code
        # (~10 ms), which at tick 1 delayed it past tick 2's due time (a missed deadline at the start).
        self.plant.body.is_finite()
        self.plant.body.physical_violation()

    @property
    def tick(self):
        return self.core.tick

    @property
    def tripped_at(self):
        """Device time, s, at which the watchdog switched the coils off (latched until STOP), or None."""
        tick = self.core.tripped_tick
        return None if tick is None else self.plant.time(tick)

    def _volts(self):
        return [self.dac.to_volts(c) for c in self.core.outputs]

    def on_frame(self, frame, fraction=0.0):
        """Act on a received frame that arrived ``fraction`` (0..1) of a period after the current tick's
        sample; returns the core's flags."""
        self.outbox = []
        flags = self.core.on_frame(frame)
        self._act(flags, fraction)
        return flags

    def on_period(self):
        """One period of the tick timer; returns the core's flags."""
        self.outbox = []
        flags = self.core.on_period()
        self._act(flags)
        return flags

    def _act(self, flags, fraction=0.0):
        if flags & firmware.TX:
            self.outbox.append(self.core.tx)
        if flags & firmware.APPLIED and not self.next_tick:
            fraction = min(max(fraction, 0.0), 1.0)
            body, period = self.plant.body, self.plant.period
            if fraction > 0.0:
                body.advance(self.held, fraction * period)
            self.held = self._volts()
            body.advance(self.held, (1.0 - fraction) * period)
            self._integrated = True
        if flags & firmware.STOPPED:
            self.held = self._volts()
        if flags & firmware.TICK:
            self._begin_tick()

    def _begin_tick(self):
        """The tick the core began: the plant to it (on_arrival without a command in time: over the whole
        period on the held command), the outputs latched, the sensors sampled and SAMPLES out, and
        (next_tick) the plant integrated over the period on the command in force.  A plant that left
        its range is not sampled (:attr:`failure`)."""
        if self.truth is not None and not self.next_tick and not self._integrated:
            self.plant.body.advance(self.held, self.plant.period)
        self._integrated = False
        if not self.plant.body.is_finite():
            # The rig itself failed (e.g. the ball stuck to the coil after commands stopped): a broken
            # device, not an emulator error; nothing is sampled from it.
            self.failure = {'diverged': None}
            return
        violation = self.plant.body.physical_violation()
        if violation:
            self.failure = {'unphysical': violation}   # never a result: the run fails on it
            return
        self.held = self._volts()
        self.truth = self.plant.sample(self.tick)
        t = self.plant.time(self.tick)
        volts = [v for stage in self.sensors for v in stage.measure(t, self.truth)]
        self.codes = [self.adc.to_code(v) for v in volts]
        if self.core.sample(self.codes) & firmware.TX:
            self.outbox.append(self.core.tx)
        if self.next_tick:
            self.plant.body.advance(self.held, self.plant.period)
