#include "ros_messages_harness.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <limits>
#include <optional>
#include <string>
#include <typeinfo>
#include <vector>

#include <geometry_msgs/TransformStamped.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/PointField.h>
#include <torch/torch.h>

#include "endoddc_ros/cloud_conversions.h"
#include "endoddc_ros/conversion_error.h"
#include "endoddc_ros/frame_input.h"
#include "endoddc_ros/image_conversions.h"
#include "fuzzed_bytes.h"

namespace endoddc_fuzz {
namespace {

using sensor_msgs::PointField;

// Images up to this many pixels a side in the decoders' "small" variants: big enough for odd
// steps and padding, small enough that one input runs in well under a millisecond.
constexpr uint32_t kSmallSide = 64;
// A message's data never exceeds this, whatever its claimed size (claims far beyond it are the
// point: the conversions must refuse them from the data's length).
constexpr uint64_t kMaxDataBytes = 1u << 16;
// A plausible stamp (2023) for the frames' colour image; the others are placed relative to it.
constexpr uint32_t kBaseStampSec = 1700000000u;
constexpr int64_t kNsPerSec = 1000000000;

[[noreturn]] void finding(MessageKind kind, const std::string& what) {
  std::fprintf(stderr, "ros_messages finding (%s): %s\n", message_kind_name(kind), what.c_str());
  std::fflush(stderr);
  std::abort();
}

bool this_host_is_big_endian() {
  const uint16_t probe = 1;
  uint8_t first = 0;
  std::memcpy(&first, &probe, 1);
  return first == 0;
}

// --- decoding ---------------------------------------------------------------------------------

struct EncodingInfo {
  const char* name;
  uint32_t bytes_per_pixel;
};
// Real encodings (the accepted ones first) and near misses of them.
constexpr std::array<EncodingInfo, 24> kEncodings = {{
    {"rgb8", 3},   {"bgr8", 3},   {"mono8", 1},   {"8UC3", 3},       {"8UC1", 1},   {"16UC1", 2},
    {"mono16", 2}, {"32FC1", 4},  {"rgba8", 4},   {"bgra8", 4},      {"rgb16", 6},  {"16SC1", 2},
    {"32FC3", 12}, {"64FC1", 8},  {"8SC1", 1},    {"bayer_rggb8", 1}, {"yuv422", 2}, {"8UC4", 4},
    {"32SC1", 4},  {"RGB8", 3},   {"16uc1", 2},   {"32FC", 4},       {"", 1},       {"mono8 ", 1},
}};
constexpr size_t kFirstDepthEncoding = 5;  // 16UC1: a depth image's zero byte picks it

struct DecodedEncoding {
  std::string name;
  uint32_t bytes_per_pixel;
};

// A known encoding (a colour image starts the list at rgb8, a depth image at 16UC1), one with a
// byte changed, appended or a NUL in it, or arbitrary text.
DecodedEncoding take_encoding(FuzzedBytes& in, size_t first) {
  const uint8_t choice = in.byte();
  if (choice < 0xC0) {
    const auto& known = kEncodings[(choice + first) % kEncodings.size()];
    return {known.name, known.bytes_per_pixel};
  }
  if (choice < 0xE0) {
    const auto& known = kEncodings[(in.byte() + first) % kEncodings.size()];
    std::string name = known.name;
    const uint8_t where = in.byte(), what = in.byte();
    if (choice & 1 || name.empty()) {
      name.push_back(static_cast<char>(what));
    } else {
      name[where % name.size()] = static_cast<char>(what);
    }
    return {name, known.bytes_per_pixel};
  }
  std::string name = in.text(24);
  return {name, 1u + in.byte() % 8u};
}

// Mostly 1..kSmallSide; sometimes 0, just above the small range, the maximum or anything.
uint32_t take_side(FuzzedBytes& in) {
  const uint8_t choice = in.byte();
  if (choice < 0xF0) return 1u + choice % kSmallSide;
  switch (choice & 0x0F) {
    case 0: return 0;
    case 1: return std::numeric_limits<uint32_t>::max();
    case 2: return kSmallSide + 1u + in.byte();
    case 3: return 1u << (in.byte() % 32);
    default: return in.u32();
  }
}

uint32_t saturate_u32(uint64_t value) {
  return static_cast<uint32_t>(std::min<uint64_t>(value, std::numeric_limits<uint32_t>::max()));
}

// A row step or point step: the one that fits `row_bytes` exactly, padded, short, or anything.
uint32_t take_step(FuzzedBytes& in, uint64_t row_bytes) {
  const auto exact = static_cast<uint32_t>(row_bytes);  // wraps as a sender's uint32 arithmetic would
  switch (in.byte() % 8) {
    case 1: return exact + 1u + in.byte();
    case 2: return exact - 1u;
    case 3: return 0;
    case 4: return in.u32();
    case 5: return std::numeric_limits<uint32_t>::max();
    case 6: return saturate_u32(row_bytes * 2);
    case 7: return exact + in.byte() % 4u;
    default: return exact;
  }
}

// A data length around the `needed` bytes the message's header claims, at most kMaxDataBytes.
size_t take_data_length(FuzzedBytes& in, uint64_t needed, uint64_t padded) {
  uint64_t length = needed;
  switch (in.byte() % 8) {
    case 1: length = needed - std::min<uint64_t>(needed, 1u + in.byte()); break;
    case 2: length = needed + in.byte(); break;
    case 3: length = padded; break;
    case 4: length = in.byte(); break;
    case 5: length = in.u32() % (kMaxDataBytes + 1); break;
    case 6: length = 0; break;
    case 7: length = needed + 1; break;
    default: break;
  }
  return static_cast<size_t>(std::min(length, kMaxDataBytes));
}

// The bytes of a message's data: the input's own, one byte repeated, a float's bit pattern
// repeated (NaN, infinities, negatives, the largest float), or a short input pattern repeated.
void fill_data(FuzzedBytes& in, std::vector<uint8_t>& data) {
  static const std::array<float, 10> kSpecialFloats = {
      std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
      -std::numeric_limits<float>::infinity(), -1.0f, -0.0f, 1.5f, std::numeric_limits<float>::max(),
      std::numeric_limits<float>::denorm_min(), 3.0e35f, -std::numeric_limits<float>::min()};
  switch (in.byte() % 4) {
    case 1: std::fill(data.begin(), data.end(), in.byte()); return;
    case 2: {
      std::array<uint8_t, 4> pattern;
      const float value = kSpecialFloats[in.byte() % kSpecialFloats.size()];
      std::memcpy(pattern.data(), &value, 4);
      if (in.byte() & 1) std::reverse(pattern.begin(), pattern.end());
      for (size_t i = 0; i < data.size(); ++i) data[i] = pattern[i % 4];
      return;
    }
    case 3: {
      std::vector<uint8_t> pattern(1u + in.byte() % 16u);
      in.fill(pattern);
      for (size_t i = 0; i < data.size(); ++i) data[i] = pattern[i % pattern.size()];
      return;
    }
    default: in.fill(data); return;
  }
}

double take_double(FuzzedBytes& in) {
  static const std::array<double, 7> kSpecial = {std::numeric_limits<double>::min(),
                                                 std::numeric_limits<double>::denorm_min(),
                                                 std::numeric_limits<double>::max(),
                                                 -0.0,
                                                 1e-300,
                                                 1e300,
                                                 -std::numeric_limits<double>::max()};
  switch (in.byte() % 8) {
    case 1: return std::numeric_limits<double>::quiet_NaN();
    case 2: return std::numeric_limits<double>::infinity();
    case 3: return -std::numeric_limits<double>::infinity();
    case 4: return in.byte();
    case 5: return -static_cast<double>(in.byte());
    case 6: return in.f64_bits();
    case 7: return kSpecial[in.byte() % kSpecial.size()];
    default: return 0.0;
  }
}

// A stamp as a message can carry it: ros::Time's constructor would normalise nsec (and throw when
// that overflows the seconds), a deserialised message is never normalised.
ros::Time raw_time(uint32_t sec, uint32_t nsec) {
  ros::Time t;
  t.sec = sec;
  t.nsec = nsec;
  return t;
}

ros::Time take_raw_time(FuzzedBytes& in) {
  const uint32_t sec = in.u32();
  const uint32_t nsec = in.u32();
  return raw_time(sec, nsec);
}

// Wrapped into what a message's uint32 seconds can hold.
ros::Time time_from_ns(uint64_t ns) {
  return raw_time(static_cast<uint32_t>(ns / kNsPerSec), static_cast<uint32_t>(ns % kNsPerSec));
}

int64_t ns_of(const ros::Time& t) { return static_cast<int64_t>(t.sec) * kNsPerSec + t.nsec; }

// The colour image's stamp: plausible, zero, small, the latest there is, or anything.
ros::Time take_colour_stamp(FuzzedBytes& in) {
  switch (in.byte() % 8) {
    case 1: return take_raw_time(in);  // nsec may be over 1e9: not normalised
    case 2: return ros::Time();
    case 3: return raw_time(std::numeric_limits<uint32_t>::max(), kNsPerSec - 1);
    case 4: return raw_time(in.byte(), 0);
    default: {
      const uint32_t sec = kBaseStampSec + in.byte();
      return raw_time(sec, in.u32() % kNsPerSec);
    }
  }
}

// Another message's stamp, relative to the colour image's: equal, off by milliseconds, nanoseconds
// or seconds (either way), anything, zero, or an unnormalised spelling of the same time.
ros::Time take_related_stamp(FuzzedBytes& in, const ros::Time& colour) {
  const uint8_t choice = in.byte() % 8;
  const uint8_t low = in.byte();
  const uint8_t high = in.byte();
  const auto offset = static_cast<int16_t>(static_cast<uint16_t>(low | (high << 8)));
  // Offsets in unsigned arithmetic: they wrap as the uint32 seconds would, never overflow.
  const auto from_colour = [&colour](int64_t offset_ns) {
    return time_from_ns(static_cast<uint64_t>(ns_of(colour)) + static_cast<uint64_t>(offset_ns));
  };
  switch (choice) {
    case 1: return from_colour(int64_t{offset} * 1000000);
    case 2: return from_colour(offset);
    case 3: return from_colour(int64_t{offset} * kNsPerSec);
    case 4: return take_raw_time(in);
    case 5: return ros::Time();
    case 6:  // the same moment written with nsec >= 1e9
      return raw_time(colour.sec - 1u, colour.nsec + static_cast<uint32_t>(kNsPerSec));
    case 7: return from_colour(static_cast<int64_t>(in.u64() >> 1));
    default: return colour;
  }
}

std::string take_frame_id(FuzzedBytes& in, const std::string& same_as) {
  switch (in.byte() % 4) {
    case 1: return "";
    case 2: return "tof_optical_frame";
    case 3: return in.text(16);
    default: return same_as;
  }
}

// An Image's header fields; its data is sized here and filled later (see decode_* below).
sensor_msgs::Image take_image(FuzzedBytes& in, size_t first_encoding) {
  sensor_msgs::Image image;
  const auto encoding = take_encoding(in, first_encoding);
  image.encoding = encoding.name;
  image.height = take_side(in);
  image.width = take_side(in);
  const uint64_t row_bytes = uint64_t{image.width} * encoding.bytes_per_pixel;
  image.step = take_step(in, row_bytes);
  image.is_bigendian = in.byte();
  const uint64_t rows_before_last = image.height > 0 ? image.height - 1u : 0u;
  const uint64_t needed = image.height > 0 ? uint64_t{image.step} * rows_before_last + row_bytes : 0;
  image.data.resize(take_data_length(in, needed, uint64_t{image.step} * image.height));
  return image;
}

void take_pinhole(sensor_msgs::CameraInfo& info, bool fill_k, bool fill_p) {
  const double f = 0.8 * std::max<uint32_t>(info.width, 1u);
  const double cx = 0.5 * info.width, cy = 0.5 * info.height;
  if (fill_k) info.K = {f, 0, cx, 0, f, cy, 0, 0, 1};
  if (fill_p) info.P = {f, 0, cx, 0, 0, f, cy, 0, 0, 0, 1, 0};
  info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
}

// A CameraInfo for an image of width x height: its own size, a different one or anything; a
// pinhole calibration, K or P alone, one entry changed, or every entry arbitrary.
sensor_msgs::CameraInfo take_camera_info(FuzzedBytes& in, uint32_t width, uint32_t height) {
  sensor_msgs::CameraInfo info;
  switch (in.byte() % 4) {
    case 1:
      info.width = take_side(in);
      info.height = take_side(in);
      break;
    case 2:
      info.width = height;
      info.height = width;
      break;
    case 3:
      info.width = width + 1u;
      info.height = height;
      break;
    default:
      info.width = width;
      info.height = height;
      break;
  }
  static const std::array<const char*, 4> kModels = {"plumb_bob", "rational_polynomial", "equidistant", ""};
  const uint8_t model = in.byte();
  info.distortion_model = model < 0xF0 ? std::string(kModels[model % kModels.size()]) : in.text(24);
  info.D.resize(in.byte() % 16u);
  for (auto& d : info.D) d = take_double(in);
  switch (in.byte() % 8) {
    case 1: take_pinhole(info, true, false); break;
    case 2: take_pinhole(info, false, true); break;
    case 3:
      for (auto& k : info.K) k = take_double(in);
      for (auto& r : info.R) r = take_double(in);
      for (auto& p : info.P) p = take_double(in);
      break;
    case 4:
    case 5: {
      take_pinhole(info, true, true);
      const uint8_t entry = in.byte() % 21u;
      (entry < 9 ? info.K[entry] : info.P[entry - 9]) = take_double(in);
      break;
    }
    case 6:
      take_pinhole(info, true, true);
      info.P[3] = -0.05 * info.P[0];  // a stereo right camera's baseline term Tx
      break;
    case 7: break;  // uncalibrated: K and P all zero
    default: take_pinhole(info, true, true); break;
  }
  auto take_binning = [&in]() -> uint32_t {
    switch (in.byte() % 4) {
      case 1: return 1;
      case 2: return in.byte();
      case 3: return in.u32();
      default: return 0;
    }
  };
  info.binning_x = take_binning();
  info.binning_y = take_binning();
  switch (in.byte() % 4) {
    case 1:
      info.roi.width = info.width;
      info.roi.height = info.height;
      break;
    case 2:
      info.roi.x_offset = take_side(in) - 1u;
      info.roi.y_offset = take_side(in) - 1u;
      info.roi.width = take_side(in);
      info.roi.height = take_side(in);
      break;
    case 3:
      info.roi.x_offset = 1;
      info.roi.width = info.width;
      info.roi.height = info.height;
      break;
    default: break;  // all zero: the full image
  }
  info.roi.do_rectify = in.byte();
  return info;
}

PointField field(const char* name, uint32_t offset, uint8_t datatype, uint32_t count = 1) {
  PointField f;
  f.name = name;
  f.offset = offset;
  f.datatype = datatype;
  f.count = count;
  return f;
}

uint64_t datatype_size(uint8_t datatype) {
  switch (datatype) {
    case PointField::INT8:
    case PointField::UINT8: return 1;
    case PointField::INT16:
    case PointField::UINT16: return 2;
    case PointField::INT32:
    case PointField::UINT32:
    case PointField::FLOAT32: return 4;
    case PointField::FLOAT64: return 8;
    default: return 1;
  }
}

PointField take_field(FuzzedBytes& in) {
  static const std::array<const char*, 14> kNames = {"x",   "y",    "z",   "rgb",      "rgba", "intensity", "ring",
                                                     "t",   "X",    "",    "normal_x", " x",   "xyz",       "z\t"};
  PointField f;
  const uint8_t name = in.byte();
  f.name = name < 0xE0 ? std::string(kNames[name % kNames.size()]) : in.text(8);
  const uint8_t offset = in.byte();
  f.offset = offset < 0xF0 ? offset % 64u : in.u32();
  const uint8_t datatype = in.byte();
  f.datatype = datatype < 0x80 ? static_cast<uint8_t>(1u + datatype % 8u) : datatype;
  const uint8_t count = in.byte();
  f.count = count < 0xC0 ? 1u : (count < 0xF0 ? count % 4u : in.u32());
  return f;
}

// A PointCloud2's layout: x, y, z float32 as drivers publish them (alone, with colour, reordered),
// in float64, or any fields with any names, offsets, datatypes and counts; steps and data length
// around what the layout needs.
sensor_msgs::PointCloud2 take_cloud(FuzzedBytes& in) {
  sensor_msgs::PointCloud2 cloud;
  cloud.height = take_side(in);
  cloud.width = take_side(in);
  switch (in.byte() % 8) {
    case 1:
      cloud.fields = {field("x", 0, PointField::FLOAT32), field("y", 4, PointField::FLOAT32),
                      field("z", 8, PointField::FLOAT32), field("rgb", 12, PointField::FLOAT32)};
      break;
    case 2:
      cloud.fields = {field("z", 0, PointField::FLOAT32), field("intensity", 4, PointField::UINT16),
                      field("x", 8, PointField::FLOAT32), field("y", 12, PointField::FLOAT32)};
      break;
    case 3:
      cloud.fields = {field("x", 0, PointField::FLOAT64), field("y", 8, PointField::FLOAT64),
                      field("z", 16, PointField::FLOAT64)};
      break;
    case 4:
    case 5: {
      cloud.fields.resize(in.byte() % 9u);
      for (auto& f : cloud.fields) f = take_field(in);
      break;
    }
    case 6: {
      cloud.fields = {field("x", 0, PointField::FLOAT32), field("y", 4, PointField::FLOAT32),
                      field("z", 8, PointField::FLOAT32)};
      cloud.fields[in.byte() % 3u] = take_field(in);
      break;
    }
    default:
      cloud.fields = {field("x", 0, PointField::FLOAT32), field("y", 4, PointField::FLOAT32),
                      field("z", 8, PointField::FLOAT32)};
      break;
  }
  uint64_t layout_bytes = 0;
  for (const auto& f : cloud.fields) {
    layout_bytes = std::max(layout_bytes, uint64_t{f.offset} + datatype_size(f.datatype) * std::max(f.count, 1u));
  }
  cloud.point_step = take_step(in, layout_bytes);
  const uint64_t row_bytes = uint64_t{cloud.width} * cloud.point_step;
  cloud.row_step = take_step(in, row_bytes);
  cloud.is_bigendian = in.byte();
  cloud.is_dense = in.byte();
  const uint64_t needed = cloud.height > 0 ? uint64_t{cloud.row_step} * (cloud.height - 1u) + row_bytes : 0;
  cloud.data.resize(take_data_length(in, needed, uint64_t{cloud.row_step} * cloud.height));
  return cloud;
}

// The cloud's frame into the camera's: identity (a ToF on the camera), a rigid motion, or any
// seven numbers (NaN, a zero quaternion) as a broken TF tree could deliver.
geometry_msgs::TransformStamped take_transform(FuzzedBytes& in, bool& identity) {
  geometry_msgs::TransformStamped t;
  t.transform.rotation.w = 1.0;
  identity = false;
  switch (in.byte() % 4) {
    case 1: {
      auto component = [&in]() { return (static_cast<int>(in.byte()) - 128) / 64.0; };
      t.transform.translation.x = component();
      t.transform.translation.y = component();
      t.transform.translation.z = component();
      const double qx = component(), qy = component(), qz = component(), qw = component();
      const double norm = std::sqrt(qx * qx + qy * qy + qz * qz + qw * qw);
      if (norm > 0) {
        t.transform.rotation.x = qx / norm;
        t.transform.rotation.y = qy / norm;
        t.transform.rotation.z = qz / norm;
        t.transform.rotation.w = qw / norm;
      }
      break;
    }
    case 2:
      t.transform.translation.x = take_double(in);
      t.transform.translation.y = take_double(in);
      t.transform.translation.z = take_double(in);
      t.transform.rotation.x = take_double(in);
      t.transform.rotation.y = take_double(in);
      t.transform.rotation.z = take_double(in);
      t.transform.rotation.w = take_double(in);
      break;
    default: identity = true; break;
  }
  return t;
}

endoddc_ros::FrameChecks take_frame_checks(FuzzedBytes& in, const ros::Time& colour) {
  endoddc_ros::FrameChecks checks;
  switch (in.byte() % 4) {
    case 1: checks.max_stamp_skew_s = 0.0; break;
    case 2: checks.max_stamp_skew_s = 0.001 * in.byte(); break;
    case 3: checks.max_stamp_skew_s = 1e9; break;
    default: break;  // the default 0.05 s
  }
  switch (in.byte() % 4) {
    case 1: checks.last_stamp = take_related_stamp(in, colour); break;
    case 2: checks.last_stamp = take_raw_time(in); break;
    case 3: checks.last_stamp = colour; break;
    default: break;  // the first frame
  }
  switch (in.byte() % 4) {
    case 1: checks.backward_jump_s = 0.0; break;
    case 2: checks.backward_jump_s = 0.1 * in.byte(); break;
    default: break;  // the default 1 s
  }
  return checks;
}

// --- the results' contracts -------------------------------------------------------------------

uint64_t image_row_bytes(const sensor_msgs::Image& image, uint64_t bytes_per_pixel) {
  return uint64_t{image.width} * bytes_per_pixel;
}

// An accepted image really holds height rows of `bytes_per_pixel * width` bytes at its step.
void check_image_layout(MessageKind kind, const sensor_msgs::Image& image, uint64_t bytes_per_pixel) {
  const uint64_t row = image_row_bytes(image, bytes_per_pixel);
  if (image.height == 0 || image.width == 0) finding(kind, "accepted an image of size 0");
  if (image.step < row) finding(kind, "accepted a step shorter than a row");
  if (image.data.size() < uint64_t{image.step} * (image.height - 1u) + row) finding(kind, "accepted short image data");
}

void check_colour(MessageKind kind, const sensor_msgs::Image& image, const endoddc_ros::ColourImage& colour) {
  using endoddc::pipeline::ChannelOrder;
  int64_t channels = 0;
  ChannelOrder order = ChannelOrder::kRgb;
  if (image.encoding == "rgb8") {
    channels = 3;
  } else if (image.encoding == "bgr8" || image.encoding == "8UC3") {
    channels = 3;
    order = ChannelOrder::kBgr;
  } else if (image.encoding == "mono8" || image.encoding == "8UC1") {
    channels = 1;
  } else {
    finding(kind, "accepted colour encoding '" + image.encoding + "'");
  }
  check_image_layout(kind, image, static_cast<uint64_t>(channels));
  const auto& pixels = colour.pixels;
  std::vector<int64_t> shape = {image.height, image.width};
  if (channels == 3) shape.push_back(3);
  if (!pixels.defined() || pixels.scalar_type() != torch::kUInt8 || !pixels.device().is_cpu() ||
      !pixels.is_contiguous() || pixels.sizes() != torch::IntArrayRef(shape)) {
    finding(kind, "colour pixels are not a contiguous CPU uint8 tensor of the image's shape");
  }
  if (channels == 3 && colour.order != order) finding(kind, "wrong channel order for '" + image.encoding + "'");
  const uint64_t row = image_row_bytes(image, static_cast<uint64_t>(channels));
  const auto* out = pixels.data_ptr<uint8_t>();
  for (uint64_t r = 0; r < image.height; ++r) {
    if (std::memcmp(out + r * row, image.data.data() + r * image.step, row) != 0) {
      finding(kind, "colour row " + std::to_string(r) + " differs from the message's bytes");
    }
  }
}

// The sparse depth in mm the message's bytes say, pixel by pixel, computed apart from the
// conversion: REP 118's NaN and infinities and 0 are "no sample" (0), 16UC1 is mm as it is.
void check_sparse(MessageKind kind, const sensor_msgs::Image& image, const torch::Tensor& depth_mm) {
  uint64_t bytes = 0;
  if (image.encoding == "16UC1" || image.encoding == "mono16") {
    bytes = 2;
  } else if (image.encoding == "32FC1") {
    bytes = 4;
  } else {
    finding(kind, "accepted sparse depth encoding '" + image.encoding + "'");
  }
  check_image_layout(kind, image, bytes);
  if (!depth_mm.defined() || depth_mm.scalar_type() != torch::kFloat || !depth_mm.device().is_cpu() ||
      !depth_mm.is_contiguous() ||
      depth_mm.sizes() != torch::IntArrayRef({int64_t{image.height}, int64_t{image.width}})) {
    finding(kind, "sparse depth is not a contiguous CPU float [H,W] tensor of the image's size");
  }
  const bool swap = static_cast<bool>(image.is_bigendian) != this_host_is_big_endian();
  const auto* out = depth_mm.data_ptr<float>();
  for (uint64_t r = 0; r < image.height; ++r) {
    for (uint64_t c = 0; c < image.width; ++c) {
      std::array<uint8_t, 4> raw{};
      std::memcpy(raw.data(), image.data.data() + r * image.step + c * bytes, bytes);
      if (swap) std::reverse(raw.begin(), raw.begin() + static_cast<std::ptrdiff_t>(bytes));
      float expected = 0.0f;
      if (bytes == 2) {
        uint16_t mm;
        std::memcpy(&mm, raw.data(), 2);
        expected = mm;
      } else {
        float metres;
        std::memcpy(&metres, raw.data(), 4);
        if (std::isfinite(metres)) {
          if (metres < 0) finding(kind, "accepted a negative sparse depth " + std::to_string(metres) + " m");
          expected = metres * 1000.0f;
        }
      }
      const float got = out[r * image.width + c];
      if (!std::isfinite(got) || got < 0) {
        finding(kind, "sparse depth " + std::to_string(got) + " mm at (" + std::to_string(r) + "," +
                          std::to_string(c) + ") is not finite and non-negative");
      }
      if (got != expected) {
        finding(kind, "sparse depth at (" + std::to_string(r) + "," + std::to_string(c) + ") is " +
                          std::to_string(got) + " mm, the message says " + std::to_string(expected));
      }
    }
  }
}

void check_intrinsics(MessageKind kind, const sensor_msgs::CameraInfo& info, const endoddc::data::Intrinsics& K) {
  if (info.width == 0 || info.height == 0) finding(kind, "accepted a CameraInfo of size 0");
  if (info.binning_x > 1 || info.binning_y > 1) finding(kind, "accepted a binned CameraInfo");
  const auto& roi = info.roi;
  const bool full_roi = roi.x_offset == 0 && roi.y_offset == 0 &&
                        ((roi.width == 0 && roi.height == 0) || (roi.width == info.width && roi.height == info.height));
  if (!full_roi) finding(kind, "accepted a CameraInfo with a region of interest");
  const bool p_zero = std::all_of(info.P.begin(), info.P.end(), [](double p) { return p == 0.0; });
  const std::array<double, 4> expected =
      p_zero ? std::array<double, 4>{info.K[0], info.K[4], info.K[2], info.K[5]}
             : std::array<double, 4>{info.P[0], info.P[5], info.P[2], info.P[6]};
  const std::array<double, 4> got = {K.fx, K.fy, K.cx, K.cy};
  if (got != expected) finding(kind, std::string("intrinsics are not ") + (p_zero ? "K's" : "P's") + " entries");
  if (!(std::isfinite(K.fx) && std::isfinite(K.fy) && K.fx > 0 && K.fy > 0 && std::isfinite(K.cx) &&
        std::isfinite(K.cy))) {
    finding(kind, "accepted a non-positive or non-finite focal length or principal point");
  }
}

// Of the fields named `name`, the last one (as the conversion reads it), if every one of them is
// a single float32 inside the point.
std::optional<uint32_t> float_field_offset(const sensor_msgs::PointCloud2& cloud, const char* name) {
  std::optional<uint32_t> offset;
  for (const auto& f : cloud.fields) {
    if (f.name != name) continue;
    if (f.datatype != PointField::FLOAT32 || f.count != 1 || uint64_t{f.offset} + 4 > cloud.point_step) {
      return std::nullopt;
    }
    offset = f.offset;
  }
  return offset;
}

void check_points(MessageKind kind, const sensor_msgs::PointCloud2& cloud, bool identity, const torch::Tensor& points) {
  std::array<uint32_t, 3> offsets{};
  const char* names[] = {"x", "y", "z"};
  for (size_t axis = 0; axis < 3; ++axis) {
    const auto offset = float_field_offset(cloud, names[axis]);
    if (!offset) {
      finding(kind, std::string("accepted a cloud without one float32 '") + names[axis] + "' inside a point");
    }
    offsets[axis] = *offset;
  }
  const uint64_t row_bytes = uint64_t{cloud.width} * cloud.point_step;
  if (cloud.point_step == 0 || cloud.row_step < row_bytes) finding(kind, "accepted a cloud whose steps do not fit");
  if (cloud.height > 0 && cloud.data.size() < uint64_t{cloud.row_step} * (cloud.height - 1u) + row_bytes) {
    finding(kind, "accepted short cloud data");
  }
  const auto count = static_cast<int64_t>(uint64_t{cloud.width} * cloud.height);
  if (!points.defined() || points.scalar_type() != torch::kFloat || !points.device().is_cpu() ||
      points.sizes() != torch::IntArrayRef({count, 3})) {
    finding(kind, "points are not a CPU float [width*height,3] tensor");
  }
  // A rigid motion's rounding is tf2's: its shape is all that is judged. No points, nothing to read
  // (however many empty rows a cloud of width 0 claims).
  if (!identity || count == 0) return;
  const bool swap = static_cast<bool>(cloud.is_bigendian) != this_host_is_big_endian();
  const auto p = points.contiguous();
  const auto* out = p.data_ptr<float>();
  int64_t i = 0;
  for (uint64_t r = 0; r < cloud.height; ++r) {
    for (uint64_t c = 0; c < cloud.width; ++c, ++i) {
      const uint8_t* point = cloud.data.data() + r * cloud.row_step + c * cloud.point_step;
      std::array<float, 3> xyz;
      for (size_t axis = 0; axis < 3; ++axis) {
        std::array<uint8_t, 4> raw;
        std::memcpy(raw.data(), point + offsets[axis], 4);
        if (swap) std::reverse(raw.begin(), raw.end());
        std::memcpy(&xyz[axis], raw.data(), 4);
      }
      const float* got = out + i * 3;
      const bool finite_in = std::isfinite(xyz[0]) && std::isfinite(xyz[1]) && std::isfinite(xyz[2]);
      const bool finite_out = std::isfinite(got[0]) && std::isfinite(got[1]) && std::isfinite(got[2]);
      if (finite_in) {
        for (size_t axis = 0; axis < 3; ++axis) {
          if (got[axis] != xyz[axis] * 1000.0f) {
            finding(kind, "point " + std::to_string(i) + " is not the message's, in mm");
          }
        }
      } else if (finite_out) {
        // A non-finite coordinate spreads through the rotation's zeros; the point must stay
        // non-finite, so that the pipeline ignores it.
        finding(kind, "point " + std::to_string(i) + " with a non-finite coordinate came out finite");
      }
    }
  }
}

double seconds_apart(const ros::Time& a, const ros::Time& b) {
  return std::abs(static_cast<double>(ns_of(a) - ns_of(b))) / kNsPerSec;
}

// What frame_from_colour promises of an accepted frame, judged on the stamps in nanoseconds.
void check_frame(MessageKind kind, const sensor_msgs::Image& colour, const sensor_msgs::CameraInfo& info,
                 const ros::Time& sparse_stamp, const endoddc_ros::FrameChecks& checks,
                 const endoddc_ros::FrameInput& frame) {
  // A margin for the conversions' own rounding of a difference of stamps to seconds.
  constexpr double kMarginS = 1e-6;
  if (colour.header.stamp.isZero() || info.header.stamp.isZero()) finding(kind, "accepted a zero stamp");
  if (info.width != colour.width || info.height != colour.height) {
    finding(kind, "accepted a CameraInfo of another size than the colour image");
  }
  if (seconds_apart(colour.header.stamp, info.header.stamp) > checks.max_stamp_skew_s + kMarginS) {
    finding(kind, "accepted a CameraInfo stamped too far from the colour image");
  }
  if (seconds_apart(colour.header.stamp, sparse_stamp) > checks.max_stamp_skew_s + kMarginS) {
    finding(kind, "accepted a sparse input stamped too far from the colour image");
  }
  if (checks.last_stamp) {
    const int64_t behind_ns = ns_of(*checks.last_stamp) - ns_of(colour.header.stamp);
    const double behind_s = static_cast<double>(behind_ns) / kNsPerSec;
    const bool stale = behind_ns >= 0 && behind_s <= checks.backward_jump_s - kMarginS;
    if (stale) finding(kind, "accepted a stale frame");
    if (behind_ns < 0 && frame.stamps_jumped_back) finding(kind, "a newer frame is said to jump back");
  } else if (frame.stamps_jumped_back) {
    finding(kind, "the first frame is said to jump back");
  }
  check_colour(kind, colour, frame.colour);
  check_intrinsics(kind, info, frame.input.K);
  if (!frame.input.image.is_same(frame.colour.pixels)) finding(kind, "the input image is not the colour pixels");
  if (frame.input.channel_order != frame.colour.order) finding(kind, "the input's channel order is not the colour's");
  if (frame.header.stamp != colour.header.stamp || frame.header.frame_id != colour.header.frame_id) {
    finding(kind, "the frame's header is not the colour image's");
  }
}

// The colour image and its CameraInfo, as both frame kinds start: the header fields of the image,
// then the calibration stamped near it in the image's frame (the data comes last, see the callers).
void take_colour_and_info(FuzzedBytes& in, sensor_msgs::Image& colour, sensor_msgs::CameraInfo& info) {
  colour = take_image(in, 0);
  colour.header.stamp = take_colour_stamp(in);
  colour.header.frame_id = take_frame_id(in, "camera_optical_frame");
  info = take_camera_info(in, colour.width, colour.height);
  info.header.stamp = take_related_stamp(in, colour.header.stamp);
  info.header.frame_id = colour.header.frame_id;
}

// --- one input --------------------------------------------------------------------------------

ConversionOutcome run(MessageKind kind, FuzzedBytes& in) {
  ConversionOutcome outcome;
  outcome.kind = kind;
  switch (kind) {
    case MessageKind::kColourImage: {
      auto image = take_image(in, 0);
      fill_data(in, image.data);
      check_colour(kind, image, endoddc_ros::colour_from_image(image));
      break;
    }
    case MessageKind::kSparseImage: {
      auto image = take_image(in, kFirstDepthEncoding);
      fill_data(in, image.data);
      check_sparse(kind, image, endoddc_ros::sparse_depth_mm_from_image(image));
      break;
    }
    case MessageKind::kCameraInfo: {
      const uint32_t width = take_side(in), height = take_side(in);
      const auto info = take_camera_info(in, width, height);
      check_intrinsics(kind, info, endoddc_ros::intrinsics_from_camera_info(info));
      break;
    }
    case MessageKind::kPointCloud: {
      auto cloud = take_cloud(in);
      bool identity = false;
      const auto transform = take_transform(in, identity);
      fill_data(in, cloud.data);
      check_points(kind, cloud, identity, endoddc_ros::points_mm_from_cloud(cloud, transform));
      break;
    }
    case MessageKind::kSparseImageFrame: {
      // Header fields of all three messages first, the data (depth before colour) last, so a
      // mutation of one message's layout does not shift the bytes of the others' layout.
      sensor_msgs::Image colour;
      sensor_msgs::CameraInfo info;
      take_colour_and_info(in, colour, info);
      auto sparse = take_image(in, kFirstDepthEncoding);
      if (in.byte() % 4 != 3) {  // mostly registered: the colour image's size
        sparse.height = colour.height;
        sparse.width = colour.width;
      }
      sparse.header.stamp = take_related_stamp(in, colour.header.stamp);
      sparse.header.frame_id = take_frame_id(in, colour.header.frame_id);
      const auto checks = take_frame_checks(in, colour.header.stamp);
      fill_data(in, sparse.data);
      fill_data(in, colour.data);
      const auto frame = endoddc_ros::frame_from_sparse_image(colour, info, sparse, checks);
      if (sparse.width != colour.width || sparse.height != colour.height) {
        finding(kind, "accepted a sparse depth image of another size than the colour image");
      }
      if (!sparse.header.frame_id.empty() && !colour.header.frame_id.empty() &&
          sparse.header.frame_id != colour.header.frame_id) {
        finding(kind, "accepted a sparse depth image in another frame than the colour image");
      }
      check_frame(kind, colour, info, sparse.header.stamp, checks, frame);
      check_sparse(kind, sparse, frame.input.sparse_depth_mm);
      if (frame.input.sparse_points_mm.defined()) finding(kind, "an image frame carries sparse points");
      break;
    }
    case MessageKind::kSparseCloudFrame: {
      sensor_msgs::Image colour;
      sensor_msgs::CameraInfo info;
      take_colour_and_info(in, colour, info);
      auto cloud = take_cloud(in);
      cloud.header.stamp = take_related_stamp(in, colour.header.stamp);
      cloud.header.frame_id = take_frame_id(in, "tof_optical_frame");
      bool identity = false;
      const auto transform = take_transform(in, identity);
      const auto checks = take_frame_checks(in, colour.header.stamp);
      fill_data(in, cloud.data);
      fill_data(in, colour.data);
      // The callback's order: the points first, then the frame around them.
      auto points = endoddc_ros::points_mm_from_cloud(cloud, transform);
      check_points(kind, cloud, identity, points);
      const auto frame = endoddc_ros::frame_from_sparse_points(colour, info, cloud.header.stamp, points, checks);
      check_frame(kind, colour, info, cloud.header.stamp, checks, frame);
      if (!frame.input.sparse_points_mm.is_same(points)) finding(kind, "the frame's points are not the cloud's");
      if (frame.input.sparse_depth_mm.defined()) finding(kind, "a cloud frame carries a sparse depth image");
      break;
    }
  }
  outcome.accepted = true;
  return outcome;
}

}  // namespace

const char* message_kind_name(MessageKind kind) {
  switch (kind) {
    case MessageKind::kColourImage: return "colour image";
    case MessageKind::kSparseImage: return "sparse depth image";
    case MessageKind::kCameraInfo: return "camera info";
    case MessageKind::kPointCloud: return "point cloud";
    case MessageKind::kSparseImageFrame: return "sparse image frame";
    case MessageKind::kSparseCloudFrame: return "sparse cloud frame";
  }
  return "unknown";
}

MessageKind message_kind_of(const uint8_t* data, size_t size) {
  return static_cast<MessageKind>((size > 0 ? data[0] : 0) % kMessageKinds);
}

ConversionOutcome convert_fuzzed_messages(const uint8_t* data, size_t size) {
  const MessageKind kind = message_kind_of(data, size);
  FuzzedBytes in(data, size);
  in.byte();  // the kind
  try {
    return run(kind, in);
  } catch (const endoddc_ros::ConversionError& e) {
    ConversionOutcome outcome;
    outcome.kind = kind;
    outcome.rejection = e.what();
    return outcome;
  } catch (const std::exception& e) {
    finding(kind, std::string("unexpected ") + typeid(e).name() + ": " + e.what());
  } catch (...) {
    finding(kind, "an exception not derived from std::exception");
  }
}

}  // namespace endoddc_fuzz
