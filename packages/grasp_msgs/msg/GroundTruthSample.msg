# The simulator's exact state at one physics step, as the simulated sensors read it.

# Simulated time of the step, and the step itself (physics steps since the start).
builtin_interfaces/Time stamp
uint64 step

# Arm joint positions in radians, in the order of sensor_msgs/JointState's first seven names
# (sarcos_joint_1 .. sarcos_joint_7).
float64[] joint_position

# Object pose in the header frame of the enclosing GroundTruthFrame: position of its centre in metres,
# orientation as a unit quaternion.
geometry_msgs/Pose object_pose
