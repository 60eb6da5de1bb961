# How far a recorder holds the lockstep's samples: flow control between the recorder and the plant.
# The plant publishes sample k only while k - complete_through <= its record_window, so a recorder
# that falls behind holds the loop back instead of losing samples.
std_msgs/Header header
int64 complete_through   # highest k such that samples 0..k of every recorded topic are held; -1: none yet
