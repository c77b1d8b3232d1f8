"""The graph's topic names, in one place.

Names are relative: a node resolves them in its namespace (``--ros-args -r __ns:=/cell1``) and
through its remappings, so a whole graph can run under a namespace or with renamed topics. In the
default namespace ``JOINT_STATES`` is ``/joint_states``. ``CLOCK`` is the exception: absolute, as
ROS tools with ``use_sim_time`` expect it (``run.py --namespace`` leaves it global).
"""

from __future__ import annotations

# simulator (sarcos_sim)
CLOCK = "/clock"  # absolute, as ROS tools with use_sim_time expect it in any namespace
JOINT_STATES = "joint_states"
OBJECT_TRUTH = "sim/object_truth"
GROUND_TRUTH = "sim/ground_truth"
SIM_STATUS = "sim/status"
SIM_START = "sim/start"
LOCKSTEP = "sim/lockstep"
LOCKSTEP_PARTICIPANTS = "lockstep/participants"
ROBOT_DESCRIPTION = "robot_description"  # the URDF the simulator loaded (std_msgs/String, latched)
TF = "tf"  # tf2_msgs/TFMessage: the moving joints, the object
TF_STATIC = "tf_static"  # tf2_msgs/TFMessage: the fixed joints (latched)
SIM_SCENE = "sim/scene"  # visualization_msgs/MarkerArray: the true object (latched)

# sensors
OPTOTRAK_MARKERS = "optotrak/markers"
OPTOTRAK_POSE = "optotrak/object_pose"
IR_PROXIMITY = "ir/proximity"
IR_POSE = "ir/object_pose"
# geometry_msgs/PoseStamped: the object's pose from a lab's own motion-capture driver, read by the
# controller instead of OPTOTRAK_POSE with object_pose_input: pose_stamped
OBJECT_POSE = "object/pose"
OPTOTRAK_SCENE = "optotrak/scene"  # visualization_msgs/MarkerArray: the markers seen
IR_SCENE = "ir/scene"  # visualization_msgs/MarkerArray: the rays, coloured by voltage

# controller
JOINT_COMMAND = "sarcos/joint_command"
HAND_COMMAND = "sarcos/hand_command"
DESIRED_POSE = "controller/desired_pose"
DIAGNOSTICS = "controller/diagnostics"
GRASP_STATUS = "grasp/status"
CONTROLLER_SCENE = (  # visualization_msgs/MarkerArray: estimate, surface, desired pose
    "controller/scene"
)

# recorder
RECORDER_PROGRESS = "recorder/progress"

# operator / safety
ESTOP = "estop"


def qualified(namespace: str, name: str) -> str:
    """Return node ``name`` fully qualified in ``namespace`` (root: "/" or ""); absolute: as is."""
    return name if name.startswith("/") else namespace.rstrip("/") + "/" + name
