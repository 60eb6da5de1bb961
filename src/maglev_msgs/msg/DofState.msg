# Estimated state of a set of coordinates (the controlled DOFs, or the corner gaps).
std_msgs/Header header
uint64 sample
string[] names           # e.g. heave, roll, pitch, torsion; or gap_1..gap_4
float64[] position       # m (heave, gaps; positive = gap opening, downward) or rad
float64[] velocity       # m/s or rad/s, same order as names
