// Bags from synthetic sequences, the BagFrameSource that reads them with the nodelet's
// conversions, and endoddc_evaluate_bag on them: the same numbers as evaluating the sequence
// directly, the evaluator's files and fields, and bags whose topics are missing or misnamed.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>

#include "data/temp_dir.h"
#include "endoddc/synthetic/synthetic_colon_dataset.h"
#include "endoddc/eval/evaluator.h"
#include "endoddc_ros/bag_frame_source.h"
#include "endoddc_ros/synthetic_bag.h"
#include "evaluate_bag/evaluate_bag_tool.h"

namespace endoddc_ros {
namespace {

using Json = nlohmann::json;
namespace fs = std::filesystem;

// The shipped model's own network size: 500 points are 2.4 % of the pixels, as in training.
constexpr int64_t kHeight = 128, kWidth = 160, kFrames = 5;

SyntheticBagOptions bag_options(const std::string& file) {
  SyntheticBagOptions o;
  o.out_file = file;
  o.sequence.frames = kFrames;
  o.sequence.seed = 1000;
  o.sequence.height = kHeight;
  o.sequence.width = kWidth;
  o.sequence.frame_rate_hz = 10.0;
  return o;
}

// The bag's messages on `topic`, in order.
template <typename M>
std::vector<boost::shared_ptr<M>> read_topic(const std::string& file, const std::string& topic) {
  rosbag::Bag bag(file, rosbag::bagmode::Read);
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  std::vector<boost::shared_ptr<M>> out;
  for (const auto& m : view) out.push_back(m.instantiate<M>());
  return out;
}

struct ToolRun {
  int code = 0;
  std::string out, err;
};

ToolRun evaluate_bag(std::vector<std::string> args) {
  args.insert(args.begin(), "endoddc_evaluate_bag");
  args.insert(args.end(), {"--threads", "1", "--quiet"});
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream out, err;
  ToolRun r;
  r.code = evaluate_bag_main(static_cast<int>(argv.size()), argv.data(), out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

Json read_json(const std::string& path) {
  std::ifstream in(path);
  return Json::parse(in);
}

class BagTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new endoddc::test::TempDir("bag_evaluation");
    bag_ = dir_->file("sequence.bag");
    report_ = write_synthetic_bag(bag_options(bag_));
  }
  static void TearDownTestSuite() { delete dir_; }

  static endoddc::test::TempDir* dir_;
  static std::string bag_;
  static SyntheticBagReport report_;
};
endoddc::test::TempDir* BagTest::dir_ = nullptr;
std::string BagTest::bag_;
SyntheticBagReport BagTest::report_;

TEST_F(BagTest, HoldsEveryTopicStampedAtTheFrameRate) {
  EXPECT_EQ(report_.frames, kFrames);
  EXPECT_NEAR(report_.duration_s, (kFrames - 1) / 10.0, 1e-9);
  const BagTopics topics;
  const auto colour = read_topic<sensor_msgs::Image>(bag_, topics.colour);
  const auto info = read_topic<sensor_msgs::CameraInfo>(bag_, topics.camera_info);
  const auto sparse = read_topic<sensor_msgs::Image>(bag_, topics.sparse_image);
  const auto cloud = read_topic<sensor_msgs::PointCloud2>(bag_, topics.sparse_points);
  const auto gt = read_topic<sensor_msgs::Image>(bag_, topics.ground_truth);
  const auto tf = read_topic<tf2_msgs::TFMessage>(bag_, "/tf_static");
  ASSERT_EQ(colour.size(), static_cast<size_t>(kFrames));
  ASSERT_EQ(info.size(), colour.size());
  ASSERT_EQ(sparse.size(), colour.size());
  ASSERT_EQ(cloud.size(), colour.size());
  ASSERT_EQ(gt.size(), colour.size());
  ASSERT_EQ(tf.size(), 1u);
  EXPECT_EQ(tf[0]->transforms.at(0).child_frame_id, "tof");
  for (int64_t i = 0; i < kFrames; ++i) {
    const ros::Time stamp = ros::Time(1.0) + ros::Duration(i / 10.0);
    EXPECT_EQ(colour[i]->header.stamp, stamp);
    for (const auto& h : {info[i]->header, sparse[i]->header, cloud[i]->header, gt[i]->header}) EXPECT_EQ(h.stamp, stamp);
    EXPECT_EQ(colour[i]->encoding, "rgb8");
    EXPECT_EQ(colour[i]->height, static_cast<uint32_t>(kHeight));
    EXPECT_EQ(sparse[i]->encoding, "32FC1");
    EXPECT_EQ(gt[i]->encoding, "32FC1");
    EXPECT_EQ(cloud[i]->header.frame_id, "tof");
    EXPECT_EQ(colour[i]->header.frame_id, "camera_optical_frame");
    // Every sample is in the image and in the cloud: 500 of them.
    const auto sparse_mm = sparse_depth_mm_from_image(*sparse[i]);
    EXPECT_EQ((sparse_mm > 0).sum().item<int64_t>(), 500);
    EXPECT_EQ(static_cast<int64_t>(cloud[i]->width) * cloud[i]->height, 500);
  }
}

TEST_F(BagTest, EvaluatingTheBagEqualsEvaluatingTheSequenceItself) {
  // The same frames straight from the renderer, with the evaluator drawing the same 500 samples
  // (seed 43 by frame index): the bag's round trip through messages and the nodelet's conversions
  // changes nothing but float rounding of metres.
  endoddc::pipeline::CompletionPipeline pipeline(endoddc::pipeline::PipelineOptions{});
  endoddc::eval::EvaluatorOptions direct_options;
  direct_options.points = 500;
  direct_options.seed = 43;
  auto sequence = bag_options(bag_).sequence;
  sequence.sequence = true;
  endoddc::data::SampleProcessing raw;
  raw.sparse.reset();
  endoddc::eval::DatasetFrameSource direct_source(
      endoddc::synthetic::SyntheticColonDataset(endoddc::synthetic::synthetic_sequence_options(sequence), raw), "sequence");
  const auto direct = endoddc::eval::Evaluator(pipeline, direct_options).run(direct_source);

  endoddc::eval::EvaluatorOptions bag_eval;
  bag_eval.points = 0;  // the bag's own samples
  BagSourceOptions source_options;
  source_options.bags = {bag_};
  BagFrameSource image_source(source_options);
  const auto from_bag = endoddc::eval::Evaluator(pipeline, bag_eval).run(image_source);
  ASSERT_EQ(from_bag.frames, kFrames);
  ASSERT_EQ(direct.frames, kFrames);
  EXPECT_NEAR(from_bag.model_summary.metrics.rmse, direct.model_summary.metrics.rmse, 1e-3);
  EXPECT_NEAR(from_bag.model_summary.metrics.mae, direct.model_summary.metrics.mae, 1e-3);
  for (size_t b = 0; b < direct.baselines.size(); ++b) {
    EXPECT_NEAR(from_bag.baselines[b].metrics.rmse, direct.baselines[b].metrics.rmse, 1e-3) << direct.baselines[b].name;
  }
  // The stamps reach the records (the plots' time axis).
  EXPECT_DOUBLE_EQ(from_bag.records.front().stamp_s, 1.0);

  // The ToF cloud in its own frame, moved with the bag's /tf_static, gives the same completion.
  source_options.topics.sparse_image = BagTopics{}.sparse_points;
  BagFrameSource cloud_source(source_options);
  const auto from_cloud = endoddc::eval::Evaluator(pipeline, bag_eval).run(cloud_source);
  ASSERT_EQ(from_cloud.frames, kFrames);
  EXPECT_NEAR(from_cloud.model_summary.metrics.rmse, from_bag.model_summary.metrics.rmse, 0.02);
  EXPECT_NEAR(from_cloud.sparse_count, from_bag.sparse_count, 5.0);  // a few points may round to one pixel
}

TEST_F(BagTest, TheToolWritesTheEvaluatorsFilesWithinBounds) {
  const auto out = dir_->file("eval");
  const auto r = evaluate_bag({"--bag", bag_, "--out", out, "--panels", "1", "--sweep", "50,500"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto summary = read_json(out + "/summary.json");
  EXPECT_EQ(summary["frames"], kFrames);
  EXPECT_EQ(summary["points"], 0);
  for (const auto* key : {"rmse_mm", "mae_mm", "rel", "delta1", "latency_ms", "sampling", "plots"}) {
    EXPECT_TRUE(summary.contains(key)) << key;
  }
  for (const auto* name : {"nearest", "ip_basic"}) {
    for (const auto* key : {"rmse_mm", "mae_mm", "rel", "delta1", "latency_ms"}) {
      EXPECT_TRUE(summary["baselines"][name].contains(key)) << name << "." << key;
    }
  }
  EXPECT_TRUE(summary["sweep"].contains("50"));
  EXPECT_TRUE(summary["sweep"].contains("500"));
  // The shipped model on an unseen scene at its own size: a few millimetres, and better than
  // nearest fill from the same 500 samples.
  const double rmse = summary["rmse_mm"], nearest = summary["baselines"]["nearest"]["rmse_mm"];
  EXPECT_GT(rmse, 0.0);
  EXPECT_LT(rmse, 5.0);
  EXPECT_LT(rmse, nearest);
  EXPECT_GT(double(summary["delta1"]), 0.9);
  std::ifstream csv(out + "/frames.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("index,id,method,rmse_mm,mae_mm", 0), 0u) << header;
  int rows = 0;
  for (std::string line; std::getline(csv, line);) rows += line.empty() ? 0 : 1;
  EXPECT_EQ(rows, kFrames * 3);  // the model and two baselines per frame
  for (const auto* file : {"metrics_over_time.png", "error_strip.png"}) {
    EXPECT_GT(fs::file_size(out + "/" + file), 1000u) << file;
  }
  EXPECT_NE(r.out.find("sequence.bag"), std::string::npos) << r.out;
}

TEST_F(BagTest, MissingTopicsAreNamedAndAnEmptyEvaluationFails) {
  // A misnamed ground-truth topic: the warning lists what the bag has; nothing can be evaluated.
  auto r = evaluate_bag({"--bag", bag_, "--out", dir_->file("nogt"), "--gt-topic", "/depth/gt"});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("has no topic /depth/gt"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("/ground_truth/depth (sensor_msgs/Image)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no frame evaluated"), std::string::npos) << r.err;
  // A misnamed colour topic.
  r = evaluate_bag({"--bag", bag_, "--out", dir_->file("nocolour"), "--colour-topic", "/camera/image"});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("has no topic /camera/image"), std::string::npos) << r.err;
  // Not a bag at all.
  endoddc::test::write_text(dir_->file("not.bag"), "hello");
  r = evaluate_bag({"--bag", dir_->file("not.bag"), "--out", dir_->file("notbag")});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("error"), std::string::npos) << r.err;
}

TEST_F(BagTest, FramesWithoutGroundTruthOrSparseDepthAreCountedAndSkipped) {
  // A copy of the bag without the GT of frame 1 and the sparse depth of frame 3.
  const auto holes = dir_->file("holes.bag");
  {
    rosbag::Bag in(bag_, rosbag::bagmode::Read), out(holes, rosbag::bagmode::Write);
    const BagTopics t;
    for (const auto& m : rosbag::View(in)) {
      const auto stamp = m.getTime();
      if (m.getTopic() == t.ground_truth && stamp == ros::Time(1.1)) continue;
      if (m.getTopic() == t.sparse_image && stamp == ros::Time(1.3)) continue;
      out.write(m.getTopic(), stamp, m);
    }
  }
  BagSourceOptions options;
  options.bags = {holes};
  BagFrameSource source(options);
  std::set<int64_t> tenths;  // stamps in tenths of a second
  while (auto frame = source.next()) tenths.insert(std::llround(frame->stamp_s * 10));
  EXPECT_EQ(tenths, (std::set<int64_t>{10, 12, 14}));
  EXPECT_EQ(source.skip_counts().no_ground_truth, 1);
  EXPECT_EQ(source.skip_counts().no_sparse, 1);
  ASSERT_EQ(source.skips().size(), 2u);

  const auto r = evaluate_bag({"--bag", holes, "--out", dir_->file("holes"), "--baselines", "none"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto summary = read_json(dir_->file("holes") + "/summary.json");
  EXPECT_EQ(summary["frames"], 3);
  EXPECT_EQ(summary["skipped"], 2);
  EXPECT_NE(r.err.find("2 colour frames had no ground truth, sparse depth or CameraInfo"), std::string::npos) << r.err;
}

TEST_F(BagTest, ARecordedCompletionIsJudgedInsteadOfThePipeline) {
  // "Recorded outputs" that are the ground truth itself, for all frames but the last (a drop).
  const auto recorded = dir_->file("recorded.bag");
  {
    rosbag::Bag out(recorded, rosbag::bagmode::Write);
    const auto gt = read_topic<sensor_msgs::Image>(bag_, BagTopics{}.ground_truth);
    for (size_t i = 0; i + 1 < gt.size(); ++i) out.write("/dense_depth/image_rect", ros::Time(500.0 + i), *gt[i]);
  }
  const auto r = evaluate_bag({"--bag", bag_, "--recorded", recorded, "--out", dir_->file("recorded")});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto summary = read_json(dir_->file("recorded") + "/summary.json");
  EXPECT_EQ(summary["frames"], kFrames - 1);
  EXPECT_EQ(summary["skipped"], 1);
  EXPECT_EQ(summary["model"], "recorded /dense_depth/image_rect");
  EXPECT_LT(double(summary["rmse_mm"]), 1e-3);  // the GT against itself, through 32FC1 metres
  EXPECT_GT(double(summary["baselines"]["nearest"]["rmse_mm"]), 0.1);
  // The baselines get the samples the node kept (its self-check held a tenth out, by default);
  // told that it held none out, they get them all and fill better.
  const auto all = evaluate_bag({"--bag", bag_, "--recorded", recorded, "--recorded-self-check", "false", "--out",
                                 dir_->file("recorded_all")});
  ASSERT_EQ(all.code, 0) << all.err;
  const auto all_summary = read_json(dir_->file("recorded_all") + "/summary.json");
  EXPECT_LT(double(all_summary["baselines"]["nearest"]["mae_mm"]), double(summary["baselines"]["nearest"]["mae_mm"]));
  // The evaluator's own samples cannot match what the recording was completed from.
  const auto drawn = evaluate_bag({"--bag", bag_, "--recorded", recorded, "--points", "500", "--out",
                                   dir_->file("recorded_drawn")});
  EXPECT_NE(drawn.code, 0);
  EXPECT_NE(drawn.err.find("'points' must be 0"), std::string::npos) << drawn.err;
}

}  // namespace
}  // namespace endoddc_ros
