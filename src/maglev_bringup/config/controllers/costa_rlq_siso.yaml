# SISO RLQ of seed 001 (sec. 5.6, eqs. 5.44-5.47, sec. 3.3.4): four independent corner
# controllers, each on its measured corner gap and corner velocity with the corner model
# (M/4) z'' = (M/4) g - F_i, and pass-through allocation (controller i drives magnet i).
# Gains designed at start-up by python-control's lqr: 1/rho = 13300, double zero at -32,
# M/4 = 24.4 kg (erratum 1: the printed gains need M = 97.6 kg).
name: costa_rlq_siso
dofs: [gap_1, gap_2, gap_3, gap_4]
controllers:
  gap_1: {type: rlq, inertia: 24.4, auxiliary_zero: -32.0, inverse_rho: 13300.0}
  gap_2: {type: rlq, inertia: 24.4, auxiliary_zero: -32.0, inverse_rho: 13300.0}
  gap_3: {type: rlq, inertia: 24.4, auxiliary_zero: -32.0, inverse_rho: 13300.0}
  gap_4: {type: rlq, inertia: 24.4, auxiliary_zero: -32.0, inverse_rho: 13300.0}
allocation:
  type: pass_through
  magnet_kv: [6.0e-4, 7.2e-4, 6.1e-4, 7.8e-4]
  max_volts: 5.0
  negative_force: clamp
