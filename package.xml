<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hydraulic_ros</name>
  <version>0.1.0</version>
  <description>Sliding-mode position control of a proportional-valve hydraulic cylinder with LuGre friction
    (Wondimu 2006): plant model, simulator, ROS 2 node graph, identification and model-discrepancy diagnosis.</description>
  <maintainer email="dev@hydraulic-ros.invalid">hydraulic_ros developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- launch/hydraulic_graph.launch.py (ros2 launch hydraulic_ros hydraulic_graph.launch.py) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- numba (pip: numba) compiles the stiff simulator; rosbags (pip: rosbags) reads/writes rosbag2 without ROS;
       threadpoolctl (pip: threadpoolctl) keeps the diagnosis' BLAS on one thread -->
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-threadpoolctl</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
