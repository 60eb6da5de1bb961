# The robustness study of costa_robustness.yaml on 6 points (under a minute on two cores):
# the non-rigid RLQ set with the plant's k_v at 0.7, 1.0 and 1.3 times Table C.4 (the
# allocation keeps Table C.4), unloaded and with a 30 kg payload at 1 s.
name: costa_robustness_small
description: non-rigid RLQ, plant k_v x0.7-1.3 and a 0 or 30 kg payload (6 points)
scenario: costa_payload_step
grid:
  - {path: rig.plant.magnet_kv, scale: [0.7, 1.0, 1.3]}
  - {path: 'disturbances.added_mass[0].value_kg', values: [0.0, 30.0]}
figure_metric: heave.rms_deviation
