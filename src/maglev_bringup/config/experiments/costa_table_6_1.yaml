# Seed 001 chapter 6 / Table 6.1: the sensor-offset experiment (levitating at 5 mm, -0.6 mm
# on the measured gap 4 at 2 s, sensor models on, 1 kHz) under the four controller sets, with
# the RMS deviation from nominal over the 500 logged points after the perturbation (eq. 6.1).
# seed.rms: Table 6.1 in SI units (the table prints mm for the gaps and z, rad for angles);
# seed.stable: the text's outcome (Figs. 6.1-6.4).
name: costa_table_6_1
description: Table 6.1 of seed 001 (da Costa 2004), four controller sets on the sensor-offset experiment
scenario: costa_sensor_offset
runs:
  - label: RLQ / rigid
    controllers: costa_rlq_rigid
    seed:
      stable: false
      rms: {heave: 0.0933e-3, roll: 2.2056e-4, pitch: 4.1428e-4, torsion: 11.6614e-4}
  - label: RLQ / non-rigid
    controllers: costa_rlq_nonrigid
    seed:
      stable: true
      rms: {gap_1: 0.1710e-3, gap_2: 0.1227e-3, gap_3: 0.1009e-3, gap_4: 0.1952e-3,
            heave: 0.0826e-3, roll: 2.0654e-4, pitch: 4.1445e-4, torsion: 1.9701e-4}
  - label: RLQ / SISO
    controllers: costa_rlq_siso
    seed:
      stable: true
      rms: {gap_1: 0.2036e-3, gap_2: 0.1531e-3, gap_3: 0.1341e-3, gap_4: 0.2290e-3,
            heave: 0.0910e-3, roll: 2.1652e-4, pitch: 5.0936e-4, torsion: 3.0258e-4}
  - label: H2/Hinf / rigid
    controllers: costa_hinf_rigid
    seed:
      stable: true
      rms: {gap_1: 0.3115e-3, gap_2: 0.1198e-3, gap_3: 0.1464e-3, gap_4: 0.3182e-3,
            heave: 0.1610e-3, roll: 1.8741e-4, pitch: 5.9219e-4, torsion: 3.4582e-4}
