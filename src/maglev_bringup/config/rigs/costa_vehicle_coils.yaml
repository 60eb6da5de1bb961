# The seed-001 vehicle with coil electrical dynamics behind a current-loop power stage
# (maglev_plant.coil): L(z) = 2 k_f / z with k_f = k_v k_pot^2 (0.68-0.88 H at 5 mm), the
# 55 V supply of Table 1.1, and two values the seed does not give, named as assumptions:
# coil resistance 10 ohm (about 1300 turns of 0.8 mm copper around a 30 x 64 mm pole) and a
# current-loop gain of 400 V/A (small-signal current bandwidth (R + K_a) / L ~ 500-600 rad/s).
name: costa_vehicle_coils
extends: costa_vehicle
description: seed-001 vehicle with R-L coils behind a current-controlled power stage
plant:
  coil_model: rl
  power_stage_gain: 1.68          # k_pot, V/A (eq. C.3)
  coil_resistance: 10.0           # ohm, assumed
  supply_volts: 55.0              # V, Table 1.1
  current_loop_gain: 400.0        # V/A, assumed
