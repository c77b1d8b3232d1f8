<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>geograsp_ros</name>
  <version>0.1.0</version>
  <description>What every geograsp node shares: node runtime, parameters, QoS, stamps, topic names, lockstep registration, ground-truth frames.</description>
  <maintainer email="geograsp@example.com">geograsp team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>grasp_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>geograsp_core</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
