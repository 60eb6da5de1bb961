# Levitated ball of seed 002 (J. V. de C. Mota, UnB; docs/rigs.md):
# a 40 g ball under one coil driven by voltage, with an optoelectronic barrier measuring the gap.
# The seed gives the plant (eq. 10 and its table); the stops, the supply range and the sensor's
# characteristic are not in it and are assumptions, named below.
name: mota_ball
kind: levitated_ball
description: 40 g ball under one R-L coil, optoelectronic position sensor (seed 002)
plant:
  mass: 0.04                  # kg
  force_constant: 1.0e-4      # k of F = k (i/x)^2, N m^2/A^2 (unit inferred)
  coil_resistance: 1.2        # ohm
  coil_inductance: 0.01       # H (constant, as eq. 10)
  gravity: 9.81
  initial_position: [0.012]   # x0 = 12 mm, levitating in equilibrium (i0 = 0.7517 A)
  rest_gap: 0.02              # assumed: the ball rests on a support 20 mm below the coil
  min_gap: 0.002              # assumed: it touches the coil face at 2 mm
position_sensors:             # assumed light barrier: a 10 mm window from 7 to 17 mm
  channel_ids: [gap_1]
  window_low: [7.0e-3]
  window_height: [10.0e-3]
  dark_volts: [0.1]
  light_volts: [4.5]
  noise_volts: 0.002
  adc_low: 0.0
  adc_high: 5.0
  adc_bits: 12
