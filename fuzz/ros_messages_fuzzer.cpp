// libFuzzer target for the ROS message conversions the nodelet's callbacks run (Image, CameraInfo,
// PointCloud2 and whole frames); the decoding and the judgement live in ros_messages_harness.cpp,
// which the corpus replay test runs too.
#include <cstddef>
#include <cstdint>

#include <torch/torch.h>

#include "ros_messages_harness.h"

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  // The tensors are small: one intra-op thread keeps a run on the one core it is given.
  torch::set_num_threads(1);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  endoddc_fuzz::convert_fuzzed_messages(data, size);
  return 0;
}
