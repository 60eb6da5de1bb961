"""CPU a tick of the emulated device, stepped without a clock: the firmware's core (through ctypes), the
plant and the sensor models of a scenario, each tick answered at once with a COMMAND frame.

    python scripts/device_tick_bench.py [--scenario config/scenarios/costa_realtime.yaml] [--ticks 3000] [--repeat 3]

What the device emulator spends a period on its own work, apart from the pseudo-terminal's reads
and writes (BENCHMARKS.md, "Levers").
"""

import argparse
import time

from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.device import firmware
from maglev_bringup.device.device import EmulatedDevice
from maglev_hardware import protocol as p


def tick_cpu_s(scenario, ticks):
    """CPU seconds a tick of ``scenario``'s device over ``ticks`` ticks (the start handshake included)."""
    device = EmulatedDevice(compile_scenario(scenario))
    codes = [device.dac.to_code(v) for v in device.plant.body.coil_volts]
    device.on_frame(p.Frame(p.START, 0, b''))
    start = time.process_time()
    for seq in range(ticks):
        flags = device.on_frame(p.Frame(p.COMMAND, seq, p.command_payload(device.tick, codes)))
        if not flags & firmware.TICK:
            device.on_period()
    return (time.process_time() - start) / ticks


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--scenario', default='config/scenarios/costa_realtime.yaml')
    parser.add_argument('--ticks', type=int, default=3000)
    parser.add_argument('--repeat', type=int, default=3)
    args = parser.parse_args()
    for _ in range(args.repeat):
        print(f'{args.scenario}: {tick_cpu_s(args.scenario, args.ticks) * 1e6:.1f} us CPU a tick ({args.ticks} ticks)')


if __name__ == '__main__':
    main()
