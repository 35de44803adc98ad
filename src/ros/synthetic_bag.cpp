#include "endoddc_ros/synthetic_bag.h"

#include <cmath>
#include <filesystem>

#include <rosbag/bag.h>
#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <tf2/LinearMath/Quaternion.h>
#include <tf2_msgs/TFMessage.h>

#include "endoddc/data/random.h"
#include "endoddc/data/sparse_sampling.h"
#include "endoddc/synthetic/synthetic_colon_dataset.h"
#include "endoddc/io/config_error.h"
#include "endoddc/pipeline/projection.h"

namespace endoddc_ros {

geometry_msgs::TransformStamped tof_transform(const TofMount& mount, const ros::Time& stamp) {
  geometry_msgs::TransformStamped t;
  t.header.stamp = stamp;
  t.header.frame_id = mount.camera_frame;
  t.child_frame_id = mount.tof_frame;
  t.transform.translation.x = mount.offset_m;
  tf2::Quaternion q;
  q.setRPY(0.0, 0.0, mount.yaw_rad);
  t.transform.rotation.x = q.x();
  t.transform.rotation.y = q.y();
  t.transform.rotation.z = q.z();
  t.transform.rotation.w = q.w();
  return t;
}

SyntheticFrameMessages frame_messages(const torch::Tensor& rgb, const torch::Tensor& sparse_mm,
                                      const torch::Tensor& gt_mm, const endoddc::data::Intrinsics& K,
                                      const ros::Time& stamp, const TofMount& mount, DepthEncoding sparse_encoding,
                                      DepthEncoding gt_encoding) {
  const auto height = static_cast<uint32_t>(rgb.size(0)), width = static_cast<uint32_t>(rgb.size(1));
  std_msgs::Header header;
  header.stamp = stamp;
  header.frame_id = mount.camera_frame;
  SyntheticFrameMessages m;
  m.colour.header = header;
  m.colour.encoding = sensor_msgs::image_encodings::RGB8;
  m.colour.height = height;
  m.colour.width = width;
  m.colour.step = width * 3;
  const auto pixels = rgb.contiguous();
  m.colour.data.assign(pixels.data_ptr<uint8_t>(), pixels.data_ptr<uint8_t>() + pixels.numel());
  m.sparse = *depth_image_from_mm(sparse_mm, sparse_mm > 0, header, sparse_encoding);
  m.ground_truth = *depth_image_from_mm(gt_mm, gt_mm > 0, header, gt_encoding);
  m.info.header = header;
  m.info.height = height;
  m.info.width = width;
  m.info.distortion_model = "plumb_bob";
  m.info.D = {0, 0, 0, 0, 0};
  m.info.K = {K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1};
  m.info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  m.info.P = {K.fx, 0, K.cx, 0, 0, K.fy, K.cy, 0, 0, 0, 1, 0};

  // The samples in the ToF frame: p_cam = R p_tof + t, so p_tof = R^T (p_cam - t).
  const auto points_mm = endoddc::pipeline::back_project_valid(sparse_mm, K);  // [N,3]
  const double c = std::cos(mount.yaw_rad), s = std::sin(mount.yaw_rad);
  m.cloud.header = header;
  m.cloud.header.frame_id = mount.tof_frame;
  sensor_msgs::PointCloud2Modifier modifier(m.cloud);
  modifier.setPointCloud2FieldsByString(1, "xyz");
  modifier.resize(static_cast<size_t>(points_mm.size(0)));
  const auto p = points_mm.to(torch::kDouble).contiguous();
  const auto* xyz = p.data_ptr<double>();
  sensor_msgs::PointCloud2Iterator<float> x(m.cloud, "x"), y(m.cloud, "y"), z(m.cloud, "z");
  for (int64_t i = 0; i < points_mm.size(0); ++i, ++x, ++y, ++z) {
    const double px = xyz[3 * i] / 1000.0 - mount.offset_m, py = xyz[3 * i + 1] / 1000.0, pz = xyz[3 * i + 2] / 1000.0;
    *x = static_cast<float>(c * px + s * py);
    *y = static_cast<float>(-s * px + c * py);
    *z = static_cast<float>(pz);
  }
  return m;
}

SyntheticFrameMessages sequence_frame_messages(const endoddc::synthetic::SyntheticColonDataset& sequence, int64_t index,
                                               int64_t points, uint64_t sparse_seed, const ros::Time& stamp,
                                               const TofMount& mount, DepthEncoding sparse_encoding,
                                               DepthEncoding gt_encoding) {
  namespace data = endoddc::data;
  const auto frame = sequence.render(static_cast<size_t>(index));
  const auto rgb = torch::from_blob(const_cast<uint8_t*>(frame.rgb.data()), {frame.height, frame.width, 3},
                                    torch::kUInt8);
  const auto gt = torch::from_blob(const_cast<float*>(frame.depth_mm.data()), {frame.height, frame.width},
                                   torch::kFloat).clone();
  data::Rng rng(data::mix_seed(sparse_seed, static_cast<uint64_t>(index)));
  const auto sparse = data::sample_uniform(gt.unsqueeze(0), points, rng)[0];
  return frame_messages(rgb, sparse, gt, frame.K, stamp, mount, sparse_encoding, gt_encoding);
}

void SyntheticBagOptions::validate() const {
  auto fail = [](const std::string& what) { throw endoddc::io::ConfigError("synthetic bag: " + what); };
  if (out_file.empty()) fail("no output file");
  if (sequence.frames < 1) fail("frames must be >= 1");
  if (points < 1) fail("points must be >= 1");
  if (!(sequence.frame_rate_hz > 0.0)) fail("frame_rate_hz must be positive");
  if (!(start_s > 0.0)) fail("start_s must be positive (stamp 0 means unset in ROS)");
  if (sequence.height < 32 || sequence.width < 32) fail("frames must be at least 32x32");
}

SyntheticBagReport write_synthetic_bag(const SyntheticBagOptions& options,
                                       const std::function<void(int64_t, int64_t)>& progress) {
  options.validate();
  namespace data = endoddc::data;
  auto sequence = options.sequence;
  sequence.sequence = true;
  const endoddc::synthetic::SyntheticColonDataset dataset(endoddc::synthetic::synthetic_sequence_options(sequence));
  const auto parent = std::filesystem::path(options.out_file).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);

  rosbag::Bag bag(options.out_file, rosbag::bagmode::Write);
  bag.setCompression(rosbag::compression::LZ4);
  const ros::Time start(options.start_s);
  tf2_msgs::TFMessage tf_static;
  tf_static.transforms.push_back(tof_transform(options.mount, start));
  bag.write("/tf_static", start, tf_static);

  SyntheticBagReport report;
  const auto& t = options.topics;
  for (int64_t i = 0; i < sequence.frames; ++i) {
    const ros::Time stamp = start + ros::Duration(static_cast<double>(i) / sequence.frame_rate_hz);
    const auto m = sequence_frame_messages(dataset, i, options.points, options.sparse_seed, stamp, options.mount,
                                           options.sparse_encoding, options.gt_encoding);
    bag.write(t.camera_info, stamp, m.info);
    bag.write(t.colour, stamp, m.colour);
    bag.write(t.sparse_image, stamp, m.sparse);
    bag.write(t.sparse_points, stamp, m.cloud);
    bag.write(t.ground_truth, stamp, m.ground_truth);
    report.frames = i + 1;
    report.duration_s = (stamp - start).toSec();
    if (progress) progress(i + 1, sequence.frames);
  }
  bag.close();
  report.bytes = std::filesystem::file_size(options.out_file);
  return report;
}

}  // namespace endoddc_ros
