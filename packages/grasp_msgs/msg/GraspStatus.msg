# State of the grasping task (thesis 3.3 state machine) and its result.
# Published on every transition and periodically (latched: transient local).

# State-machine states.
uint8 STATE_SENSOR_INIT=0
uint8 STATE_HOME=1
uint8 STATE_JOINT_TRACKING=2
uint8 STATE_CARTESIAN_TRACKING=3
uint8 STATE_DYNAMIC_GRASP=4
uint8 STATE_CLOSING_HAND=5
uint8 STATE_CARRY_HOME=6
uint8 STATE_END=7
uint8 STATE_HOLD=8
uint8 STATE_TARGET_LOST=9
uint8 STATE_IK_FAILURE=10
uint8 STATE_OVERRUN_ABORT=11
uint8 STATE_ESTOP=12

# Results.
uint8 RESULT_PENDING=0
uint8 RESULT_SUCCESS=1
uint8 RESULT_FAILED=2
uint8 RESULT_ABORTED=3

# header.stamp: controller time of this status; header.frame_id: unused (empty).
std_msgs/Header header

# Current state (one of STATE_*) and its name, e.g. "DYNAMIC_GRASP".
uint8 state
string state_name

# State before the last transition (STATE_*), and why that transition happened.
uint8 previous_state
string reason

# Number of transitions so far.
uint32 transitions

# Task result (one of RESULT_*).
uint8 result

# Contact: when the hand closed on the object, in seconds since the task started (NaN before contact),
# and the mismatch between object and grasp point at that instant: Euclidean norms of the
# position (m), velocity (m/s) and acceleration (m/s^2) differences. NaN before contact.
float64 contact_time
float64 position_error
float64 velocity_error
float64 acceleration_error

# For a body grasped at its grasp frame (a bar, a box, a bottle): the angle (rad) between the hand's
# grasp-point frame and the grasp frame, and the norm of their angular velocity difference (rad/s), at
# the same instant. NaN before contact and for a body without one (a ball).
float64 orientation_error
float64 angular_velocity_error
