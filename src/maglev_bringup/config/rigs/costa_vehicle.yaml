# EMS vehicle prototype of seed 001 (E. A. da Costa, EPUSP 2004; docs/design.md).
# A rig is parameter values per stage; every key is a parameter of that stage's node
# (see README "Parameter reference"), so the same values reach the node graph and the
# no-ROS closed loop.  SI units throughout.
name: costa_vehicle
description: 97.6 kg EMS vehicle, 4 magnets, 4 inductive gap sensors, 4 ADXL105 accelerometers
plant:
  mass: 97.6                      # kg, 88.3 vehicle + 9.3 load (text: 97 kg, erratum 1)
  inertias: [5.9156, 7.9287, 5.9156]   # I_xx, I_yy, I_t = I_xx (sec. 3.1)
  stiffness: [0.0, 0.0, 0.0, 0.0] # the seed models no torsional elasticity
  damping: [0.0, 0.0, 0.0, 0.0]
  magnet_lateral: 0.1575          # B
  magnet_longitudinal: 0.2565     # L
  sensor_lateral: 0.2485          # b / 2, b = 0.497
  sensor_longitudinal: 0.2565     # l / 2, l = 0.513
  magnet_kv: [6.0e-4, 7.2e-4, 6.1e-4, 7.8e-4]   # Table C.4 adjusted
  rest_gap: 7.5e-3
  gravity: 9.807
gap_sensors:
  slopes: [0.83e-3, 0.79e-3, 0.83e-3, 0.83e-3]  # B.3-B.6, m/V
  offsets: [-0.2e-3, -1.3e-3, 0.0, 0.1e-3]      # m
  noise_volts: 0.005              # not measured in the seed; 5 mV ~ 4 um
  adc_low: 0.0
  adc_high: 10.0
  adc_bits: 12
accelerometers:
  sensitivities: [0.88, 0.90, 0.88, 0.89]      # Table 2.2
  rest_volts: [2.5, 2.5, 2.5, 2.5]
  noise_density: 225.0e-6         # g/sqrt(Hz), Table 2.1
  bandwidth_hz: 10000.0
  adc_low: 0.0
  adc_high: 5.0
  adc_bits: 12
measurement:
  gap_slopes: [0.83e-3, 0.79e-3, 0.83e-3, 0.83e-3]
  gap_offsets: [-0.2e-3, -1.3e-3, 0.0, 0.1e-3]
  accel_sensitivities: [0.88, 0.90, 0.88, 0.89]
  sensor_lateral: 0.2485
  sensor_longitudinal: 0.2565
  cutoff_rad_s: 8.0               # final w_c of sec. 2.5
  reference_time_s: 0.2
