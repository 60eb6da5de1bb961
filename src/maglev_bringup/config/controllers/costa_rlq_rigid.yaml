# Rigid-body (3-DOF) RLQ of seed 001 (sec. 5.4-5.5) with the min-max force allocation of
# sec. 3.3.2: heave, roll and pitch are controlled, torsion is not (the seed's Fig. 6.1 case,
# unstable on the prototype because the body twists).
name: costa_rlq_rigid
dofs: [heave, roll, pitch]
controllers:
  heave: {type: rlq, inertia: 97.6,   auxiliary_zero: -32.0, inverse_rho: 184000.0}
  roll:  {type: rlq, inertia: 5.9156, auxiliary_zero: -32.0, inverse_rho: 700.0}
  pitch: {type: rlq, inertia: 7.9287, auxiliary_zero: -32.0, inverse_rho: 1340.0}
allocation:
  type: min_max
  magnet_lateral: 0.1575
  magnet_longitudinal: 0.2565
  magnet_kv: [6.0e-4, 7.2e-4, 6.1e-4, 7.8e-4]
  max_volts: 5.0
  negative_force: clamp
