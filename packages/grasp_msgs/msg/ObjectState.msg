# Kinematic state of the object: ground truth from the simulator (/sim/object_truth).

# header.stamp: time of the state; header.frame_id: "base" (robot base frame, z up).
std_msgs/Header header

# Publisher's message counter, +1 per message.
uint64 sequence

# Object centre position in metres, velocity in m/s, acceleration in m/s^2, all in the header frame.
geometry_msgs/Point position
geometry_msgs/Vector3 velocity
geometry_msgs/Vector3 acceleration

# Object orientation in the header frame (unit quaternion).
geometry_msgs/Quaternion orientation

# True while the object follows its scripted motion; false once it is held by the hand or falls free.
bool scripted
