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
  <depend>std_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
  <depend>yaml-cpp</depend>
  <depend>nlohmann-json-dev</depend>
  <depend>libhdf5-dev</depend>
  <depend>libopencv-dev</depend>
  <test_depend>gtest</test_depend>
</package>
