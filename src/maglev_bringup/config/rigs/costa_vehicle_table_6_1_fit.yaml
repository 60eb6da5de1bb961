# costa_vehicle_table_6_1_fit: costa_vehicle with rig.plant.stiffness[3], rig.plant.damping[3], rig.gap_sensors.noise_volts, rig.accelerometers.noise_density fitted to the RMS table of experiment costa_table_6_1, 'H2/Hinf / rigid' left out.
# rig.plant.stiffness[3] = 1.747e+04 +- 1.5e+03 (standard error).
# rig.plant.damping[3] = 16.41 +- 4.3 (standard error).
# rig.gap_sensors.noise_volts = 0.02218 +- 0.0079 (standard error).
# rig.accelerometers.noise_density = 0.0001986 +- 0.00021 (standard error): undetermined by the data, the fit's value kept.
# Produced by: maglev identify-experiment config/experiments/costa_table_6_1.yaml --params 'rig.plant.stiffness[3]=591.56@0:20000,rig.plant.damping[3]=2.37@0:200,rig.gap_sensors.noise_volts=0.005@0.002:0.05,rig.accelerometers.noise_density=225.0e-6@2.0e-5:2.0e-3' --leave-out 'H2/Hinf / rigid' --starts 10 --rig-name costa_vehicle_table_6_1_fit --out runs/table_6_1_fit --workers 2
name: costa_vehicle_table_6_1_fit
extends: costa_vehicle
description: 97.6 kg EMS vehicle, 4 magnets, 4 inductive gap sensors, 4 ADXL105 accelerometers;
  rig.plant.stiffness[3], rig.plant.damping[3], rig.gap_sensors.noise_volts, rig.accelerometers.noise_density
  fitted to costa_table_6_1
plant:
  stiffness: [0.0, 0.0, 0.0, 17465.4]
  damping: [0.0, 0.0, 0.0, 16.4076]
gap_sensors: {noise_volts: 0.0221774}
accelerometers: {noise_density: 0.000198623}
