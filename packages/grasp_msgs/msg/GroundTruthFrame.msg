# The simulator's exact state at every physics step since the previous frame (/sim/ground_truth), for the
# simulated sensors (OPTOTRAK bridge, IR node). One frame per lockstep barrier step.
# Flat arrays, one row per step (a message of a few objects, not of a few per step: cheap to build and read).
# header.stamp: simulated time of the newest step (steps[-1] * step_period_ns of /sim/lockstep);
# header.frame_id: the frame of the object poses ("base").
std_msgs/Header header
# The barrier step this frame prepares: a follower answers for it (stamped with its time) once it has read
# the frame. The frame may come before that step (by the followers' lead, LockstepParticipant.lead_ns):
# its steps then end at barrier_step - lead.
uint64 barrier_step
# Physics steps since the start, oldest first, consecutive.
uint64[] steps
# Arm joints per step, and their positions in rad: len(steps) x joint_count, row-major, in the order of
# sensor_msgs/JointState's first joint_count names (sarcos_joint_1 .. sarcos_joint_7).
uint32 joint_count
float64[] joint_positions
# Object pose per step in header.frame_id: len(steps) x 7, row-major: the centre x, y, z in m, then the
# orientation as a unit quaternion qx, qy, qz, qw.
float64[] object_poses
