<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sarcos_sim</name>
  <version>0.1.0</version>
  <description>Simulated Sarcos Dextrous Arm cell: joint servo, hand, scripted object motion; publishes joint states and object ground truth.</description>
  <maintainer email="geograsp@example.com">geograsp team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>grasp_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>geograsp_core</exec_depend>
  <exec_depend>geograsp_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
