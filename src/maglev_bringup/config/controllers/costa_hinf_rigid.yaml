# H2/Hinf output feedback of seed 001 (sec. 5.7, eq. 5.48) on the rigid-body model: one
# G_c(s) per DOF (heave, roll, pitch) on the measured positions only (no accelerometers),
# Tustin-discretised at the control rate, with the min-max allocation of sec. 3.3.2; torsion
# not controlled.  The seed does not print K_c: gain_rule max_phase_margin (the default) lets
# each hinf_node choose the K_c of maximum phase margin of K_c G_c / (I s^2) for its inertia
# (28.7 deg at 130 rad/s; maglev_controllers.hinf).
name: costa_hinf_rigid
dofs: [heave, roll, pitch]
controllers:
  heave: {type: hinf, inertia: 97.6,   gain_rule: max_phase_margin}
  roll:  {type: hinf, inertia: 5.9156, gain_rule: max_phase_margin}
  pitch: {type: hinf, inertia: 7.9287, gain_rule: max_phase_margin}
allocation:
  type: min_max
  magnet_lateral: 0.1575
  magnet_longitudinal: 0.2565
  magnet_kv: [6.0e-4, 7.2e-4, 6.1e-4, 7.8e-4]
  max_volts: 5.0
  negative_force: clamp
