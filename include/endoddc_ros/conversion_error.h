// The error of a ROS message the nodelet cannot use (wrong encoding, size, values, missing TF):
// the frame is dropped with a throttled warning naming the problem, the node goes on.
#pragma once

#include <stdexcept>
#include <string>

namespace endoddc_ros {

class ConversionError : public std::runtime_error {
 public:
  explicit ConversionError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace endoddc_ros
