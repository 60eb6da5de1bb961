# Seed 000's headline step, to 0.028 rad (abstract, sec. 7.3.5), on the nonlinear beam with
# tuning 3 and the unipolar driver: far outside the small-signal range of the linear design.
name: rabelo_beam_headline_step
rig: rabelo_beam
controllers: rabelo_beam_pid_3
duration_s: 4.0
control_rate_hz: 1000.0
sensors: ideal
noise_seed: 1
initial:
  pitch: 0.001
references:
  pitch: [{time_s: 1.0, value: 0.028}]
metrics:
  reference_step: {signal: pitch, time_s: 1.0, rise_limits: [0.1, 0.9]}   # the seed: MATLAB stepinfo, 10-90 %
