#include "load_test/load_test_tool.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <vector>

#include <endoddc/CompletionStats.h>
#include <nlohmann/json.hpp>
#include <ros/ros.h>

#include "endoddc/synthetic/synthetic_colon_dataset.h"
#include "endoddc/eval/latency_stats.h"
#include "endoddc_ros/bag_topics.h"
#include "endoddc_ros/synthetic_bag.h"

namespace endoddc_ros {
namespace {

constexpr int64_t kDistinctFrames = 12;   // cycled through; the node sees a moving camera
constexpr double kMemorySampleS = 10.0;

// Resident memory of a process in MB, or -1 when it cannot be read.
double resident_mb(int64_t pid) {
  if (pid <= 0) return -1.0;
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;  // kB
  }
  return -1.0;
}

std::vector<SyntheticFrameMessages> render_frames(const LoadTestOptions& o) {
  endoddc::synthetic::SynthWriterOptions sequence;
  sequence.frames = kDistinctFrames;
  sequence.seed = 1000;
  sequence.height = o.height;
  sequence.width = o.width;
  sequence.sequence = true;
  const endoddc::synthetic::SyntheticColonDataset dataset(endoddc::synthetic::synthetic_sequence_options(sequence));
  std::vector<SyntheticFrameMessages> frames;
  for (int64_t i = 0; i < kDistinctFrames; ++i) {
    frames.push_back(sequence_frame_messages(dataset, i, o.points, /*sparse_seed=*/0, ros::Time(1.0), TofMount{},
                                             DepthEncoding::kMetres32, DepthEncoding::kMetres32));
  }
  return frames;
}

nlohmann::ordered_json latency_json(const endoddc::eval::LatencyStats& s) {
  return {{"median", s.median_ms}, {"p90", s.p90_ms}, {"p99", s.p99_ms}, {"max", s.max_ms}, {"count", s.count}};
}

class Driver {
 public:
  explicit Driver(const LoadTestOptions& o) : options_(o), frames_(render_frames(o)) {
    const BagTopics t;
    colour_ = nh_.advertise<sensor_msgs::Image>(t.colour, 5);
    info_ = nh_.advertise<sensor_msgs::CameraInfo>(t.camera_info, 5);
    sparse_ = nh_.advertise<sensor_msgs::Image>(t.sparse_image, 5);
    depth_ = nh_.subscribe<sensor_msgs::Image>("/dense_depth/image_rect", 5, &Driver::on_depth, this);
    stats_ = nh_.subscribe<endoddc::CompletionStats>(o.stats_topic, 50, &Driver::on_stats, this);
  }

  bool connected(double timeout_s) {
    return spin_until([&] { return colour_.getNumSubscribers() > 0 && sparse_.getNumSubscribers() > 0 &&
                                   info_.getNumSubscribers() > 0; }, timeout_s);
  }

  // Publishes frame k with a fresh stamp; returns the stamp.
  ros::Time publish(int64_t k) {
    auto f = frames_[static_cast<size_t>(k % kDistinctFrames)];
    const ros::Time stamp = ros::Time::now();
    for (auto* h : {&f.colour.header, &f.info.header, &f.sparse.header}) h->stamp = stamp;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      sent_[stamp] = ros::WallTime::now();
    }
    info_.publish(f.info);
    sparse_.publish(f.sparse);
    colour_.publish(f.colour);
    ++published_;
    return stamp;
  }

  template <typename Done>
  bool spin_until(Done done, double timeout_s) {
    const auto end = ros::WallTime::now() + ros::WallDuration(timeout_s);
    while (ros::ok() && ros::WallTime::now() < end) {
      ros::spinOnce();
      if (done()) return true;
      ros::WallDuration(0.002).sleep();
    }
    return done();
  }

  int run() {
    if (!connected(60.0)) {
      std::fprintf(stderr, "endoddc_load_test: the node did not subscribe within 60 s\n");
      return 1;
    }
    ros::WallDuration(1.0).sleep();
    // Calibration: one frame at a time (the first warms the network up and is not counted).
    std::vector<double> round_trip_ms;
    for (int64_t k = 0; k <= options_.calibration_frames; ++k) {
      const auto stamp = publish(k);
      if (!spin_until([&] { return latency_.count(stamp) > 0; }, 60.0)) {
        std::fprintf(stderr, "endoddc_load_test: no output for a calibration frame within 60 s\n");
        return 1;
      }
      if (k > 0) round_trip_ms.push_back(latency_.at(stamp));
    }
    const auto calibration = endoddc::eval::summarize_latency(round_trip_ms);
    const double sustainable_hz = 1000.0 / calibration.median_ms;
    const double rate_hz = options_.rate_factor * sustainable_hz;
    std::printf("calibration: %.1f ms median round trip -> %.2f Hz sustainable; overloading at %.2f Hz for %.0f s\n",
                calibration.median_ms, sustainable_hz, rate_hz, options_.duration_s);
    std::fflush(stdout);

    latency_.clear();
    const int64_t published_before = published_;
    const auto stats_before = last_stats_;
    const auto start = ros::WallTime::now();
    std::vector<std::pair<double, double>> memory;  // (s since start, MB)
    memory.push_back({0.0, resident_mb(options_.pid)});
    const ros::WallDuration period(1.0 / rate_hz);
    auto next_publish = start, next_memory = start + ros::WallDuration(kMemorySampleS);
    std::vector<std::pair<double, double>> timeline;  // (s since start, latency ms) per output
    int64_t k = options_.calibration_frames + 1;
    while (ros::ok() && (ros::WallTime::now() - start).toSec() < options_.duration_s) {
      const auto now = ros::WallTime::now();
      if (now >= next_publish) {
        publish(k++);
        next_publish += period;
      }
      if (now >= next_memory) {
        memory.push_back({(now - start).toSec(), resident_mb(options_.pid)});
        next_memory += ros::WallDuration(kMemorySampleS);
      }
      ros::spinOnce();
      ros::WallDuration(0.001).sleep();
    }
    spin_until([] { return false; }, 3.0);  // the last outputs
    memory.push_back({(ros::WallTime::now() - start).toSec(), resident_mb(options_.pid)});
    return report(calibration, sustainable_hz, rate_hz, published_ - published_before, stats_before, memory, start);
  }

 private:
  void on_depth(const sensor_msgs::ImageConstPtr& m) {
    const auto received = ros::WallTime::now();
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = sent_.find(m->header.stamp);
    if (it == sent_.end()) return;
    latency_[m->header.stamp] = (received - it->second).toSec() * 1000.0;
    received_at_[m->header.stamp] = received;
    sent_.erase(sent_.begin(), std::next(it));  // older frames were dropped by the node
  }
  void on_stats(const endoddc::CompletionStatsConstPtr& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    last_stats_ = *m;
  }

  int report(const endoddc::eval::LatencyStats& calibration, double sustainable_hz, double rate_hz, int64_t published,
             const endoddc::CompletionStats& before, const std::vector<std::pair<double, double>>& memory,
             const ros::WallTime& start) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<double> all, first_minute, last_minute;
    const double end_s = options_.duration_s;
    for (const auto& [stamp, ms] : latency_) {
      const double at = (received_at_[stamp] - start).toSec();
      all.push_back(ms);
      if (at < std::min(60.0, end_s / 5)) first_minute.push_back(ms);
      if (at > end_s - std::min(60.0, end_s / 5)) last_minute.push_back(ms);
    }
    if (all.empty()) {
      std::fprintf(stderr, "endoddc_load_test: the node published no depth under load\n");
      return 1;
    }
    const auto overall = endoddc::eval::summarize_latency(all);
    const auto early = endoddc::eval::summarize_latency(first_minute);
    const auto late = endoddc::eval::summarize_latency(last_minute);
    const auto& after = last_stats_;
    const uint64_t dropped = after.frames_dropped - before.frames_dropped;
    const uint64_t rejected = after.frames_rejected - before.frames_rejected;
    double mem_max = 0.0;
    for (const auto& m : memory) mem_max = std::max(mem_max, m.second);
    nlohmann::ordered_json j;
    j["duration_s"] = options_.duration_s;
    j["calibration_round_trip_ms"] = latency_json(calibration);
    j["sustainable_hz"] = sustainable_hz;
    j["publish_hz"] = rate_hz;
    j["published"] = published;
    j["outputs"] = overall.count;
    j["output_hz"] = static_cast<double>(overall.count) / options_.duration_s;
    j["dropped_by_node"] = dropped;
    j["rejected_by_node"] = rejected;
    j["latency_ms"] = latency_json(overall);
    j["latency_first_window_ms"] = latency_json(early);
    j["latency_last_window_ms"] = latency_json(late);
    j["rss_mb_start"] = memory.front().second;
    j["rss_mb_end"] = memory.back().second;
    j["rss_mb_max"] = mem_max;
    nlohmann::ordered_json samples = nlohmann::ordered_json::array();
    for (const auto& [t, mb] : memory) samples.push_back({t, mb});
    j["rss_mb_samples"] = samples;
    const auto text = j.dump(2);
    std::printf("%s\n", text.c_str());
    std::printf(
        "summary: %lld frames published at %.2f Hz (2x is %.2f Hz), %lld depth outputs (%.2f Hz), %llu dropped by "
        "the node (latest wins), %llu rejected; end-to-end latency median %.0f ms, p90 %.0f, p99 %.0f, max %.0f ms "
        "(first window p90 %.0f, last window p90 %.0f); RSS %.1f MB at start, %.1f MB at end, %.1f MB max\n",
        static_cast<long long>(published), rate_hz, 2 * sustainable_hz, static_cast<long long>(overall.count),
        static_cast<double>(overall.count) / options_.duration_s, static_cast<unsigned long long>(dropped),
        static_cast<unsigned long long>(rejected), overall.median_ms, overall.p90_ms, overall.p99_ms, overall.max_ms,
        early.p90_ms, late.p90_ms, memory.front().second, memory.back().second, mem_max);
    if (!options_.out_file.empty()) std::ofstream(options_.out_file) << text << "\n";
    return 0;
  }

  LoadTestOptions options_;
  std::vector<SyntheticFrameMessages> frames_;
  ros::NodeHandle nh_;
  ros::Publisher colour_, info_, sparse_;
  ros::Subscriber depth_, stats_;
  std::mutex mutex_;
  std::map<ros::Time, ros::WallTime> sent_;
  std::map<ros::Time, double> latency_;
  std::map<ros::Time, ros::WallTime> received_at_;
  endoddc::CompletionStats last_stats_;
  int64_t published_ = 0;
};

}  // namespace

int run_load_test(const LoadTestOptions& options) { return Driver(options).run(); }

}  // namespace endoddc_ros
