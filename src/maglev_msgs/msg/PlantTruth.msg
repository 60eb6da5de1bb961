# Ground truth of the simulated plant, for analysis only (no controller may subscribe).
std_msgs/Header header
uint64 sample
string[] dof_names          # e.g. heave, roll, pitch, torsion
float64[] dof_position      # m or rad
float64[] dof_velocity      # m/s or rad/s
float64[] magnet_gaps       # m, at each magnet
float64[] sensor_gaps       # m, true gap at each gap sensor (before any sensor offset)
float64[] sensor_accelerations  # m/s^2 at each accelerometer, positive downward
float64[] coil_volts        # V applied during the step that ends at this sample
float64[] magnet_forces     # N, attractive force of each magnet
float64[] coil_currents     # A, each coil (static power stage: v / k_pot)
bool[] at_stop              # magnet resting on its mechanical stop
float64 added_mass          # kg, disturbance mass currently on the body
