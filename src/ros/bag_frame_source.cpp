#include "endoddc_ros/bag_frame_source.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_msgs/TFMessage.h>

#include "endoddc/io/config_error.h"
#include "endoddc_ros/cloud_conversions.h"
#include "endoddc_ros/conversion_error.h"
#include "endoddc_ros/frame_input.h"
#include "endoddc_ros/image_conversions.h"

namespace endoddc_ros {
namespace {

// Messages kept per topic while their colour images are matched (a few seconds of a 30 Hz stream).
constexpr size_t kMaxBuffered = 128;

template <typename Ptr, typename Message>
void keep(std::deque<Ptr>& buffer, const Message& message) {
  buffer.push_back(message);
  if (buffer.size() > kMaxBuffered) buffer.pop_front();
}

// The buffered message whose header stamp is nearest to `t`, if within `tolerance_s`.
template <typename Ptr>
Ptr nearest(const std::deque<Ptr>& buffer, const ros::Time& t, double tolerance_s) {
  Ptr best;
  double best_gap = tolerance_s;
  for (const auto& m : buffer) {
    const double gap = std::abs(seconds_between(t, m->header.stamp));
    if (gap <= best_gap) {
      best = m;
      best_gap = gap;
    }
  }
  return best;
}

std::string stamp_text(const ros::Time& t) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6f", t.toSec());
  return buf;
}

}  // namespace

void BagSourceOptions::validate() const {
  auto fail = [](const std::string& what) { throw endoddc::io::ConfigError(what); };
  if (bags.empty()) fail("no bag given (--bag FILE)");
  for (const auto& b : bags) {
    if (!std::filesystem::is_regular_file(b)) fail("bag '" + b + "' does not exist");
  }
  if (!(gt_scale > 0.0) || !std::isfinite(gt_scale)) fail("--gt-scale must be positive");
  if (!(time_tolerance_s >= 0.0)) fail("--time-tolerance must be >= 0");
  if (!(window_s > 0.0)) fail("the matching window must be positive");
  if (max_frames < 0) fail("--frames must be >= 0 (0 = all)");
  for (const auto* topic : {&topics.colour, &topics.camera_info, &topics.sparse_image, &topics.ground_truth}) {
    if (topic->empty()) fail("topic names must not be empty");
  }
}

struct BagFrameSource::Reader {
  std::string name;  // the bag's file name, in frame ids
  rosbag::Bag bag;
  std::unique_ptr<rosbag::View> view;
  rosbag::View::iterator it, end;
  bool sparse_is_cloud = false;
  std::unique_ptr<tf2::BufferCore> tf;
  struct Pending {
    sensor_msgs::ImageConstPtr colour;
    ros::Time bag_time;
  };
  std::deque<Pending> pending;
  std::deque<sensor_msgs::CameraInfoConstPtr> infos;
  std::deque<sensor_msgs::ImageConstPtr> sparse_images, ground_truths;
  std::deque<sensor_msgs::PointCloud2ConstPtr> clouds;
};

BagFrameSource::BagFrameSource(BagSourceOptions options) : options_(std::move(options)) {
  options_.validate();
  if (!options_.warn) options_.warn = [](const std::string& m) { std::cerr << "warning: " << m << "\n"; };
  // Every bag opens now, so an unreadable file fails before the model loads.
  for (const auto& path : options_.bags) {
    rosbag::Bag probe(path, rosbag::bagmode::Read);
    probe.close();
  }
  // Recorded completions are few (what one replay published) and arrive in their own bag time, so
  // they are read up front and matched by header stamp.
  for (const auto& path : options_.recorded_bags) {
    rosbag::Bag bag(path, rosbag::bagmode::Read);
    for (const auto& m : rosbag::View(bag, rosbag::TopicQuery(options_.recorded_topic))) {
      if (auto image = m.instantiate<sensor_msgs::Image>()) recorded_[image->header.stamp] = image;
    }
  }
  if (!options_.recorded_bags.empty() && recorded_.empty()) {
    options_.warn("no depth image on " + options_.recorded_topic + " in the recorded bags");
  }
}

std::string BagFrameSource::recorded_name() const {
  return options_.recorded_bags.empty() ? "" : "recorded " + options_.recorded_topic;
}

BagFrameSource::~BagFrameSource() = default;

std::string BagFrameSource::describe() const {
  std::string text = options_.bags.size() == 1 ? "bag " : "bags ";
  for (size_t i = 0; i < options_.bags.size(); ++i) text += (i ? ", " : "") + options_.bags[i];
  const auto& t = options_.topics;
  return text + " (" + t.colour + ", " + t.camera_info + ", " + t.sparse_image + ", GT " + t.ground_truth + ")";
}

void BagFrameSource::skip(const std::string& id, const std::string& reason, int64_t BagSkipCounts::*counter) {
  ++(counts_.*counter);
  skips_.push_back({id, reason});
}

bool BagFrameSource::open_next_bag() {
  const auto& t = options_.topics;
  while (next_bag_ < options_.bags.size()) {
    const auto& path = options_.bags[next_bag_++];
    auto reader = std::make_unique<Reader>();
    reader->name = std::filesystem::path(path).filename().string();
    reader->bag.open(path, rosbag::bagmode::Read);

    std::map<std::string, std::string> types;  // topic -> message type
    {
      rosbag::View all(reader->bag);
      for (const auto* c : all.getConnections()) types[c->topic] = c->datatype;
    }
    std::string have;
    for (const auto& [topic, type] : types) have += (have.empty() ? "" : ", ") + topic + " (" + type + ")";
    if (have.empty()) have = "none";
    bool usable = true;
    for (const auto& [topic, what] : {std::pair<std::string, const char*>{t.colour, "colour images"},
                                      {t.camera_info, "camera info"},
                                      {t.sparse_image, "sparse depth"},
                                      {t.ground_truth, "ground truth"}}) {
      if (types.count(topic)) continue;
      options_.warn("bag '" + path + "' has no topic " + topic + " (" + what + "); its topics: " + have);
      if (topic == t.colour) usable = false;
    }
    if (!usable) continue;
    reader->sparse_is_cloud = types.count(t.sparse_image) && types[t.sparse_image] == "sensor_msgs/PointCloud2";
    if (reader->sparse_is_cloud) {
      // Static transforms never expire; dynamic ones are kept for the whole bag.
      rosbag::View span(reader->bag);
      const double length_s = (span.getEndTime() - span.getBeginTime()).toSec() + 10.0;
      reader->tf = std::make_unique<tf2::BufferCore>(ros::Duration(length_s));
      rosbag::View tf_view(reader->bag, rosbag::TopicQuery(std::vector<std::string>{"/tf_static", "/tf"}));
      for (const auto& m : tf_view) {
        const auto message = m.instantiate<tf2_msgs::TFMessage>();
        if (!message) continue;
        for (const auto& transform : message->transforms) {
          reader->tf->setTransform(transform, "bag", m.getTopic() == "/tf_static");
        }
      }
    }
    reader->view = std::make_unique<rosbag::View>(
        reader->bag, rosbag::TopicQuery(std::vector<std::string>{t.colour, t.camera_info, t.sparse_image, t.ground_truth}));
    reader->it = reader->view->begin();
    reader->end = reader->view->end();
    reader_ = std::move(reader);
    return true;
  }
  return false;
}

// Settles the oldest waiting colour images: a frame once every partner is there, a skip once
// the bag has moved past the window (or ended) without one.
void BagFrameSource::settle(bool at_end, const ros::Time& bag_now) {
  const auto& t = options_.topics;
  const double tolerance = options_.time_tolerance_s;
  auto& r = reader_;
  while (!r->pending.empty()) {
    const auto p = r->pending.front();
    const auto stamp = p.colour->header.stamp;
    const auto info = nearest(r->infos, stamp, tolerance);
    const auto gt = nearest(r->ground_truths, stamp, tolerance);
    sensor_msgs::ImageConstPtr sparse_image;
    sensor_msgs::PointCloud2ConstPtr cloud;
    if (r->sparse_is_cloud) {
      cloud = nearest(r->clouds, stamp, tolerance);
    } else {
      sparse_image = nearest(r->sparse_images, stamp, tolerance);
    }
    const bool complete = info && gt && (sparse_image || cloud);
    if (!complete && !at_end && (bag_now - p.bag_time).toSec() < options_.window_s) return;
    r->pending.pop_front();
    const std::string id = r->name + "@" + stamp_text(stamp);
    if (!gt) {
      skip(id, "no ground truth on " + t.ground_truth + " within " + std::to_string(tolerance) + " s",
           &BagSkipCounts::no_ground_truth);
      continue;
    }
    if (!sparse_image && !cloud) {
      skip(id, "no sparse depth on " + t.sparse_image + " within " + std::to_string(tolerance) + " s",
           &BagSkipCounts::no_sparse);
      continue;
    }
    if (!info) {
      skip(id, "no CameraInfo on " + t.camera_info + " within " + std::to_string(tolerance) + " s",
           &BagSkipCounts::no_camera_info);
      continue;
    }
    try {
      FrameChecks checks;
      checks.max_stamp_skew_s = tolerance;
      FrameInput frame;
      if (cloud) {
        geometry_msgs::TransformStamped camera_from_cloud;
        try {
          camera_from_cloud = r->tf->lookupTransform(p.colour->header.frame_id, cloud->header.frame_id, stamp);
        } catch (const tf2::TransformException& e) {
          throw ConversionError("no transform from '" + cloud->header.frame_id + "' to '" +
                                p.colour->header.frame_id + "' in the bag: " + e.what());
        }
        frame = frame_from_sparse_points(*p.colour, *info, cloud->header.stamp,
                                         points_mm_from_cloud(*cloud, camera_from_cloud), checks);
      } else {
        frame = frame_from_sparse_image(*p.colour, *info, *sparse_image, checks);
      }
      auto gt_mm = sparse_depth_mm_from_image(*gt) * options_.gt_scale;
      if (gt_mm.size(0) != p.colour->height || gt_mm.size(1) != p.colour->width) {
        throw ConversionError("ground truth is " + std::to_string(gt_mm.size(1)) + "x" + std::to_string(gt_mm.size(0)) +
                              ", the colour image " + std::to_string(p.colour->width) + "x" +
                              std::to_string(p.colour->height));
      }
      endoddc::eval::EvalFrame e;
      if (!options_.recorded_bags.empty()) {
        const auto recorded = recorded_.find(stamp);
        if (recorded == recorded_.end()) {
          skip(id, "no recorded completion on " + options_.recorded_topic, &BagSkipCounts::no_recorded);
          continue;
        }
        e.recorded_depth_mm = sparse_depth_mm_from_image(*recorded->second);
      }
      e.input = std::move(frame.input);
      e.gt_depth_mm = gt_mm;
      e.id = id;
      e.stamp_s = stamp.toSec();
      ready_.push_back(std::move(e));
    } catch (const std::exception& e) {
      skip(id, e.what(), &BagSkipCounts::unusable);
    }
  }
}

std::optional<endoddc::eval::EvalFrame> BagFrameSource::next() {
  const auto& t = options_.topics;
  auto& r = reader_;
  while (ready_.empty()) {
    if (options_.max_frames > 0 && yielded_ >= options_.max_frames) return std::nullopt;
    if (!r && !open_next_bag()) return std::nullopt;
    if (r->it == r->end) {
      settle(/*at_end=*/true, ros::Time());
      r.reset();
      continue;
    }
    const rosbag::MessageInstance& m = *r->it;
    const auto& topic = m.getTopic();
    if (topic == t.colour) {
      if (auto image = m.instantiate<sensor_msgs::Image>()) r->pending.push_back({image, m.getTime()});
    } else if (topic == t.camera_info) {
      if (auto info = m.instantiate<sensor_msgs::CameraInfo>()) keep(r->infos, info);
    } else if (topic == t.ground_truth) {
      if (auto image = m.instantiate<sensor_msgs::Image>()) keep(r->ground_truths, image);
    } else if (topic == t.sparse_image) {
      if (r->sparse_is_cloud) {
        if (auto cloud = m.instantiate<sensor_msgs::PointCloud2>()) keep(r->clouds, cloud);
      } else if (auto image = m.instantiate<sensor_msgs::Image>()) {
        keep(r->sparse_images, image);
      }
    }
    const auto bag_now = m.getTime();
    ++r->it;
    settle(/*at_end=*/false, bag_now);
  }
  if (options_.max_frames > 0 && yielded_ >= options_.max_frames) return std::nullopt;
  auto frame = std::move(ready_.front());
  ready_.pop_front();
  ++yielded_;
  return frame;
}

}  // namespace endoddc_ros
