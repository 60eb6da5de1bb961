# Seed 000 tuning 1 (Table 7): parallel PID on the error in Hall-sensor volts, H = 23.57 V/rad,
# K_p 0.44, K_i 0.91, K_d 0.052.  Derivative on the measurement, filtered at w_d = 1000 rad/s
# (the seed's derivative is ideal), conditional-integration anti-windup, unipolar 0..12 V driver
# (the seed has no limits), bias = the equilibrium voltage R i0 at the linearisation angle.
name: rabelo_beam_pid_1
dofs: [pitch]
controllers:
  pitch:
    type: pid
    kp: 0.44
    ki: 0.91
    kd: 0.052
    sensor_gain: 23.57
    derivative_cutoff_rad_s: 1000.0
    min_volts: 0.0
    max_volts: 12.0
    mass: 0.15
    magnet_arm: 0.23
    cm_offset: 0.014
    beam_inertia: 0.967
    force_constant: 3.0e-7
    coil_resistance: 1.6
    coil_inductance: 0.96e-3
    gravity: 9.81
    equilibrium_angle: 0.001
allocation:
  type: direct
  max_volts: 12.0
  safe_volts: [0.0]
