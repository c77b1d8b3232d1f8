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

# The object's orientation (object frame in header.frame_id), from a rigid-body fit of three or
# more visible markers not on one line; identity when orientation_valid is false.
geometry_msgs/Quaternion orientation

# True when the visible markers fixed the orientation (never guessed from fewer).
bool orientation_valid

# Row-major 6x6 covariance of (x, y, z, rx, ry, rz), m and rad (the rotation as a small rotation
# vector in header.frame_id), as geometry_msgs/PoseWithCovariance orders it; NaN unless
# orientation_valid.
float64[36] pose_covariance
