# A frame of OPTOTRAK marker samples (several consecutive samples, oldest first).

# header.stamp: time of the newest sample; header.frame_id: the measurement frame
# ("base" when the tracker is registered to the robot base, "optotrak" otherwise).
std_msgs/Header header

# Publisher's message counter, +1 per message.
uint64 sequence

# Identifier of each marker, e.g. "stick_near", "stick_far".
string[] marker_ids

# Nominal interval between consecutive samples, in seconds (0.001 for 1 kHz).
float64 sample_period

# Consecutive samples of all markers, oldest first.
MarkerSample[] samples
