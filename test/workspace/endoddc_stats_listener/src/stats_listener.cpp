// Waits for N frames of dense depth and of endoddc/CompletionStats (with the same stamps), prints
// one line per stats message, and exits 0; exits 1 when they do not come within the timeout.
//   stats_listener [N] [timeout_s]     topics: dense_depth/image_rect, endoddc/stats
#include <cstdlib>
#include <set>

#include <endoddc/CompletionStats.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>

int main(int argc, char** argv) {
  ros::init(argc, argv, "stats_listener");
  const size_t wanted = argc > 1 ? std::strtoul(argv[1], nullptr, 10) : 3;
  const double timeout_s = argc > 2 ? std::strtod(argv[2], nullptr) : 120.0;
  ros::NodeHandle nh;
  std::set<ros::Time> depth_stamps, stats_stamps;
  const auto depth = nh.subscribe<sensor_msgs::Image>("dense_depth/image_rect", 10, [&](const sensor_msgs::ImageConstPtr& m) {
    if (m->width > 0 && m->height > 0) depth_stamps.insert(m->header.stamp);
  });
  const auto stats = nh.subscribe<endoddc::CompletionStats>("endoddc/stats", 10, [&](const endoddc::CompletionStatsConstPtr& m) {
    stats_stamps.insert(m->header.stamp);
    ROS_INFO("stats: stamp %.3f, %u sparse points, %.1f ms, device %s", m->header.stamp.toSec(), m->sparse_points,
             m->latency_total_ms, m->device.c_str());
  });
  const auto end = ros::WallTime::now() + ros::WallDuration(timeout_s);
  while (ros::ok() && ros::WallTime::now() < end) {
    ros::spinOnce();
    size_t both = 0;
    for (const auto& t : stats_stamps) both += depth_stamps.count(t);
    if (both >= wanted) {
      ROS_INFO("%zu frames of depth and stats", both);
      return 0;
    }
    ros::WallDuration(0.05).sleep();
  }
  ROS_ERROR("only %zu depth images and %zu stats messages in %.0f s", depth_stamps.size(), stats_stamps.size(), timeout_s);
  return 1;
}
