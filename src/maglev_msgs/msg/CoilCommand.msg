# Voltage command per coil at the power-stage input. This topic is the hardware boundary.
std_msgs/Header header
uint64 sample            # the sample these commands answer
float64[] volts          # V, magnitude 0..v_max per coil (seed 001's D/A writes 0..-5 V into an inverting stage)
bool safe_state          # true: a fallback sent because the allocation lost an input, not a control answer
