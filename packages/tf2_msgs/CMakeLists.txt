cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

# ROS's tf2_msgs/msg/TFMessage (the message of /tf and /tf_static), built here because no wheel of
# tf2_msgs exists for this install; the definition is the upstream one, so that every ROS tool
# (Foxglove, rosbags, ros2 bag) reads it as the standard type.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
