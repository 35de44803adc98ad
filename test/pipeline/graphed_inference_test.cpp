// CUDA-graph replay of the network: refused cleanly where it cannot run, and on a GPU equal to the
// eager forward it replaces (the `_CUDA` tests, skipped where libtorch sees no CUDA device).
#include "endoddc/pipeline/graphed_inference.h"

#include <gtest/gtest.h>

#include <iostream>

#include "endoddc/pipeline/completion_pipeline.h"
#include "pipeline/rendered_frame.h"
#include "support/tf32_off.h"

namespace endoddc::pipeline {
namespace {

// Random weights of `preset` (the same for every call) on `device`, with a spread in the coarse
// depth as a trained model has (an untrained ReLU head is near zero).
model::EndoDdc random_model(const std::string& preset, torch::Device device = torch::kCPU) {
  torch::manual_seed(11);
  model::EndoDdc model(model::preset(preset));
  {
    torch::NoGradGuard no_grad;
    model->named_parameters()["backbone.dep_dec0.0.bias"].fill_(30.0);
  }
  model->eval();
  model->to(device);
  return model;
}

PipelineOptions cuda_options(const std::string& precision, bool graphs) {
  PipelineOptions options;
  options.device = "cuda";
  options.precision = precision;
  options.cuda_graphs = graphs;
  options.network_height = 256;
  options.network_width = 320;
  options.min_depth_mm = 0.0;
  options.max_depth_mm = 1e6;
  return options;
}

double max_difference(const CompletionResult& a, const CompletionResult& b) {
  return (a.depth_mm - b.depth_mm).abs().max().item<double>();
}

TEST(GraphedInference, IsRefusedWithoutACudaDevice) {
  auto model = random_model("tiny");
  const auto why = graph_capture_obstacle(model, torch::Device(torch::kCPU));
  EXPECT_FALSE(why.empty());
  try {
    GraphedInference graph(model, torch::Device(torch::kCPU), Precision::kFp32, 1, 64, 96);
    ADD_FAILURE() << "captured a graph on the CPU";
  } catch (const GraphCaptureError& e) {
    EXPECT_EQ(std::string(e.what()), why);
  }
  // The model is untouched and still runs eagerly.
  EXPECT_EQ(model->infer(torch::zeros({1, 3, 64, 96}), torch::full({1, 1, 64, 96}, 30.0)).depth_mm.dim(), 4);
}

TEST(GraphedInference, DdimWithHostNoiseAtEveryStepIsRefused_CUDA) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device";
  auto options = model::preset("tiny");
  options.diffusion.eta = 0.5;
  model::EndoDdc model(options);
  model->to(torch::kCUDA);
  const auto why = graph_capture_obstacle(model, torch::Device(torch::kCUDA));
  EXPECT_NE(why.find("eta"), std::string::npos) << why;
  EXPECT_TRUE(graph_capture_obstacle(random_model("tiny", torch::kCUDA), torch::Device(torch::kCUDA)).empty());
}

// The paper preset at 256x320, fp32 and bf16: the replayed graph gives the eager depth for the
// captured frame, for a different frame (the static inputs really are refreshed), and again after
// the schedule changes (a new capture).
TEST(GraphedInference, ReplayEqualsEagerForEveryFrame_CUDA) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device";
  const auto a = render_frame(256, 320, 500, 3).input, b = render_frame(256, 320, 500, 4).input;
  for (const std::string precision : {"fp32", "bf16"}) {
    // A wrapped model stays on its own device: both are put on the GPU first.
    CompletionPipeline eager(random_model("paper", torch::kCUDA), cuda_options(precision, false));
    CompletionPipeline graphed(random_model("paper", torch::kCUDA), cuda_options(precision, true));
    ASSERT_TRUE(graphed.device().is_cuda());
    EXPECT_EQ(graphed.graph_status().rfind("not captured", 0), 0u) << graphed.graph_status();
    const auto eager_a = eager.complete(a), eager_b = eager.complete(b);
    const auto graph_a = graphed.complete(a);
    ASSERT_TRUE(graph_a.graph_replayed) << graphed.graph_status();
    EXPECT_EQ(graphed.graph_status(), "replaying a graph for 1x3x256x320");
    const auto graph_b = graphed.complete(b);
    EXPECT_TRUE(graph_b.graph_replayed);
    // The same kernels on the same inputs: equal up to the order of cuDNN's atomics, if any.
    EXPECT_LE(max_difference(graph_a, eager_a), 1e-3) << precision;
    EXPECT_LE(max_difference(graph_b, eager_b), 1e-3) << precision;
    EXPECT_GT(max_difference(graph_a, graph_b), 0.1) << precision << ": the second frame gave the first one's depth";
    std::cout << precision << ": |graph - eager| max " << max_difference(graph_a, eager_a) << " and "
              << max_difference(graph_b, eager_b) << " mm\n";

    DiffusionSampling two_steps;
    two_steps.steps = 2;
    two_steps.spacing = "trailing";
    eager.set_sampling(two_steps);
    graphed.set_sampling(two_steps);
    const auto graph_short = graphed.complete(a);
    EXPECT_TRUE(graph_short.graph_replayed);
    EXPECT_LE(max_difference(graph_short, eager.complete(a)), 1e-3) << precision << ", 2 steps";
    EXPECT_GT(max_difference(graph_short, graph_a), 0.0) << "the old schedule's graph replayed";
  }
}

TEST(GraphedInference, OtherSizesAreNotReplayed_CUDA) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device";
  auto model = random_model("small", torch::kCUDA);
  GraphedInference graph(model, torch::Device(torch::kCUDA), Precision::kFp32, 1, 128, 160);
  EXPECT_TRUE(graph.matches(1, 128, 160));
  EXPECT_FALSE(graph.matches(1, 256, 320));
  EXPECT_FALSE(graph.matches(2, 128, 160));
  const auto cuda = torch::TensorOptions().device(torch::kCUDA);
  EXPECT_THROW(graph.run(torch::zeros({1, 3, 256, 320}, cuda), torch::zeros({1, 1, 256, 320}, cuda)), c10::Error);
  torch::manual_seed(2);
  const auto rgb = torch::randn({1, 3, 128, 160}, cuda);
  const auto sparse = 50.0 * (torch::rand({1, 1, 128, 160}, cuda) < 0.02).to(torch::kFloat);
  const auto replayed = graph.run(rgb, sparse).clone();
  const auto eager = model->infer(rgb, sparse).depth_mm;
  EXPECT_LE((replayed - eager).abs().max().item<double>(), 1e-3);
}

// Channels-last on every stage with a graph on top: the eager NCHW depth, within the float32
// rounding of other convolution kernels (as ChannelsLastStagesGiveTheSameDepth on the CPU).
TEST(GraphedInference, ChannelsLastUnderAGraphGivesTheEagerDepth_CUDA) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device";
  const test::Tf32Off true_fp32;
  const auto frame = render_frame(256, 320, 500, 5).input;
  auto options = cuda_options("fp32", false);
  options.model = "small";
  torch::manual_seed(11);
  CompletionPipeline plain(options);
  options.cuda_graphs = true;
  options.channels_last = {"backbone", "gru", "diffusion", "spn"};
  torch::manual_seed(11);
  CompletionPipeline fast(options);
  for (auto* pipeline : {&plain, &fast}) {
    torch::NoGradGuard no_grad;
    pipeline->model()->named_parameters()["backbone.dep_dec0.0.bias"].fill_(30.0);
  }
  const auto reference = plain.complete(frame), out = fast.complete(frame);
  ASSERT_TRUE(out.graph_replayed) << fast.graph_status();
  const double scale = std::max(1.0, reference.depth_mm.abs().max().item<double>());
  EXPECT_LE(max_difference(out, reference), 2e-3 * scale);
}

}  // namespace
}  // namespace endoddc::pipeline
