# How much plant k_v error and payload the non-rigid RLQ set of seed 001 tolerates: the
# plant's magnet constants at 0.7-1.3 times Table C.4 (the allocation keeps Table C.4, so
# the force it asks for is off by the same factor) and a payload of 0-30 kg placed at 1 s
# on the 97.6 kg vehicle, sensor models on.  Results and figure: docs/sweeps.md.
name: costa_robustness
description: non-rigid RLQ, plant k_v x0.7-1.3 and a 0-30 kg payload (49 points)
scenario: costa_payload_step
grid:
  - {path: rig.plant.magnet_kv, scale: [0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3]}
  - {path: 'disturbances.added_mass[0].value_kg', values: [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0]}
figure_metric: heave.rms_deviation
