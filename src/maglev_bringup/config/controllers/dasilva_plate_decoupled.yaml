# The fix seed 003 names (sec. 7.2, 8) but did not build (docs/seeds/003_dasilva_plate.md sec. 2, 6): the three point gaps
# to heave, roll and pitch (q = T^-1 g in the measurement), one lead per coordinate, and the
# efforts back to point forces F = T^-T [F_z, M_phi, M_theta] with the inverse force law at the
# measured gaps (allocation exact_inverse on the rig's geometry and k), which leaves each
# coordinate a pure inertia.  Each lead is designed on its coordinate's inertia
# (maglev_controllers.lead.design_modal_lead) for the three closed-loop poles of the seed's point
# loop at K = -370 (the ~250 ms design of sec. 6.3): about -15.1, -48.9 and -84.9 rad/s.
# Design inertias: M = 0.075 kg and I = M a^2 / 24 (a = 0.3 m), as the rig.
name: dasilva_plate_decoupled
dofs: [heave, roll, pitch]
controllers:
  heave:
    type: lead
    design: modal
    inertia: 0.075            # kg
    seed_point_gain: -370.0
  roll: &tilt
    type: lead
    design: modal
    inertia: 2.8125e-4        # kg m^2 = 0.075 x 0.3^2 / 24
    seed_point_gain: -370.0
  pitch: *tilt
allocation:
  type: exact_inverse
  max_volts: 5.0
