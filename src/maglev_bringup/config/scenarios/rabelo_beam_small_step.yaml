# Seed 000 tuning 3 on the nonlinear beam (eqs. 5.2-5.4), small signal: held at 0.001 rad,
# a +0.0001 rad reference step at 1 s.  1 kHz, Hall sensor model.
# The seed's linear loop: M_p 10.6 %, T_r 0.036 s, T_s 0.86 s (sec. 7.3.5).
name: rabelo_beam_small_step
rig: rabelo_beam
controllers: rabelo_beam_pid_3
duration_s: 4.0
control_rate_hz: 1000.0
sensors: ideal
noise_seed: 1
initial:
  pitch: 0.001
references:
  pitch: [{time_s: 1.0, value: 0.0011}]
metrics:
  reference_step: {signal: pitch, time_s: 1.0, rise_limits: [0.1, 0.9]}   # the seed: MATLAB stepinfo, 10-90 %
