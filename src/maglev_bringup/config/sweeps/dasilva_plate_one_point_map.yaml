# Seed 003's working case, one point levitating alone under its lead, over the lead gain K
# (A/m; the effort is K / 0.4 A/V in driver volts) and the driver's current loop (ideal, or
# first order with 1, 2, 3 ms): the "one point" column of the stability map in docs/rigs.md.
name: dasilva_plate_one_point_map
description: one point lead of seed 003 over lead gain and driver lag (16 points)
scenario: dasilva_plate_one_point
grid:
  - path: controller_set.controllers.gap_1.gain
    values: [-925.0, -2000.0, -3000.0, -3750.0]     # K = -370, -800, -1200, -1500 A/m
  - paths: [rig.plant.driver_model, rig.plant.driver_time_constant_s]
    values: [[ideal, 2.0e-3], [lagged, 1.0e-3], [lagged, 2.0e-3], [lagged, 3.0e-3]]
