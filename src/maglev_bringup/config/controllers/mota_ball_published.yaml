# Seed 002 discrete state feedback with integral tracking and a full-order observer at
# T = 0.01 s (eqs. 18-24): poles z = 0.9199 +- 0.0774j, 0, 0; observer 0.46 +- 0.0387j, 0.
# Gains computed at start-up by Ackermann's formula on the ZOH model.
# linearisation: printed -- the seed's eq. 14 (a21 = g/x0, the erratum): reproduces its published
# f_a = -8.2877, F = [-191.01, -7.0467, 1.2416], L = [1.3056, 32.04, 26.63]
name: mota_ball_published
dofs: [heave]
controllers:
  heave:
    type: state_feedback
    mass: 0.04
    force_constant: 1.0e-4
    coil_resistance: 1.2
    coil_inductance: 0.01
    gravity: 9.81
    equilibrium_gap: 0.012
    linearisation: printed
    min_volts: 0.0              # assumed unipolar driver, 0..12 V
    max_volts: 12.0
allocation:
  type: direct
  max_volts: 12.0
  safe_volts: [0.0]
