# Seed 001's vehicle under the non-rigid RLQ set with the sensor models on, levitating at
# 5 mm from the start, loaded with a payload at 1 s (added mass, default 0 kg: the sweeps set
# it).  The base of the robustness sweeps (config/sweeps/costa_robustness*.yaml): how much
# plant k_v error and payload the design tolerates.  The allocation keeps the controller
# set's Table C.4 k_v, so with a k_v error the loop starts with a force error of that
# fraction of the weight, which the integrators must take up before the payload comes.
# Heave RMS as Table 6.1's (500 points every 8.2 ms) from the payload on.
name: costa_payload_step
rig: costa_vehicle
controllers: costa_rlq_nonrigid
duration_s: 4.0
control_rate_hz: 1000.0
sensors: modelled
noise_seed: 1
initial:
  heave: 5.0e-3
disturbances:
  added_mass: [{time_s: 1.0, value_kg: 0.0}]
metrics:
  disturbance: {signal: heave, time_s: 1.0}
  rms: {time_s: 1.0}
