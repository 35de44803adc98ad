// The nodelet under rostest (test/rostest/nodelet.test): synthetic frames in, depth + cloud + stats
// out with matching stamps, frames and sizes and a bounded error against ground truth; bad frames
// dropped while good ones are still served; the point-cloud input through a static TF giving the
// image input's depth; depth_image_proc's cloud from our depth equal to our own cloud (with the
// rectified camera in P and a different raw one in K); the
// diffusion-schedule knob; a nodelet unloaded while it completes a frame; a cloud that waits for
// its late transform; and inputs that follow the outputs' subscribers both ways.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cmath>
#include <functional>
#include <map>
#include <mutex>
#include <thread>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <dynamic_reconfigure/Reconfigure.h>
#include <nodelet/NodeletUnload.h>
#include <rosgraph_msgs/Log.h>
#include <endoddc/CompletionStats.h>
#include <geometry_msgs/TransformStamped.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include "endoddc/data/baselines.h"
#include "endoddc/data/random.h"
#include "endoddc/data/sparse_sampling.h"
#include "endoddc/synthetic/synthetic_colon.h"
#include "endoddc_ros/image_conversions.h"
#include "endoddc_ros/synthetic_bag.h"

namespace {

namespace enc = sensor_msgs::image_encodings;
constexpr int64_t kHeight = 256, kWidth = 320;
// The ToF sensor of the synthetic bags: 5 mm right of the camera, turned 90 degrees about the optical axis.
const endoddc_ros::TofMount kMount;
const std::string kCameraFrame = kMount.camera_frame;

struct TestFrame {
  sensor_msgs::Image colour, sparse;
  sensor_msgs::CameraInfo info;
  sensor_msgs::PointCloud2 cloud;  // the sparse samples in the ToF frame
  torch::Tensor gt_mm, sparse_mm;  // [H,W]
};

TestFrame make_frame(int index, double stamp_s) {
  const endoddc::synthetic::SyntheticColon colon(endoddc::synthetic::ColonSceneOptions{}, 77);
  endoddc::synthetic::ColonRenderOptions render;
  render.height = kHeight;
  render.width = kWidth;
  const auto r = colon.render(colon.path_pose(endoddc::synthetic::CameraPathOptions{}, index), render, 5 + index);
  TestFrame f;
  f.gt_mm = torch::from_blob(const_cast<float*>(r.depth_mm.data()), {kHeight, kWidth}, torch::kFloat).clone();
  endoddc::data::Rng rng(100 + index);
  f.sparse_mm = endoddc::data::sample_uniform(f.gt_mm.unsqueeze(0), 500, rng)[0];
  const auto rgb = torch::from_blob(const_cast<uint8_t*>(r.rgb.data()), {kHeight, kWidth, 3}, torch::kUInt8);
  // The bags' messages: the samples as a 32FC1 image and as a cloud in the ToF frame.
  const auto m = endoddc_ros::frame_messages(rgb, f.sparse_mm, f.gt_mm, r.K, ros::Time(stamp_s), kMount,
                                             endoddc_ros::DepthEncoding::kMetres32,
                                             endoddc_ros::DepthEncoding::kMetres32);
  f.colour = m.colour;
  f.sparse = m.sparse;
  f.info = m.info;
  // As a rectifying driver publishes for image_rect: the raw camera in K (here with a 17 % longer
  // focal length and an offset centre), the rectified one, which the images are, in P. A node that
  // projected with K would put the cloud's samples on the wrong pixels and publish a cloud 17 %
  // off depth_image_proc's, which uses P.
  f.info.K[0] *= 1.17;
  f.info.K[4] *= 1.17;
  f.info.K[2] += 6.0;
  f.info.K[5] -= 4.0;
  f.cloud = m.cloud;
  return f;
}

class NodeletHarness {
 public:
  NodeletHarness() {
    colour_ = nh_.advertise<sensor_msgs::Image>("rgb/image_rect_color", 10);
    info_ = nh_.advertise<sensor_msgs::CameraInfo>("rgb/camera_info", 10);
    sparse_ = nh_.advertise<sensor_msgs::Image>("sparse_depth/image_rect", 10);
    cloud_ = nh_.advertise<sensor_msgs::PointCloud2>("sparse_points", 10);
    subscribe_outputs();
    diagnostics_sub_ = nh_.subscribe<diagnostic_msgs::DiagnosticArray>(
        "/diagnostics", 50, [this](const diagnostic_msgs::DiagnosticArrayConstPtr& m) {
          std::lock_guard<std::mutex> lock(mutex_);
          for (const auto& status : m->status) diagnostics_[status.name] = status;
        });
    tf_.sendTransform(endoddc_ros::tof_transform(kMount, ros::Time::now()));
  }

  // Every output of every nodelet (and depth_image_proc's cloud of ours).
  void subscribe_outputs() {
    keep<sensor_msgs::Image>("dense_depth/image_rect", depth_);
    keep<sensor_msgs::CameraInfo>("dense_depth/camera_info", depth_info_);
    keep<sensor_msgs::PointCloud2>("dense_depth/points", dense_cloud_);
    keep<endoddc::CompletionStats>("endoddc/stats", stats_);
    keep<sensor_msgs::Image>("points/dense_depth/image_rect", points_depth_);
    keep<endoddc::CompletionStats>("endoddc_points/stats", points_stats_);
    keep<sensor_msgs::PointCloud2>("depth_image_proc/points", dip_cloud_);
    keep<endoddc::CompletionStats>("endoddc_broken/stats", broken_stats_);
  }
  void unsubscribe_outputs() { subscribers_.clear(); }

  // How many subscribers each input has (the manager's nodelets share one connection per topic).
  std::array<uint32_t, 4> input_subscribers() const {
    return {colour_.getNumSubscribers(), info_.getNumSubscribers(), sparse_.getNumSubscribers(),
            cloud_.getNumSubscribers()};
  }

  // A static transform under another name for the ToF frame (published when the test says so).
  void send_tof_alias(const std::string& child_frame) {
    auto t = endoddc_ros::tof_transform(kMount, ros::Time::now());
    t.child_frame_id = child_frame;
    tf_.sendTransform(t);
  }

  // Spins until `done` holds or `timeout_s` passes; returns `done()`.
  bool wait(const std::function<bool()>& done, double timeout_s) {
    const auto end = ros::WallTime::now() + ros::WallDuration(timeout_s);
    while (ros::ok() && ros::WallTime::now() < end) {
      ros::spinOnce();
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (done()) return true;
      }
      ros::WallDuration(0.01).sleep();
    }
    std::lock_guard<std::mutex> lock(mutex_);
    return done();
  }

  // The nodelets share the manager's process, whose subscriptions to a topic share one connection:
  // a count of 1 per input means they subscribed (lazily, once our subscribers reached them). A
  // little slack lets every nodelet's subscription complete before the first frame.
  bool connected() {
    const bool ok = wait([&] { return colour_.getNumSubscribers() >= 1 && sparse_.getNumSubscribers() >= 1 &&
                                      cloud_.getNumSubscribers() >= 1 && info_.getNumSubscribers() >= 1; }, 90.0);
    if (ok && !settled_) {
      wait([] { return false; }, 3.0);
      settled_ = true;
    }
    return ok;
  }

  void send(const TestFrame& f, bool with_info = true, bool with_cloud = true) {
    colour_.publish(f.colour);
    if (with_info) info_.publish(f.info);
    sparse_.publish(f.sparse);
    if (with_cloud) cloud_.publish(f.cloud);
  }

  template <typename M>
  using ByStamp = std::map<ros::Time, boost::shared_ptr<const M>>;
  ByStamp<sensor_msgs::Image> depth_, points_depth_;
  ByStamp<sensor_msgs::CameraInfo> depth_info_;
  ByStamp<sensor_msgs::PointCloud2> dense_cloud_, dip_cloud_;
  ByStamp<endoddc::CompletionStats> stats_, points_stats_, broken_stats_;
  std::map<std::string, diagnostic_msgs::DiagnosticStatus> diagnostics_;  // latest by name
  std::mutex mutex_;

 private:
  template <typename M>
  void keep(const std::string& topic, ByStamp<M>& into) {
    subscribers_.push_back(nh_.subscribe<M>(topic, 10, [this, &into](const boost::shared_ptr<const M>& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      into[m->header.stamp] = m;
    }));
  }

  ros::NodeHandle nh_;
  ros::Publisher colour_, info_, sparse_, cloud_;
  bool settled_ = false;
  std::vector<ros::Subscriber> subscribers_;
  ros::Subscriber diagnostics_sub_;
  tf2_ros::StaticTransformBroadcaster tf_;
};

NodeletHarness* harness = nullptr;
double next_stamp = 100.0;

// Publishes a good frame and waits for every output of both nodelets and depth_image_proc.
bool send_and_wait(const TestFrame& f) {
  harness->send(f);
  const auto t = f.colour.header.stamp;
  return harness->wait([&] {
    return harness->depth_.count(t) && harness->depth_info_.count(t) && harness->dense_cloud_.count(t) &&
           harness->stats_.count(t) && harness->points_depth_.count(t) && harness->dip_cloud_.count(t);
  }, 90.0);
}

std::vector<float> cloud_xyz(const sensor_msgs::PointCloud2& cloud) {
  std::vector<float> out;
  sensor_msgs::PointCloud2ConstIterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z");
  for (size_t i = 0; i < static_cast<size_t>(cloud.width) * cloud.height; ++i, ++x, ++y, ++z) {
    out.insert(out.end(), {*x, *y, *z});
  }
  return out;
}

TEST(DepthCompletionNodelet, CompletesFramesWithMatchingHeadersAndBoundedError) {
  ASSERT_TRUE(harness->connected()) << "the nodelets did not subscribe (lazy subscription)";
  for (int i = 0; i < 3; ++i) {
    const auto f = make_frame(i, next_stamp += 0.1);
    ASSERT_TRUE(send_and_wait(f)) << "frame " << i << ": an output is missing";
    const auto t = f.colour.header.stamp;
    const auto& depth = *harness->depth_.at(t);
    EXPECT_EQ(depth.encoding, enc::TYPE_32FC1);
    EXPECT_EQ(depth.header.frame_id, kCameraFrame);
    EXPECT_EQ(depth.width, static_cast<uint32_t>(kWidth));
    EXPECT_EQ(depth.height, static_cast<uint32_t>(kHeight));
    const auto& info = *harness->depth_info_.at(t);
    EXPECT_EQ(info.header.frame_id, kCameraFrame);
    EXPECT_EQ(info.K, f.info.K);
    const auto& cloud = *harness->dense_cloud_.at(t);
    EXPECT_EQ(cloud.header.frame_id, kCameraFrame);
    EXPECT_EQ(cloud.width * cloud.height, static_cast<uint32_t>(kWidth * kHeight));  // organised, stride 1
    const auto& stats = *harness->stats_.at(t);
    EXPECT_EQ(stats.sparse_points, 500u);
    EXPECT_TRUE(stats.self_check_ran);
    EXPECT_GT(stats.latency_total_ms, 0.0f);

    // Against ground truth: the shipped model at 500 points on a default-setting scene.
    const auto depth_mm = endoddc_ros::sparse_depth_mm_from_image(depth);
    const auto judged = (f.gt_mm > 0) & (depth_mm > 0);
    ASSERT_GT(judged.sum().item<int64_t>(), kHeight * kWidth / 2);
    const double mae = (depth_mm - f.gt_mm).abs().masked_select(judged).mean().item<double>();
    // The robot's alternative on the same frame and pixels: nearest fill of all its samples (the
    // nodelet's network sees nine tenths of them, the self-check holds the rest out).
    const auto nearest = endoddc::data::nearest_fill(f.sparse_mm.unsqueeze(0))[0];
    const double nearest_mae = (nearest - f.gt_mm).abs().masked_select(judged).mean().item<double>();
    std::cout << "frame " << i << ": MAE " << mae << " mm (nearest fill " << nearest_mae << " mm) over "
              << judged.sum().item<int64_t>() << " pixels\n";
    EXPECT_LT(mae, nearest_mae);

    // depth_image_proc's cloud from our depth and camera_info equals ours.
    const auto ours = cloud_xyz(cloud), theirs = cloud_xyz(*harness->dip_cloud_.at(t));
    ASSERT_EQ(ours.size(), theirs.size());
    int64_t compared = 0;
    for (size_t k = 0; k < ours.size(); ++k) {
      ASSERT_EQ(std::isnan(ours[k]), std::isnan(theirs[k])) << k;
      if (std::isnan(ours[k])) continue;
      EXPECT_NEAR(ours[k], theirs[k], 1e-4) << k;
      ++compared;
    }
    EXPECT_GT(compared, kHeight * kWidth);

    // The point-cloud input through the static TF gives the image input's depth.
    const auto via_points = endoddc_ros::sparse_depth_mm_from_image(*harness->points_depth_.at(t));
    EXPECT_TRUE(torch::equal(via_points > 0, depth_mm > 0));
    EXPECT_LT((via_points - depth_mm).abs().max().item<double>(), 0.1);  // 0.1 mm = 1e-4 m
  }
}

TEST(DepthCompletionNodelet, BadFramesAreDroppedAndGoodOnesStillServed) {
  ASSERT_TRUE(harness->connected());
  auto pause = [] { harness->wait([] { return false; }, 1.0); };
  const auto rejected_before = harness->stats_.rbegin()->second->frames_rejected;
  auto points_rejected_before = harness->points_stats_.rbegin()->second->frames_rejected;
  int bad = 0, good = 0;
  auto good_frame = [&](int i) {
    ASSERT_TRUE(send_and_wait(make_frame(i, next_stamp += 0.1))) << "a good frame after bad ones was not served";
    ++good;
  };
  auto bad_frame = [&](const std::function<void(TestFrame&)>& spoil, bool with_info = true) {
    auto f = make_frame(0, next_stamp += 0.1);
    spoil(f);
    harness->send(f, with_info);
    pause();
    ++bad;
  };
  good_frame(3);
  bad_frame([](TestFrame& f) { f.colour.encoding = enc::RGBA8; f.colour.step = kWidth * 4;
                               f.colour.data.resize(kHeight * kWidth * 4); });
  bad_frame([](TestFrame& f) { f.sparse.width = kWidth / 2; f.sparse.step /= 2; f.sparse.data.resize(f.sparse.data.size() / 2); });
  bad_frame([](TestFrame& f) {  // a negative depth
    const float negative = -0.02f;
    std::memcpy(f.sparse.data.data(), &negative, 4);
  });
  bad_frame([](TestFrame& f) {  // all NaN: no sparse sample
    const float nan = std::nanf("");
    for (size_t k = 0; k + 4 <= f.sparse.data.size(); k += 4) std::memcpy(f.sparse.data.data() + k, &nan, 4);
  });
  bad_frame([](TestFrame& f) {  // uncalibrated
    f.info.K.fill(0.0);
    f.info.P.fill(0.0);
  });
  const int synced_bad = bad;
  bad_frame([](TestFrame&) {}, /*with_info=*/false);     // no CameraInfo: never a frame
  // A cloud whose frame has no transform waits in tf2's filter and never becomes a frame; the
  // frames after it are served.
  auto nowhere = make_frame(0, next_stamp += 0.1);
  nowhere.cloud.header.frame_id = "nowhere";
  harness->send(nowhere);
  pause();
  good_frame(4);
  good_frame(5);
  EXPECT_FALSE(harness->points_depth_.count(nowhere.colour.header.stamp)) << "a cloud without a transform was completed";
  const auto& last = *harness->stats_.rbegin()->second;
  // Every synchronised bad frame was rejected (the one without CameraInfo never synchronised).
  EXPECT_GE(last.frames_rejected - rejected_before, static_cast<uint64_t>(synced_bad));
  const auto& points_last = *harness->points_stats_.rbegin()->second;
  EXPECT_GT(points_last.frames_rejected, points_rejected_before);  // the bad images, also seen by it
  EXPECT_EQ(good, 3);
}

}  // namespace

// The self-check on the running system: the broken network is flagged in ~stats and, after
// warn_after_frames (5) frames in a row, as a WARN on /diagnostics; the shipped model is not.
TEST(DepthCompletionNodelet, TheSelfCheckWarnsAboutABrokenNetworkOnly) {
  ASSERT_TRUE(harness->connected());
  for (int i = 0; i < 6; ++i) ASSERT_TRUE(send_and_wait(make_frame(6 + i, next_stamp += 0.1)));
  ASSERT_TRUE(harness->wait([] { return harness->broken_stats_.size() >= 5; }, 60.0));
  const auto& broken = *harness->broken_stats_.rbegin()->second;
  EXPECT_TRUE(broken.self_check_ran);
  EXPECT_TRUE(broken.self_check_model_worse);
  EXPECT_GE(broken.self_check_worse_in_a_row, 5u);
  auto level_of = [](const std::string& node, std::string& message) {
    for (const auto& [name, status] : harness->diagnostics_) {
      if (name.find(node + ":") != std::string::npos) {
        message = status.message;
        return static_cast<int>(status.level);
      }
    }
    return -1;
  };
  std::string message;
  ASSERT_TRUE(harness->wait([&] { return level_of("endoddc_broken", message) == diagnostic_msgs::DiagnosticStatus::WARN &&
                                         message.find("self-check") != std::string::npos; }, 10.0))
      << "broken network's diagnostics: level " << level_of("endoddc_broken", message) << " '" << message << "'";
  const auto& good = *harness->stats_.rbegin()->second;
  EXPECT_LT(good.self_check_worse_in_a_row, 5u);
  std::string good_message;
  harness->wait([] { return false; }, 1.5);  // one more diagnostics period
  std::lock_guard<std::mutex> lock(harness->mutex_);
  level_of("/endoddc", good_message);
  EXPECT_EQ(good_message.find("self-check"), std::string::npos) << good_message;
}

// The value a nodelet reports under `key` on /diagnostics ("" before its first report).
std::string diagnostic_value(const std::string& node, const std::string& key) {
  for (const auto& [name, status] : harness->diagnostics_) {
    if (name.find(node + ":") == std::string::npos) continue;
    for (const auto& kv : status.values) {
      if (kv.key == key) return kv.value;
    }
  }
  return "";
}

// dynamic_reconfigure's service with one int parameter; returns the config the server settled on.
dynamic_reconfigure::Config reconfigure_ints(const std::string& node,
                                             const std::vector<std::pair<std::string, int>>& values) {
  dynamic_reconfigure::Reconfigure srv;
  for (const auto& [name, value] : values) {
    dynamic_reconfigure::IntParameter p;
    p.name = name;
    p.value = value;
    srv.request.config.ints.push_back(p);
  }
  EXPECT_TRUE(ros::service::waitForService(node + "/set_parameters", ros::Duration(10.0)));
  EXPECT_TRUE(ros::service::call(node + "/set_parameters", srv));
  return srv.response.config;
}

int int_of(const dynamic_reconfigure::Config& config, const std::string& name) {
  for (const auto& p : config.ints) {
    if (p.name == name) return p.value;
  }
  return -999;
}

// The diffusion schedule is a runtime knob: the next frames use it and /diagnostics says so; a
// schedule the model cannot take (leading spacing needs steps that divide 1000) is refused and the
// knob snaps back.
TEST(DepthCompletionNodelet, TheDiffusionScheduleIsARuntimeKnob) {
  ASSERT_TRUE(harness->connected());
  auto config = reconfigure_ints("/endoddc_broken", {{"sampling_steps", 2}, {"start_step", 499}});
  EXPECT_EQ(int_of(config, "sampling_steps"), 2);
  ASSERT_TRUE(send_and_wait(make_frame(12, next_stamp += 0.1)));
  const std::string expected = "2 DDIM steps, leading spacing, from t = 499";
  EXPECT_TRUE(harness->wait([&] { return diagnostic_value("endoddc_broken", "diffusion") == expected; }, 10.0))
      << "reported '" << diagnostic_value("endoddc_broken", "diffusion") << "'";
  config = reconfigure_ints("/endoddc_broken", {{"sampling_steps", 3}, {"start_step", 0}});
  EXPECT_EQ(int_of(config, "sampling_steps"), 2);  // refused: 1000 % 3 != 0 with leading spacing
  EXPECT_EQ(int_of(config, "start_step"), 499);
  ASSERT_TRUE(send_and_wait(make_frame(13, next_stamp += 0.1)));
  harness->wait([] { return false; }, 1.5);  // one more diagnostics period
  std::lock_guard<std::mutex> lock(harness->mutex_);
  EXPECT_EQ(diagnostic_value("endoddc_broken", "diffusion"), expected);
}

// Unloading a nodelet while its worker completes a frame: the nodelet says it finishes the frame
// (on /rosout), the manager's service returns, the manager stays up and its other nodelets go on
// serving.
TEST(DepthCompletionNodelet, UnloadingWhileAFrameIsInFlightIsClean) {
  ASSERT_TRUE(harness->connected());
  std::atomic<bool> in_flight_said{false};
  ros::NodeHandle nh;
  const auto rosout = nh.subscribe<rosgraph_msgs::Log>("/rosout", 100, [&](const rosgraph_msgs::LogConstPtr& m) {
    if (m->msg.find("unloading while a frame is in flight") != std::string::npos) in_flight_said = true;
  });
  harness->wait([] { return false; }, 1.0);  // the /rosout connection
  // Frames back to back from another thread while the unload runs: the broken nodelet is always
  // busy (a completion takes ~100 ms here, a frame comes every 40 ms).
  std::atomic<bool> publishing{true};
  const auto frame = make_frame(14, 0.0);
  std::thread publisher([&] {
    double stamp = next_stamp;
    while (publishing) {
      auto f = frame;
      stamp += 0.1;
      for (auto* h : {&f.colour.header, &f.info.header, &f.sparse.header, &f.cloud.header}) h->stamp = ros::Time(stamp);
      harness->send(f);
      std::this_thread::sleep_for(std::chrono::milliseconds(40));
    }
  });
  harness->wait([] { return false; }, 0.5);
  nodelet::NodeletUnload unload;
  unload.request.name = "/endoddc_broken";
  const auto started = ros::WallTime::now();
  const bool called = ros::service::call("/manager/unload_nodelet", unload);
  const double unload_s = (ros::WallTime::now() - started).toSec();
  publishing = false;
  publisher.join();
  next_stamp += 100.0;
  ASSERT_TRUE(called);
  EXPECT_TRUE(unload.response.success);
  EXPECT_LT(unload_s, 30.0);
  EXPECT_TRUE(harness->wait([&] { return in_flight_said.load(); }, 10.0))
      << "the nodelet did not report a frame in flight at unload";
  // The other nodelets (and depth_image_proc) in the same manager still complete frames.
  for (int i = 0; i < 2; ++i) ASSERT_TRUE(send_and_wait(make_frame(17 + i, next_stamp += 0.1)));
  // It is gone: the manager refuses (its service handler fails the call).
  nodelet::NodeletUnload again;
  again.request.name = "/endoddc_broken";
  const bool called_again = ros::service::call("/manager/unload_nodelet", again);
  EXPECT_FALSE(called_again && again.response.success);
}

// A cloud whose transform comes after it is held, not dropped, and no callback waits for it: the
// cloud nodelet completes the frame once tf2 knows the transform, while the image nodelet serves
// the same frame at once.
TEST(DepthCompletionNodelet, ACloudWaitsForALateTransformWithoutBlocking) {
  ASSERT_TRUE(harness->connected());
  auto f = make_frame(20, next_stamp += 0.1);
  f.cloud.header.frame_id = "tof_late";
  harness->send(f);
  const auto t = f.colour.header.stamp;
  ASSERT_TRUE(harness->wait([&] { return harness->depth_.count(t) > 0; }, 60.0)) << "the image nodelet did not serve";
  harness->wait([] { return false; }, 1.0);
  {
    std::lock_guard<std::mutex> lock(harness->mutex_);
    EXPECT_FALSE(harness->points_depth_.count(t)) << "completed before its transform existed";
  }
  harness->send_tof_alias("tof_late");
  ASSERT_TRUE(harness->wait([&] { return harness->points_depth_.count(t) > 0; }, 60.0))
      << "the cloud was dropped instead of waiting for its transform";
  const auto via_points = endoddc_ros::sparse_depth_mm_from_image(*harness->points_depth_.at(t));
  const auto via_image = endoddc_ros::sparse_depth_mm_from_image(*harness->depth_.at(t));
  EXPECT_LT((via_points - via_image).abs().max().item<double>(), 0.1);
}

// Lazy both ways: with no subscriber on any output every nodelet leaves its inputs; a new
// subscriber brings the inputs, and the depth, back.
TEST(DepthCompletionNodelet, InputsFollowTheOutputsSubscribersBothWays) {
  ASSERT_TRUE(harness->connected());
  harness->unsubscribe_outputs();
  const bool left = harness->wait([] {
    const auto n = harness->input_subscribers();
    return n[0] == 0 && n[1] == 0 && n[2] == 0 && n[3] == 0;
  }, 30.0);
  const auto n = harness->input_subscribers();
  ASSERT_TRUE(left) << "inputs still subscribed with no output subscriber: colour " << n[0] << ", camera_info " << n[1]
                    << ", sparse depth " << n[2] << ", sparse points " << n[3];
  harness->subscribe_outputs();
  ASSERT_TRUE(harness->connected()) << "the inputs were not subscribed again";
  harness->wait([] { return false; }, 3.0);  // every nodelet's subscription, not only the first
  ASSERT_TRUE(send_and_wait(make_frame(21, next_stamp += 0.1))) << "no depth after subscribing again";
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "nodelet_rostest");
  NodeletHarness h;
  harness = &h;
  const int result = RUN_ALL_TESTS();
  harness = nullptr;
  return result;
}
