// Image and CameraInfo conversions, without a master: every encoding, odd row steps, the
// big-endian flag, NaN <-> invalid, and the errors that drop a frame.
#include "endoddc_ros/image_conversions.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include <sensor_msgs/image_encodings.h>

#include "endoddc_ros/conversion_error.h"

namespace endoddc_ros {
namespace {

namespace enc = sensor_msgs::image_encodings;

// An image whose rows are `pad` bytes longer than the pixels need, filled by value(row, byte).
template <typename F>
sensor_msgs::Image make_image(const std::string& encoding, uint32_t h, uint32_t w, uint32_t bytes_per_pixel,
                              uint32_t pad, F value) {
  sensor_msgs::Image image;
  image.encoding = encoding;
  image.height = h;
  image.width = w;
  image.step = w * bytes_per_pixel + pad;
  image.data.assign(image.step * h, 0xEE);  // padding bytes must be ignored
  for (uint32_t r = 0; r < h; ++r) {
    for (uint32_t b = 0; b < w * bytes_per_pixel; ++b) image.data[r * image.step + b] = value(r, b);
  }
  return image;
}

bool host_big_endian() {
  const uint16_t one = 1;
  uint8_t first;
  std::memcpy(&first, &one, 1);
  return first == 0;
}

void put_bytes(sensor_msgs::Image& image, uint32_t row, uint32_t col, const void* value, size_t size, bool big_endian) {
  auto* dst = image.data.data() + row * image.step + col * size;
  std::memcpy(dst, value, size);
  if (big_endian != host_big_endian()) std::reverse(dst, dst + size);
}

TEST(ImageConversions, ColourEncodingsAndOddSteps) {
  const auto rgb = make_image(enc::RGB8, 3, 5, 3, 3, [](uint32_t r, uint32_t b) { return uint8_t(r * 20 + b); });
  const auto a = colour_from_image(rgb);
  ASSERT_EQ(a.pixels.sizes(), (std::vector<int64_t>{3, 5, 3}));
  EXPECT_EQ(a.order, endoddc::pipeline::ChannelOrder::kRgb);
  EXPECT_EQ(a.pixels[2][4][1].item<uint8_t>(), 2 * 20 + 4 * 3 + 1);
  auto bgr = rgb;
  bgr.encoding = enc::BGR8;
  EXPECT_EQ(colour_from_image(bgr).order, endoddc::pipeline::ChannelOrder::kBgr);
  EXPECT_TRUE(torch::equal(colour_from_image(bgr).pixels, a.pixels));  // bytes as they are; the order is a tag
  const auto mono = make_image(enc::MONO8, 2, 7, 1, 1, [](uint32_t r, uint32_t b) { return uint8_t(r * 7 + b); });
  const auto m = colour_from_image(mono);
  ASSERT_EQ(m.pixels.sizes(), (std::vector<int64_t>{2, 7}));
  EXPECT_EQ(m.pixels[1][6].item<uint8_t>(), 13);

  auto wrong = rgb;
  wrong.encoding = enc::RGBA16;
  EXPECT_THROW(colour_from_image(wrong), ConversionError);
  auto short_step = rgb;
  short_step.step = 14;
  EXPECT_THROW(colour_from_image(short_step), ConversionError);
  auto truncated = rgb;
  truncated.data.resize(truncated.data.size() - 5);
  EXPECT_THROW(colour_from_image(truncated), ConversionError);
}

TEST(ImageConversions, SparseDepthInMillimetresFromEitherEncodingAndByteOrder) {
  for (const bool big : {false, true}) {
    auto mm16 = make_image(enc::TYPE_16UC1, 2, 3, 2, 2, [](uint32_t, uint32_t) { return uint8_t(0); });
    mm16.is_bigendian = big;
    const uint16_t v = 40123;  // above 32767: read as unsigned
    put_bytes(mm16, 1, 2, &v, 2, big);
    const auto d16 = sparse_depth_mm_from_image(mm16);
    EXPECT_FLOAT_EQ(d16[1][2].item<float>(), 40123.0f) << big;
    EXPECT_EQ((d16 > 0).sum().item<int64_t>(), 1);

    auto m32 = make_image(enc::TYPE_32FC1, 2, 3, 4, 4, [](uint32_t, uint32_t) { return uint8_t(0); });
    m32.is_bigendian = big;
    const float metres = 0.0425f, nan = std::numeric_limits<float>::quiet_NaN(),
                inf = std::numeric_limits<float>::infinity();
    put_bytes(m32, 0, 1, &metres, 4, big);
    put_bytes(m32, 1, 0, &nan, 4, big);
    put_bytes(m32, 1, 1, &inf, 4, big);
    const float too_close = -inf;  // REP 118: -Inf is "too close", a missing sample, not a negative depth
    put_bytes(m32, 1, 2, &too_close, 4, big);
    const auto d32 = sparse_depth_mm_from_image(m32);
    EXPECT_NEAR(d32[0][1].item<float>(), 42.5f, 1e-4) << big;
    EXPECT_EQ(d32[1][0].item<float>(), 0.0f);  // NaN = no return
    EXPECT_EQ(d32[1][1].item<float>(), 0.0f);
    EXPECT_EQ(d32[1][2].item<float>(), 0.0f);
    EXPECT_EQ((d32 > 0).sum().item<int64_t>(), 1);
    EXPECT_TRUE(torch::isfinite(d32).all().item<bool>());
    const float negative = -0.01f;
    put_bytes(m32, 0, 0, &negative, 4, big);
    EXPECT_THROW(sparse_depth_mm_from_image(m32), ConversionError);
  }
  auto rgb = make_image(enc::RGB8, 2, 2, 3, 0, [](uint32_t, uint32_t) { return uint8_t(1); });
  EXPECT_THROW(sparse_depth_mm_from_image(rgb), ConversionError);
}

// Found by fuzz/ros_messages_fuzzer: 3.4e38 m is a finite float whose millimetres are not, and it
// reached the pipeline as an infinite sample.
TEST(ImageConversions, SparseDepthTooLargeForMillimetresIsRefused) {
  auto m32 = make_image(enc::TYPE_32FC1, 2, 2, 4, 0, [](uint32_t, uint32_t) { return uint8_t(0); });
  const float largest = std::numeric_limits<float>::max(), below = 3.0e35f;
  put_bytes(m32, 0, 1, &below, 4, host_big_endian());
  const auto still_finite = sparse_depth_mm_from_image(m32);
  EXPECT_TRUE(torch::isfinite(still_finite).all().item<bool>());
  EXPECT_GT(still_finite[0][1].item<float>(), 1e38f);
  put_bytes(m32, 1, 0, &largest, 4, host_big_endian());
  EXPECT_THROW(sparse_depth_mm_from_image(m32), ConversionError);
}

TEST(ImageConversions, CameraInfoToIntrinsics) {
  sensor_msgs::CameraInfo info;
  info.width = 320;
  info.height = 256;
  info.K = {280.0, 0.0, 159.5, 0.0, 281.0, 127.5, 0.0, 0.0, 1.0};
  const auto K = intrinsics_from_camera_info(info);
  EXPECT_EQ(K.fx, 280.0);
  EXPECT_EQ(K.fy, 281.0);
  EXPECT_EQ(K.cx, 159.5);
  EXPECT_EQ(K.cy, 127.5);
  auto zero = info;
  zero.K.fill(0.0);
  EXPECT_THROW(intrinsics_from_camera_info(zero), ConversionError);
  auto negative = info;
  negative.K[0] = -1.0;
  EXPECT_THROW(intrinsics_from_camera_info(negative), ConversionError);

  // A rectifying driver publishes the raw camera in K and the rectified one in P: rectified
  // images are projected with P (as image_geometry and depth_image_proc do); its Tx, Ty (a stereo
  // baseline) do not move this camera's own pixels.
  auto rectified = info;
  rectified.P = {250.0, 0.0, 161.0, -12.5, 0.0, 252.0, 126.0, 0.0, 0.0, 0.0, 1.0, 0.0};
  const auto P = intrinsics_from_camera_info(rectified);
  EXPECT_EQ(P.fx, 250.0);
  EXPECT_EQ(P.fy, 252.0);
  EXPECT_EQ(P.cx, 161.0);
  EXPECT_EQ(P.cy, 126.0);
  auto bad_p = rectified;
  bad_p.P[5] = 0.0;  // a P that is set but has no focal length: wrong, not a reason to fall back to K
  EXPECT_THROW(intrinsics_from_camera_info(bad_p), ConversionError);
  // Binning and a region of interest change the pixel grid the intrinsics describe: refused.
  auto binned = rectified;
  binned.binning_x = 2;
  EXPECT_THROW(intrinsics_from_camera_info(binned), ConversionError);
  auto cropped = rectified;
  cropped.roi.x_offset = 8;
  cropped.roi.width = 160;
  cropped.roi.height = 128;
  EXPECT_THROW(intrinsics_from_camera_info(cropped), ConversionError);
  auto full_roi = rectified;  // an ROI spanning the whole image is no ROI
  full_roi.roi.width = 320;
  full_roi.roi.height = 256;
  EXPECT_EQ(intrinsics_from_camera_info(full_roi).fx, 250.0);
}

TEST(ImageConversions, DenseDepthOutWithNanOrZeroForInvalid) {
  const auto depth_mm = torch::tensor({{10.0f, 20.6f}, {70000.0f, 30.0f}});
  const auto valid = torch::tensor({{true, true}, {true, false}});
  std_msgs::Header header;
  header.frame_id = "camera_optical_frame";
  header.stamp = ros::Time(12, 5);
  const auto metres = depth_image_from_mm(depth_mm, valid, header, DepthEncoding::kMetres32);
  EXPECT_EQ(metres->encoding, enc::TYPE_32FC1);
  EXPECT_EQ(metres->header.frame_id, header.frame_id);
  EXPECT_EQ(metres->header.stamp, header.stamp);
  EXPECT_EQ(metres->step, 8u);
  // Read back through the reader: NaN (invalid) reads as 0 = no depth.
  const auto back = sparse_depth_mm_from_image(*metres);
  EXPECT_NEAR(back[0][1].item<float>(), 20.6f, 1e-4);
  EXPECT_EQ(back[1][1].item<float>(), 0.0f);
  float raw;
  std::memcpy(&raw, metres->data.data() + 12, 4);
  EXPECT_TRUE(std::isnan(raw));

  const auto mm = depth_image_from_mm(depth_mm, valid, header, DepthEncoding::kMillimetres16);
  EXPECT_EQ(mm->encoding, enc::TYPE_16UC1);
  const auto mm_back = sparse_depth_mm_from_image(*mm);
  EXPECT_EQ(mm_back[0][1].item<float>(), 21.0f);  // rounded to whole mm
  EXPECT_EQ(mm_back[1][0].item<float>(), 0.0f);   // 70 m does not fit 16 bits: invalid, not wrapped
  EXPECT_EQ(mm_back[1][1].item<float>(), 0.0f);

  const auto clipped = within_clip(depth_mm, valid, 0.015, 0.05);
  EXPECT_EQ(clipped.sum().item<int64_t>(), 1);  // only 20.6 mm
}

}  // namespace
}  // namespace endoddc_ros
