# Seed 002 discrete state feedback with integral tracking and a full-order observer at
# T = 0.01 s (eqs. 18-24): poles z = 0.9199 +- 0.0774j, 0, 0; observer 0.46 +- 0.0387j, 0.
# Gains computed at start-up by Ackermann's formula on the ZOH model.
# linearisation: exact -- a21 = 2 g/x0, the derivative of eq. 10: the redesign on the correct
# model (F = [-268.14, -7.4552, 1.2651], f_a = -8.2328, L = [1.3861, 44.91, 32.22])
name: mota_ball_redesign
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
    linearisation: exact
    min_volts: 0.0              # assumed unipolar driver, 0..12 V
    max_volts: 12.0
allocation:
  type: direct
  max_volts: 12.0
  safe_volts: [0.0]
