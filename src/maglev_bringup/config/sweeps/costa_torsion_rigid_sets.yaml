# The rigid-body sets of seed 001 (RLQ and H2/Hinf, neither controls torsion) against the plant's
# torsional stiffness and damping (the seed models none): torsional resonances w = 0-40 rad/s (the
# prototype's are 10 and 40 rad/s, sec. 2.5) at damping ratios 0.02 and 0.1, i.e. k = I_t w^2 and
# c = 2 zeta I_t w with I_t = 5.9156 kg m^2, and the plant's k_v as the controllers assume (Table C.4)
# or the theoretical 7.22e-4 on every magnet.  The table of docs/comparison.md (torsion columns).
name: costa_torsion_rigid_sets
description: rigid RLQ and H2/Hinf sets against torsional stiffness, damping and plant k_v (36 points)
scenario: costa_sensor_offset_rigid
grid:
  - {path: controllers, values: [costa_rlq_rigid, costa_hinf_rigid]}
  - paths: ['rig.plant.stiffness[3]', 'rig.plant.damping[3]']   # (w, zeta): (0, 0), (10, 0.02), (10, 0.1), (20, 0.02), (20, 0.1), (30, 0.02), (30, 0.1), (40, 0.02), (40, 0.1)
    values:
      - [0.0, 0.0]
      - [591.56, 2.36624]
      - [591.56, 11.8312]
      - [2366.24, 4.73248]
      - [2366.24, 23.6624]
      - [5324.04, 7.09872]
      - [5324.04, 35.4936]
      - [9464.96, 9.46496]
      - [9464.96, 47.3248]
  - path: rig.plant.magnet_kv
    values: [[6.0e-4, 7.2e-4, 6.1e-4, 7.8e-4], [7.22e-4, 7.22e-4, 7.22e-4, 7.22e-4]]
figure_metric: torsion.rms_deviation
