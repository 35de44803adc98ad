<?xml version="1.0"?>
<package format="3">
  <name>endoddc_stats_listener</name>
  <version>0.1.0</version>
  <description>
    A downstream package of endoddc for scripts/check_workspace.sh: it finds endoddc with catkin,
    uses its message endoddc/CompletionStats and waits for a few frames of dense depth and stats.
  </description>
  <maintainer email="maintainers@endoddc.invalid">endoddc maintainers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <depend>roscpp</depend>
  <depend>sensor_msgs</depend>
  <depend>endoddc</depend>
</package>
