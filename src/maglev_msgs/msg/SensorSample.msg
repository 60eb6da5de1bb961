# One sample of raw analogue sensor outputs, as an A/D converter delivers them.
# This topic is the hardware boundary: a real-hardware driver publishes it unchanged.
std_msgs/Header header   # stamp: time of the sample; frame_id: frame of the sensors
uint64 sample            # control sample index k (0 at the first sample of a run)
string[] channel_ids     # one id per channel, e.g. gap_1..gap_4, accel_1..accel_4
float64[] volts          # V, one value per channel_ids entry
