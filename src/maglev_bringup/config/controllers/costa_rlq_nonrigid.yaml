# Non-rigid (4-DOF) RLQ of seed 001 (sec. 5.4-5.6) with the exact-inverse allocation (3.41).
# Each controller's gains are designed at start-up by python-control's lqr from
# inertia, auxiliary_zero and inverse_rho (root-square locus, Q = C^T C).
name: costa_rlq_nonrigid
dofs: [heave, roll, pitch, torsion]
controllers:
  heave:   {type: rlq, inertia: 97.6,   auxiliary_zero: -32.0, inverse_rho: 184000.0}
  roll:    {type: rlq, inertia: 5.9156, auxiliary_zero: -32.0, inverse_rho: 700.0}
  pitch:   {type: rlq, inertia: 7.9287, auxiliary_zero: -32.0, inverse_rho: 1340.0}  # I_yy (erratum 2)
  torsion: {type: rlq, inertia: 5.9156, auxiliary_zero: -40.0, inverse_rho: 1800.0}
allocation:
  type: exact_inverse
  magnet_lateral: 0.1575
  magnet_longitudinal: 0.2565
  magnet_kv: [6.0e-4, 7.2e-4, 6.1e-4, 7.8e-4]
  max_volts: 5.0
  negative_force: clamp
