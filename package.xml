<?xml version="1.0"?>
<package format="3">
  <name>endoddc</name>
  <version>0.1.0</version>
  <description>
    Dense metric depth for endoscopic surgical robots: the EndoDDC depth-completion network
    (PVT backbone, ConvGRU depth and depth-gradient iterations, conditional DDIM refinement, DySPN)
    in the libtorch C++ frontend, with a ROS nodelet, a trainer, a bag evaluator and tests.
  </description>
  <maintainer email="maintainers@endoddc.invalid">endoddc maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <!-- Keys that rosdep's default rules lack or map to packages Debian 12 does not have (libtorch,
       cli11, and the ROS keys on Debian's own ROS) resolve through rosdep/endoddc.yaml. -->
  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <build_export_depend>message_runtime</build_export_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>roscpp</depend>
  <depend>roslib</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>image_transport</depend>
  <depend>message_filters</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_msgs</depend>
  <depend>tf2_sensor_msgs</depend>
  <depend>pcl_conversions</depend>
  <depend>diagnostic_updater</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>rosbag</depend>

  <depend>libtorch</depend>
  <depend>boost</depend>
  <depend>cli11</depend>
  <depend>yaml-cpp</depend>
  <depend>nlohmann-json-dev</depend>
  <depend>libhdf5-dev</depend>
  <depend>libopencv-dev</depend>
  <depend>libpcl-all-dev</depend>

  <!-- launch/: the nodelet manager, the bag player and (replay.launch, rviz:=true) rviz. -->
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>rviz</exec_depend>

  <test_depend>gtest</test_depend>
  <test_depend>rostest</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <!-- The rostest compares the cloud with depth_image_proc's point_cloud_xyz of the same depth. -->
  <test_depend>depth_image_proc</test_depend>
  <!-- The distributed trainer's tests start their ranks with torchrun. -->
  <test_depend>python3-torch</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
