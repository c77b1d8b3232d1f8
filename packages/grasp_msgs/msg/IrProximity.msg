# A frame of fingertip IR proximity readings: several consecutive samples of all sensors.
# The sensors sample at 1/sample_period; samples are batched into one message to keep the
# per-message middleware cost off the 1 kHz sample rate (see README, "CPU budget").

# header.stamp: time of the newest sample (samples[-1].stamp); header.frame_id: the hand
# frame the sensor frames hang from ("dh_frame_7", the arm's last DH frame).
std_msgs/Header header

# Publisher's message counter, starting at 0 and increasing by 1 per message: a gap means a loss.
uint64 sequence

# Identifier of each sensor, e.g. "finger1_pad". Its URDF frame is "<id>_ir"; the sensor axis is +z of that frame.
string[] sensor_ids

# Working range along the sensor axis, in metres (thesis 4.1: 0.005 to 0.100).
float32 min_range
float32 max_range

# Nominal interval between consecutive samples, in seconds (0.001 for 1 kHz).
float64 sample_period

# Consecutive samples, oldest first.
IrSample[] samples
