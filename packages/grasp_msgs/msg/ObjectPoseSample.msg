# The tracked object's centre estimated from one OPTOTRAK sample.

# Time of the OPTOTRAK sample this estimate comes from.
builtin_interfaces/Time stamp

# Object (ball) centre, in metres, in the frame of the enclosing header.frame_id.
# NaN in every coordinate when valid is false.
geometry_msgs/Point position

# True when enough markers were visible to locate the centre.
bool valid

# Number of markers used for this estimate.
uint8 visible_markers

# Row-major 3x3 covariance of position, in m^2 (from the marker noise and geometry).
float64[9] position_covariance
