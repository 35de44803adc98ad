// endoddc_node: the depth-completion nodelet in a process of its own (no nodelet manager), with
// the node's remappings and private parameters.
#include <nodelet/loader.h>
#include <ros/ros.h>

int main(int argc, char** argv) {
  ros::init(argc, argv, "endoddc");
  nodelet::Loader loader;
  const nodelet::M_string remappings(ros::names::getRemappings());
  const nodelet::V_string my_argv(argv + 1, argv + argc);
  if (!loader.load(ros::this_node::getName(), "endoddc/depth_completion", remappings, my_argv)) {
    ROS_FATAL("endoddc_node: the nodelet endoddc/depth_completion failed to load (see the message above)");
    return 1;
  }
  ros::spin();
  return 0;
}
