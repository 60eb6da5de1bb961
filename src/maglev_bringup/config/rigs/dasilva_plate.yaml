# Triangular plate of seed 003 (da Silva, Cutin, Machado, UERJ 2001;
# docs/rigs.md): an acrylic equilateral plate (side 300 mm) on a vertical shaft
# (yaw and translations locked), three E-core magnets pulling it up near its vertices, a lamp and
# phototransistor barrier at each point, current-controlled PWM drivers (0-5 V -> 0-2 A), 1 kHz.
# Not in the seed, so assumed and named here: the point positions, the plate mass and inertia,
# the driver bandwidth, the stops and the barrier window.
name: dasilva_plate
kind: triangular_plate
description: 3-magnet triangular plate, phototransistor barriers, current drivers (seed 003)
plant:
  mass: 0.075                 # assumed: 3 x the 25 g per point of the seed's model (eq. 5.7)
  plate_side: 0.3             # m (sec. 2.1); roll/pitch inertia M a^2/24 (thin lamina, slot ignored)
  magnet_radius: 0.15         # assumed: "near each vertex" (vertices at 0.173 m)
  magnet_angles_deg: [90.0, 210.0, 330.0]
  sensor_radius: 0.15         # barriers beside their magnets (assumed colocated)
  sensor_angles_deg: [90.0, 210.0, 330.0]
  force_constant: 5.598e-5    # k of eq. 5.5, F = k i^2/g^2 (N m^2/A^2)
  driver_gain: 0.4            # A/V (sec. 3.4: 0-5 V -> 0-2.0 A)
  max_current: 2.0            # A
  driver_model: lagged
  driver_time_constant_s: 2.0e-3   # assumed: the slowest first-order loop that settles each step of
                                   # Fig. 3.8's 100 Hz square wave (92 % in the 5 ms half period)
  rest_gap: 0.020             # the plate on its supports at the nominal 2 cm gap (sec. 5.1)
  min_gap: 0.010              # assumed: the plate would touch a magnet
  gravity: 9.81
  initial_position: [0.0185, 0.0, 0.0]   # x0 = 18.5 mm at every point (sec. 5.3)
position_sensors:             # lamp + phototransistor (sec. 4.3): 0 V cut-off .. 4.2 V saturated
  channel_ids: [gap_1, gap_2, gap_3]
  # Assumed 3.5 mm window (the 3.5 mm sensitive area, ~1.2 V/mm, 1 um resolution), placed so the
  # set point x0 = 18.5 mm reads 2 V, mid-scale (sec. 7.1): window from 16.833 to 20.333 mm.
  window_low: [16.833e-3, 16.833e-3, 16.833e-3]
  window_height: [3.5e-3, 3.5e-3, 3.5e-3]
  dark_volts: [0.0, 0.0, 0.0]
  light_volts: [4.2, 4.2, 4.2]
  noise_volts: 0.001          # assumed, ~1 LSB
  adc_low: -5.0               # MultiQ-3: 13-bit signed A/D, +-5 V (App. B)
  adc_high: 5.0
  adc_bits: 13
