cmake_minimum_required(VERSION 3.8)
project(grasp_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/IrSample.msg"
  "msg/IrProximity.msg"
  "msg/MarkerSample.msg"
  "msg/OptotrakFrame.msg"
  "msg/ObjectPoseSample.msg"
  "msg/ObjectPoseFrame.msg"
  "msg/ObjectState.msg"
  "msg/GraspStatus.msg"
  "msg/ControllerDiagnostics.msg"
  "msg/HandCommand.msg"
  "msg/SimStatus.msg"
  "msg/GroundTruthFrame.msg"
  "msg/LockstepParticipant.msg"
  "msg/LockstepConfig.msg"
  "msg/LockstepAck.msg"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
