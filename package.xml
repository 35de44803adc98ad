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

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
  <depend>roscpp</depend>
  <depend>nodelet</depend>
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
  <depend>yaml-cpp</depend>
  <depend>nlohmann-json-dev</depend>
  <depend>libhdf5-dev</depend>
  <depend>libopencv-dev</depend>
  <depend>libpcl-all-dev</depend>
  <exec_depend>depth_image_proc</exec_depend>
  <exec_depend>rviz</exec_depend>
  <test_depend>gtest</test_depend>
  <test_depend>rostest</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
