# Output of one per-DOF controller for one sample.
std_msgs/Header header
uint64 sample
string dof               # heave, roll, pitch, torsion, or gap_1..gap_4 (SISO corners)
float64 effort           # N (heave, corner) or N*m (roll, pitch, torsion)
float64 reference        # m or rad
float64 error            # reference - measured position, m or rad
