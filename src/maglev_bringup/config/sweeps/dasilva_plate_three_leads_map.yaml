# Seed 003's three point leads together (the plate as built) over the lead gain K (A/m; the
# effort is K / 0.4 A/V in driver volts) and the driver's current loop (ideal, or first order
# with 1, 2, 3 ms): the "three points" column of the stability map in docs/rigs.md.  Its
# partner, dasilva_plate_one_point_map.yaml, runs one point alone on the same grid.
name: dasilva_plate_three_leads_map
description: three point leads of seed 003 over lead gain and driver lag (16 points)
scenario: dasilva_plate_three_leads
grid:
  - paths: [controller_set.controllers.gap_1.gain, controller_set.controllers.gap_2.gain,
            controller_set.controllers.gap_3.gain]
    values: [[-925.0, -925.0, -925.0], [-2000.0, -2000.0, -2000.0], [-3000.0, -3000.0, -3000.0],
             [-3750.0, -3750.0, -3750.0]]         # K = -370, -800, -1200, -1500 A/m
  - paths: [rig.plant.driver_model, rig.plant.driver_time_constant_s]
    values: [[ideal, 2.0e-3], [lagged, 1.0e-3], [lagged, 2.0e-3], [lagged, 3.0e-3]]
