# Control-loop and estimator diagnostics of the geograsp controller.

# header.stamp: end of the last control cycle; header.frame_id: frame of the estimator state ("base").
std_msgs/Header header

# Publisher's message counter, +1 per message.
uint64 sequence

# Loop timing, in seconds: configured period, compute time of the last cycle, and
# median and maximum compute time since the previous diagnostics message.
float64 period
float64 cycle_time
float64 cycle_time_median
float64 cycle_time_max

# Cycles run and cycles whose compute exceeded the period, since start.
uint64 cycles
uint64 overruns

# Estimator (Kalman filter) state of the object in the header frame:
# position (m), velocity (m/s), acceleration (m/s^2), row-major 3x3 position covariance (m^2).
bool estimator_valid
geometry_msgs/Point object_position
geometry_msgs/Vector3 object_velocity
geometry_msgs/Vector3 object_acceleration
float64[9] object_position_covariance

# Seconds since the last valid OPTOTRAK sample (inf before the first one).
float64 time_since_measurement

# The middleware's watchdogs on /optotrak/object_pose (liveliness lease and deadline, see the README's
# QoS column): a live bridge is known, and how many times its 50 ms deadline between messages was missed.
bool tracker_alive
uint64 tracker_deadline_misses

# Controller in use (e.g. "geometric-quintic") and its gains: gain_values[i] is gain_names[i],
# in the units of the polynomial coefficient it is (m^(1-n) for kappa_n).
string controller_name
string[] gain_names
float64[] gain_values

# Sensor inputs refused since start (garbage, stale or future stamps, missing-marker values, bad joint
# states): the total, and per reason (rejection_counts[i] counts rejection_reasons[i]).
uint64 inputs_rejected
string[] rejection_reasons
uint64[] rejection_counts
