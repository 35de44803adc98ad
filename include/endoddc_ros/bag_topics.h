// The topic names of endoddc's bags and launch files, in one place: the synthetic bags are written
// on them, launch/endoddc.launch subscribes to them by default, and endoddc_evaluate_bag reads them
// unless told otherwise.
#pragma once

#include <string>

namespace endoddc_ros {

struct BagTopics {
  std::string colour = "/rgb/image_rect_color";
  std::string camera_info = "/rgb/camera_info";
  std::string sparse_image = "/sparse_depth/image_rect";  ///< registered sparse depth (32FC1 m or 16UC1 mm)
  std::string sparse_points = "/sparse_points";           ///< the ToF-like cloud, in its own frame
  std::string ground_truth = "/ground_truth/depth";       ///< 32FC1 m or 16UC1 mm
};

}  // namespace endoddc_ros
