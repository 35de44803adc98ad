// The ROS message conversions the nodelet's callbacks run, driven by arbitrary bytes: the bytes
// decode into an Image, a CameraInfo, a PointCloud2 or a whole synchronised frame, with any
// encoding string, size, step, byte-order flag, field layout, calibration, stamp and data length,
// and the conversion's answer is judged.
//
// A ConversionError is the expected answer to a bad message. Any other exception, a crash, a
// sanitizer report, or an accepted message whose result breaks the conversion's contract (a shape
// other than the message's, a pixel or point other than the bytes say, a negative or non-finite
// sparse depth, a frame whose stamps or sizes the checks should have refused) is a finding: it is
// printed and the process aborts, so libFuzzer keeps the input and a replaying test fails.
//
// Compiled into the libFuzzer target (fuzz/ros_messages_fuzzer.cpp, clang with sanitizers) and
// into the corpus replay test (test/ros/ros_messages_corpus_test.cpp, the project's compiler).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace endoddc_fuzz {

/// What an input exercises, picked by its first byte.
enum class MessageKind : uint8_t {
  kColourImage,       ///< colour_from_image
  kSparseImage,       ///< sparse_depth_mm_from_image
  kCameraInfo,        ///< intrinsics_from_camera_info
  kPointCloud,        ///< points_mm_from_cloud (any transform)
  kSparseImageFrame,  ///< frame_from_sparse_image: what on_sparse_image runs
  kSparseCloudFrame,  ///< points_mm_from_cloud + frame_from_sparse_points: what on_sparse_cloud runs
};
inline constexpr int kMessageKinds = 6;

const char* message_kind_name(MessageKind kind);

/// The kind an input decodes to (an empty input is a colour image).
MessageKind message_kind_of(const uint8_t* data, size_t size);

struct ConversionOutcome {
  MessageKind kind = MessageKind::kColourImage;
  bool accepted = false;  ///< false: a ConversionError
  std::string rejection;  ///< its what()
};

/// Decodes `data`, runs the conversion and checks the result; aborts on a finding.
ConversionOutcome convert_fuzzed_messages(const uint8_t* data, size_t size);

}  // namespace endoddc_fuzz
