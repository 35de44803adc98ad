// CompletionPipeline on the tiny preset: frames of any size in, depth at the camera's resolution out,
// typed errors for bad frames, and the same depth through every input route.
#include "endoddc/pipeline/completion_pipeline.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "endoddc/common/autocast_state.h"
#include "endoddc/data/random.h"
#include "endoddc/data/sparse_sampling.h"
#include "endoddc/diffusion/noise_schedule.h"
#include "endoddc/io/config_error.h"
#include "endoddc/model/model_weights.h"
#include "endoddc/pipeline/projection.h"
#include "endoddc/synthetic/synthetic_colon.h"
#include "pipeline/rendered_frame.h"

namespace endoddc::pipeline {
namespace {

RenderedFrame make_frame(int64_t height, int64_t width, int64_t points = 300, uint64_t seed = 3) {
  return render_frame(height, width, points, seed);
}

model::EndoDdc make_model() {
  torch::manual_seed(9);
  model::EndoDdc model(model::preset("tiny"));
  torch::NoGradGuard no_grad;
  // An untrained ReLU head is near zero; a bias puts the coarse depth inside the valid range.
  model->named_parameters()["backbone.dep_dec0.0.bias"].fill_(30.0);
  return model;
}

PipelineOptions options_for(int64_t height, int64_t width, FitMode fit = FitMode::kCrop) {
  PipelineOptions options;
  options.network_height = height;
  options.network_width = width;
  options.fit = fit;
  options.min_depth_mm = 0.0;
  options.max_depth_mm = 1e6;
  return options;
}

TEST(CompletionPipeline, CompletesAFrameAtTheNetworkSize) {
  CompletionPipeline pipeline(make_model(), options_for(64, 96));
  const auto frame = make_frame(64, 96);
  const auto out = pipeline.complete(frame.input);
  EXPECT_EQ(out.depth_mm.sizes(), (std::vector<int64_t>{64, 96}));
  EXPECT_EQ(out.depth_mm.scalar_type(), torch::kFloat);
  EXPECT_EQ(out.valid.scalar_type(), torch::kBool);
  EXPECT_TRUE(out.valid.any().item<bool>());
  EXPECT_TRUE(torch::isfinite(out.depth_mm).all().item<bool>());
  EXPECT_TRUE((out.depth_mm.masked_select(out.valid.logical_not()) == 0).all().item<bool>());
  EXPECT_EQ(out.K, frame.input.K);
  EXPECT_EQ(out.sparse_count, (frame.input.sparse_depth_mm > 0).sum().item<int64_t>());
  for (const auto stage : {PipelineStage::kPreprocess, PipelineStage::kBackbone, PipelineStage::kGru,
                           PipelineStage::kDiffusion, PipelineStage::kSpn, PipelineStage::kPostprocess}) {
    EXPECT_GT(out.timings.ms(stage), 0.0) << stage_name(stage);
  }
  double sum = 0;
  for (double ms : out.timings.stage_ms) sum += ms;
  EXPECT_GE(out.timings.total_ms, sum);
}

TEST(CompletionPipeline, OutputIsOnTheCameraGridWhateverTheNetworkSize) {
  const auto frame = make_frame(90, 150);  // 3:5, network 64x96 is 2:3
  for (const auto fit : {FitMode::kCrop, FitMode::kPad}) {
    // The network's support alone (a correction can push an untrained network's depth below 0).
    auto options = options_for(64, 96, fit);
    options.sample_correction.enabled = false;
    CompletionPipeline pipeline(make_model(), options);
    const auto out = pipeline.complete(frame.input);
    ASSERT_EQ(out.depth_mm.sizes(), (std::vector<int64_t>{90, 150}));
    const FrameGeometry geometry(90, 150, 64, 96, fit);
    // Exactly the pixels the network sees are valid (the depth range is open here).
    const auto support = geometry.depth_to_input(torch::ones({1, 64, 96})).valid[0];
    EXPECT_TRUE(torch::equal(out.valid, support)) << "fit " << static_cast<int>(fit);
    if (fit == FitMode::kPad) EXPECT_TRUE(out.valid.all().item<bool>());
    if (fit == FitMode::kCrop) EXPECT_FALSE(out.valid.all().item<bool>());
  }
}

TEST(CompletionPipeline, ResidualIsTheNetworksErrorAtTheSparseSamples) {
  auto network_only = options_for(64, 96);
  network_only.sample_correction.enabled = false;
  network_only.fine_detail.enabled = false;
  CompletionPipeline pipeline(make_model(), network_only);
  const auto frame = make_frame(64, 96);
  const auto out = pipeline.complete(frame.input);
  // With the correction the output returns the samples, but the residual still judges the network.
  CompletionPipeline corrected(make_model(), options_for(64, 96));
  const auto fixed = corrected.complete(frame.input);
  EXPECT_DOUBLE_EQ(fixed.residual.median_abs_mm, out.residual.median_abs_mm);
  EXPECT_GT(out.residual.median_abs_mm, 0.1);
  const auto at = (frame.input.sparse_depth_mm > 0) & out.valid;
  const auto errors =
      std::get<0>((out.depth_mm.masked_select(at) - frame.input.sparse_depth_mm.masked_select(at)).abs().sort());
  ASSERT_EQ(out.residual.count, errors.size(0));
  const int64_t n = errors.size(0);
  EXPECT_DOUBLE_EQ(out.residual.median_abs_mm, errors[(n + 1) / 2 - 1].item<double>());
  EXPECT_DOUBLE_EQ(out.residual.p90_abs_mm, errors[static_cast<int64_t>(std::ceil(0.9 * n)) - 1].item<double>());
  EXPECT_LE(out.residual.median_abs_mm, out.residual.p90_abs_mm);
}

// One path: the output is the network's (both camera-resolution steps off) corrected at the
// camera's resolution with the samples the network was given, then blended toward their
// interpolation where they are dense.
TEST(CompletionPipeline, SampleCorrectionRunsOnTheNetworksDepthAtTheCameraResolution) {
  const auto frame = make_frame(90, 150, 800);
  auto network_only = options_for(64, 96);
  network_only.sample_correction.enabled = false;
  network_only.fine_detail.enabled = false;
  const auto raw = CompletionPipeline(make_model(), network_only).complete(frame.input);
  const auto out = CompletionPipeline(make_model(), options_for(64, 96)).complete(frame.input);
  const FrameGeometry geometry(90, 150, 64, 96, FitMode::kCrop);
  const double network_pixel_px = 1.0 / std::min(geometry.scale_x(), geometry.scale_y());
  const auto sparse = frame.input.sparse_depth_mm.unsqueeze(0);
  const auto supported = raw.supported.unsqueeze(0);
  // The correction, then the blend toward the samples' interpolation (fine_detail.h).
  const auto corrected =
      correct_with_samples(raw.depth_mm.unsqueeze(0), supported, sparse, SampleCorrectionOptions{}, network_pixel_px);
  const auto expected = add_fine_detail(corrected.depth_mm, supported, sparse, data::SampleTriangulation((sparse > 0) & supported),
                                        network_pixel_px, FineDetailOptions{})[0];
  EXPECT_TRUE(torch::allclose(out.depth_mm, torch::where(out.valid, expected, torch::zeros_like(expected))));
  const auto at = (frame.input.sparse_depth_mm > 0) & out.valid;
  const auto judged = out.valid & raw.valid & (frame.gt_mm > 0);
  const double gt_error_raw = (raw.depth_mm - frame.gt_mm).masked_select(judged).abs().mean().item<double>();
  const double gt_error = (out.depth_mm - frame.gt_mm).masked_select(judged).abs().mean().item<double>();
  EXPECT_LT(gt_error, 0.5 * gt_error_raw);  // an untrained network: the samples carry the frame
  // Every sample but the few the outlier test ignores returns its measurement (this untrained
  // network's residuals are rough enough to make about 2 % of the clean samples look like outliers).
  const auto returned = ((out.depth_mm - frame.input.sparse_depth_mm).abs() < 1e-4) & at;
  EXPECT_GE(returned.sum().item<double>(), 0.97 * at.sum().item<double>());
}

TEST(CompletionPipeline, DepthOutsideTheRangeIsInvalid) {
  auto options = options_for(64, 96);
  const auto frame = make_frame(64, 96);
  CompletionPipeline open(make_model(), options);
  const auto reference = open.complete(frame.input);
  const double median = reference.depth_mm.masked_select(reference.valid).median().item<double>();
  options.max_depth_mm = median;
  CompletionPipeline clipped(make_model(), options);
  const auto out = clipped.complete(frame.input);
  EXPECT_TRUE((out.depth_mm <= median).all().item<bool>());
  EXPECT_TRUE(torch::equal(out.valid, reference.valid & (reference.depth_mm <= median)));
  EXPECT_LT(out.valid.sum().item<int64_t>(), reference.valid.sum().item<int64_t>());
}

TEST(CompletionPipeline, EveryInputRouteGivesTheSameDepth) {
  CompletionPipeline pipeline(make_model(), options_for(64, 96));
  const auto frame = make_frame(64, 96);
  const auto reference = pipeline.complete(frame.input);
  // The same sparse samples as 3-D points in the optical frame.
  CompletionInput points = frame.input;
  points.sparse_points_mm = back_project_valid(frame.input.sparse_depth_mm, frame.input.K);
  points.sparse_depth_mm = torch::Tensor();
  const auto from_points = pipeline.complete(points);
  EXPECT_TRUE(torch::equal(from_points.depth_mm, reference.depth_mm));
  // The result carries the samples on the input grid, projected once, whichever route they took.
  EXPECT_TRUE(torch::equal(reference.sparse_depth_mm, frame.input.sparse_depth_mm.to(torch::kFloat32)));
  EXPECT_TRUE(torch::equal(from_points.sparse_depth_mm, reference.sparse_depth_mm));
  // The same image in BGR order.
  CompletionInput bgr = frame.input;
  bgr.image = frame.input.image.flip({2}).contiguous();
  bgr.channel_order = ChannelOrder::kBgr;
  EXPECT_TRUE(torch::equal(pipeline.complete(bgr).depth_mm, reference.depth_mm));
  // A grey image is accepted as three equal channels.
  CompletionInput grey = frame.input;
  grey.image = frame.input.image.select(2, 1).contiguous();
  CompletionInput grey3 = frame.input;
  grey3.image = grey.image.unsqueeze(2).expand({-1, -1, 3}).contiguous();
  EXPECT_TRUE(torch::equal(pipeline.complete(grey).depth_mm, pipeline.complete(grey3).depth_mm));
  // And a repeated call is deterministic.
  EXPECT_TRUE(torch::equal(pipeline.complete(frame.input).depth_mm, reference.depth_mm));
}

TEST(CompletionPipeline, BadFramesAreTypedErrorsAndThePipelineGoesOn) {
  CompletionPipeline pipeline(make_model(), options_for(64, 96));
  const auto good = make_frame(64, 96);
  auto expect_input_error = [&](const CompletionInput& input, const std::string& fragment) {
    try {
      (void)pipeline.complete(input);
      ADD_FAILURE() << "accepted a frame that should fail with '" << fragment << "'";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  auto bad = good.input;
  bad.image = good.input.image.to(torch::kFloat);
  expect_input_error(bad, "8-bit");
  bad = good.input;
  bad.image = good.input.image.narrow(2, 0, 2).contiguous();
  expect_input_error(bad, "[H,W,3]");
  bad = good.input;
  bad.sparse_depth_mm = good.input.sparse_depth_mm.narrow(0, 0, 60);
  expect_input_error(bad, "does not match the image size");
  bad = good.input;
  bad.sparse_depth_mm = good.input.sparse_depth_mm.clone();
  bad.sparse_depth_mm[5][5] = std::nanf("");
  expect_input_error(bad, "non-finite");
  bad.sparse_depth_mm = good.input.sparse_depth_mm.clone();
  bad.sparse_depth_mm[5][5] = -3.0f;
  expect_input_error(bad, "negative");
  bad = good.input;
  bad.sparse_depth_mm = torch::zeros_like(good.input.sparse_depth_mm);
  expect_input_error(bad, "no sparse depth sample");
  bad = good.input;
  bad.sparse_points_mm = torch::tensor({{0.0f, 0.0f, -10.0f}});  // behind the camera
  bad.sparse_depth_mm = torch::Tensor();
  expect_input_error(bad, "no sparse depth sample");
  bad = good.input;
  bad.sparse_points_mm = torch::zeros({4, 2});
  bad.sparse_depth_mm = torch::Tensor();
  expect_input_error(bad, "[N,3]");
  bad = good.input;
  bad.sparse_points_mm = torch::ones({4, 3});
  expect_input_error(bad, "exactly one");
  bad = good.input;
  bad.K.fx = 0.0;
  expect_input_error(bad, "focal");
  bad = good.input;
  bad.K.cy = std::nan("");
  expect_input_error(bad, "principal point");
  // Still serving good frames.
  EXPECT_TRUE(pipeline.complete(good.input).valid.any().item<bool>());
}

TEST(CompletionPipeline, BadConfigurationIsAConfigError) {
  auto expect_config_error = [](PipelineOptions options, const std::string& fragment) {
    try {
      CompletionPipeline pipeline(options);
      ADD_FAILURE() << "accepted a configuration that should fail with '" << fragment << "'";
    } catch (const io::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  PipelineOptions options;
  options.model = "tiny";
  auto bad = options;
  bad.device = "tpu";
  expect_config_error(bad, "device");
  bad = options;
  bad.precision = "int8";
  expect_config_error(bad, "precision");
  bad = options;
  bad.precision = "fp16";
  expect_config_error(bad, "fp16 needs a CUDA device");
  bad = options;
  bad.model = "enormous";
  expect_config_error(bad, "neither a model preset");
  bad = PipelineOptions{};
  bad.weights = "/nonexistent/weights.safetensors";
  expect_config_error(bad, "does not exist");
  bad.model = "tiny";
  expect_config_error(bad, "exclude each other");
  bad = options;
  bad.network_height = 66;
  expect_config_error(bad, "network_height");
  bad = options;
  bad.min_depth_mm = 10;
  bad.max_depth_mm = 5;
  expect_config_error(bad, "min_depth_mm");
  if (!torch::cuda::is_available()) {
    bad = options;
    bad.device = "cuda";
    expect_config_error(bad, "no CUDA device");
  }
  bad = options;
  bad.cuda_graphs = true;  // on the CPU
  expect_config_error(bad, "'cuda_graphs'");
  bad = options;
  bad.channels_last = {"backbone", "upsample"};
  expect_config_error(bad, "unknown stage 'upsample'");
  bad.channels_last = {"gru", "gru"};
  expect_config_error(bad, "listed twice");
  try {
    auto wrapped = options_for(64, 96);
    wrapped.channels_last = {"backbone"};
    CompletionPipeline pipeline(make_model(), wrapped);
    ADD_FAILURE() << "a wrapped model took channels_last";
  } catch (const io::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("wrapped"), std::string::npos) << e.what();
  }
}

TEST(CompletionPipeline, ChannelsLastStagesGiveTheSameDepth) {
  const auto frame = make_frame(64, 96);
  auto options = options_for(64, 96);
  options.model = "tiny";
  torch::manual_seed(9);
  CompletionPipeline contiguous(options);
  const auto reference = contiguous.complete(frame.input);
  for (const auto& stages : std::vector<std::vector<std::string>>{
           {"backbone"}, {"gru"}, {"diffusion"}, {"spn"}, {"backbone", "gru", "diffusion", "spn"}}) {
    auto nhwc = options;
    nhwc.channels_last = stages;
    torch::manual_seed(9);  // the same random weights
    CompletionPipeline pipeline(nhwc);
    bool converted = false;
    for (const auto& p : pipeline.model()->parameters()) {
      converted |= p.dim() == 4 && p.size(1) > 1 && p.size(2) * p.size(3) > 1 &&
                   p.is_contiguous(at::MemoryFormat::ChannelsLast) && !p.is_contiguous();
    }
    EXPECT_TRUE(converted) << stages.front() << ": no weight is channels-last";
    const auto out = pipeline.complete(frame.input);
    ASSERT_TRUE(torch::equal(out.valid, reference.valid)) << stages.front();
    // Only the convolution kernels' summation order differs: float32 rounding, amplified by the
    // DDIM steps as in the golden README (2e-3 of the largest value).
    const double scale = std::max(1.0, reference.depth_mm.abs().max().item<double>());
    EXPECT_LE((out.depth_mm - reference.depth_mm).abs().max().item<double>(), 2e-3 * scale) << stages.front();
  }
}

TEST(CompletionPipeline, WithoutStageTimingOnlyTheTotalAndTheHostStagesAreTimed) {
  const auto frame = make_frame(64, 96);
  auto options = options_for(64, 96);
  CompletionPipeline timed(make_model(), options);
  options.stage_timing = false;
  CompletionPipeline untimed(make_model(), options);
  EXPECT_EQ(untimed.graph_status(), "off");
  const auto a = timed.complete(frame.input);
  const auto b = untimed.complete(frame.input);
  EXPECT_TRUE(torch::equal(a.depth_mm, b.depth_mm));
  EXPECT_FALSE(b.graph_replayed);
  EXPECT_GT(a.timings.ms(PipelineStage::kBackbone), 0.0);
  EXPECT_GT(a.timings.ms(PipelineStage::kDiffusion), 0.0);
  EXPECT_EQ(b.timings.ms(PipelineStage::kBackbone), 0.0);
  EXPECT_EQ(b.timings.ms(PipelineStage::kDiffusion), 0.0);
  EXPECT_GT(b.timings.ms(PipelineStage::kPreprocess), 0.0);
  EXPECT_GT(b.timings.total_ms, b.timings.ms(PipelineStage::kPreprocess) + b.timings.ms(PipelineStage::kPostprocess));
}

TEST(CompletionPipeline, TheSamplingScheduleIsAKnobOverTheSameWeights) {
  const auto frame = make_frame(64, 96);
  CompletionPipeline stored(make_model(), options_for(64, 96));
  const auto stored_out = stored.complete(frame.input);
  // Spelling out the model's own schedule (tiny: 4 leading steps) is the same computation.
  auto spelled = options_for(64, 96);
  spelled.sampling.steps = 4;
  spelled.sampling.spacing = "leading";
  spelled.sampling.start_step = 0;
  CompletionPipeline same(make_model(), spelled);
  EXPECT_TRUE(torch::equal(same.complete(frame.input).depth_mm, stored_out.depth_mm));

  auto few = options_for(64, 96);
  few.sampling.steps = 2;
  few.sampling.spacing = "trailing";
  CompletionPipeline fast(make_model(), few);
  EXPECT_EQ(fast.model_options().diffusion.sampling_steps, 2);
  EXPECT_FALSE(same_schedule(fast.model_options().diffusion, fast.stored_diffusion()));
  EXPECT_EQ(describe_sampling(fast.model_options()), "2 DDIM steps, trailing spacing, whole schedule");
  const auto fast_out = fast.complete(frame.input);
  EXPECT_FALSE(torch::equal(fast_out.depth_mm, stored_out.depth_mm));
  // The sampler visits the two trailing timesteps instead of the four leading ones.
  EXPECT_EQ(diffusion::ddim_timesteps(fast.model_options().diffusion), (std::vector<int64_t>{999, 499}));
  EXPECT_EQ(diffusion::ddim_timesteps(stored.model_options().diffusion), (std::vector<int64_t>{750, 500, 250, 0}));

  // At run time: reference, then back to the stored schedule, which reproduces the first output.
  fast.set_sampling(DiffusionSampling{"reference"});
  EXPECT_EQ(fast.model_options().diffusion.sampling_steps, 20);
  EXPECT_EQ(fast.model_options().diffusion.timestep_spacing, diffusion::TimestepSpacing::kLeading);
  fast.set_sampling(DiffusionSampling{});
  EXPECT_TRUE(same_schedule(fast.model_options().diffusion, fast.stored_diffusion()));
  EXPECT_TRUE(torch::equal(fast.complete(frame.input).depth_mm, stored_out.depth_mm));

  // A schedule the model rejects changes nothing.
  DiffusionSampling bad;
  bad.steps = 3;
  bad.spacing = "leading";  // 1000 % 3 != 0
  EXPECT_THROW(fast.set_sampling(bad), io::ConfigError);
  EXPECT_EQ(fast.model_options().diffusion.sampling_steps, 4);
  bad = DiffusionSampling{};
  bad.preset = "quick";
  EXPECT_THROW(fast.set_sampling(bad), io::ConfigError);
  EXPECT_THROW(pipeline_options_from_string("sampling: {spacing: linspace}\n", "bad.yaml"), io::ConfigError);
  const auto parsed = pipeline_options_from_string("sampling: {preset: reference, start_step: 299}\n", "ok.yaml");
  EXPECT_EQ(resolve_sampling(diffusion::DiffusionOptions{}, parsed.sampling).start_step, 299);
}

TEST(CompletionPipeline, ARequestedScheduleIsCheckedAtOnceAndAppliedAtTheNextFrame) {
  const auto frame = make_frame(64, 96);
  auto two = DiffusionSampling{};
  two.steps = 2;
  two.spacing = "trailing";
  CompletionPipeline direct(make_model(), options_for(64, 96));
  direct.set_sampling(two);
  const auto expected = direct.complete(frame.input).depth_mm;

  CompletionPipeline pipeline(make_model(), options_for(64, 96));
  const auto trained = pipeline.sampling_status();
  EXPECT_TRUE(trained.is_trained);
  EXPECT_FALSE(trained.pending);
  EXPECT_EQ(trained.in_use, "4 DDIM steps, leading spacing, whole schedule");
  EXPECT_EQ(trained.trained, trained.in_use);

  // A schedule the model rejects is refused at the request and leaves everything as it was.
  auto bad = DiffusionSampling{};
  bad.steps = 3;
  bad.spacing = "leading";  // 1000 % 3 != 0
  EXPECT_THROW(pipeline.request_sampling(bad), io::ConfigError);
  EXPECT_FALSE(pipeline.sampling_status().pending);

  // Asked for from another thread while this one completes frames: the frame in flight keeps the
  // old schedule, the next one runs the new schedule, bit for bit as set_sampling does.
  SamplingStatus promised;
  std::thread asker([&] { promised = pipeline.request_sampling(two); });
  const auto during = pipeline.complete(frame.input).depth_mm;
  asker.join();
  EXPECT_EQ(promised.in_use, "2 DDIM steps, trailing spacing, whole schedule");
  EXPECT_FALSE(promised.is_trained);
  EXPECT_EQ(promised.trained, trained.in_use);
  EXPECT_EQ(pipeline.model_options().diffusion.sampling_steps, pipeline.sampling_status().pending ? 4 : 2);
  const auto after = pipeline.complete(frame.input).depth_mm;
  EXPECT_TRUE(torch::equal(after, expected));
  const auto now = pipeline.sampling_status();
  EXPECT_FALSE(now.pending);
  EXPECT_EQ(now.in_use, promised.in_use);
  EXPECT_FALSE(now.is_trained);
  EXPECT_EQ(now.sampling.steps, 2);
  (void)during;
}

TEST(CompletionPipeline, CpuFallbackIsAPipelineOption) {
  if (torch::cuda::is_available()) GTEST_SKIP() << "this machine has CUDA: there is nothing to fall back from";
  auto options = options_for(64, 96);
  options.model = "tiny";
  options.device = "cuda";
  options.precision = "bf16";
  options.cuda_graphs = true;
  EXPECT_THROW(CompletionPipeline{options}, io::ConfigError);
  options.allow_cpu_fallback = true;
  CompletionPipeline pipeline(options);
  EXPECT_TRUE(pipeline.device().is_cpu());
  EXPECT_EQ(pipeline.precision(), Precision::kFp32);
  EXPECT_EQ(pipeline.graph_status(), "off");
  EXPECT_NE(pipeline.cpu_fallback().find("'cuda'"), std::string::npos);
  EXPECT_TRUE(pipeline.complete(make_frame(64, 96).input).valid.any().item<bool>());
  options.device = "cpu";
  options.cuda_graphs = false;
  EXPECT_EQ(CompletionPipeline(options).cpu_fallback(), "");
}

TEST(CompletionPipeline, APresetsRandomWeightsComeFromTheModelsSeed) {
  auto options = options_for(64, 96);
  options.model = "tiny";
  torch::manual_seed(1);
  const auto before = torch::rand({4});
  torch::manual_seed(1);
  CompletionPipeline a(options);
  // The process's own stream goes on where it was.
  EXPECT_TRUE(torch::equal(torch::rand({4}), before));
  torch::manual_seed(2);
  CompletionPipeline b(options);
  for (const auto& p : a.model()->named_parameters()) {
    EXPECT_TRUE(torch::equal(p.value(), b.model()->named_parameters()[p.key()])) << p.key();
  }
  // Another seed, other weights.
  options.model = "";
  auto yaml = std::filesystem::temp_directory_path() / ("endoddc_seed_" + std::to_string(getpid()) + ".yaml");
  {
    std::ofstream out(yaml);
    out << "preset: tiny\nseed: 44\n";
  }
  options.model = yaml.string();
  CompletionPipeline c(options);
  std::filesystem::remove(yaml);
  EXPECT_FALSE(torch::equal(c.model()->named_parameters()["backbone.conv1_rgb.0.weight"],
                            a.model()->named_parameters()["backbone.conv1_rgb.0.weight"]));
}

TEST(CompletionPipeline, IntegerBuffersStayIntegral) {
  CompletionPipeline pipeline(make_model(), options_for(64, 96));
  auto options = options_for(64, 96);
  options.model = "tiny";
  CompletionPipeline loaded(options);
  int64_t counters = 0;
  for (auto* p : {&pipeline, &loaded}) {
    for (const auto& b : p->model()->named_buffers()) {
      if (b.key().find("num_batches_tracked") == std::string::npos) continue;
      EXPECT_EQ(b.value().scalar_type(), torch::kLong) << b.key();
      ++counters;
    }
    for (const auto& t : p->model()->parameters()) EXPECT_EQ(t.scalar_type(), torch::kFloat);
  }
  EXPECT_GT(counters, 0);
}

TEST(CompletionPipeline, LoadsWeightsWithTheirOptionsAndKeepsTheTrainersMode) {
  const auto folder = std::filesystem::temp_directory_path() / ("endoddc_pipeline_" + std::to_string(::getpid()));
  std::filesystem::create_directories(folder);
  const auto path = (folder / "tiny.safetensors").string();
  auto model = make_model();
  model::save_model(path, model);
  auto options = options_for(64, 96);
  options.weights = path;
  CompletionPipeline loaded(options);
  EXPECT_NE(loaded.model_name().find("tiny.safetensors"), std::string::npos);
  EXPECT_EQ(loaded.model_options().preset, "tiny");
  const auto frame = make_frame(64, 96);
  model->train();  // a model wrapped by the trainer's validation
  CompletionPipeline wrapped(model, options_for(64, 96));
  const auto a = wrapped.complete(frame.input);
  EXPECT_TRUE(model->is_training());  // its mode is restored after the call
  EXPECT_TRUE(torch::equal(loaded.complete(frame.input).depth_mm, a.depth_mm));
  std::filesystem::remove_all(folder);
}

TEST(CompletionPipeline, Bf16AutocastStaysCloseToFp32InMillimetres) {
  const auto frame = make_frame(64, 96);
  // The network's precision alone: the sample correction's outlier test is a threshold, and a
  // sample near it may flip with the network's last bits.
  auto network_only = options_for(64, 96);
  network_only.sample_correction.enabled = false;
  CompletionPipeline fp32(make_model(), network_only);
  auto options = network_only;
  options.precision = "bf16";
  // Skipped only where autocast itself cannot run bf16; any other error inside the network (a dtype
  // error in an fp32 island, say) fails the test.
  const auto obstacle = autocast_obstacle(Precision::kBf16, torch::kCPU);
  if (!obstacle.empty()) GTEST_SKIP() << "this libtorch's CPU autocast cannot run bf16: " << obstacle;
  CompletionPipeline bf16(make_model(), options);
  const auto reduced = bf16.complete(frame.input);
  EXPECT_FALSE(autocast_enabled(false));  // the scope ended with the call
  const auto reference = fp32.complete(frame.input);
  const auto both = reduced.valid & reference.valid;
  ASSERT_TRUE(both.any().item<bool>());
  const auto difference = (reduced.depth_mm - reference.depth_mm).abs().masked_select(both);
  // bf16 keeps 8 significant bits (relative step 2^-8 = 0.4 %): at the ~30 mm this model predicts,
  // one rounding is ~0.12 mm; through a few dozen layers the median stays within a few steps and the
  // worst pixel within a millimetre or two. A wrong fp32 island (timesteps, quantiles, DySPN) shows
  // up as errors of several mm.
  std::cout << "bf16 - fp32 depth: median " << difference.median().item<double>() << " mm, max "
            << difference.max().item<double>() << " mm over " << difference.numel() << " pixels\n";
  EXPECT_LT(difference.median().item<double>(), 0.5);
  EXPECT_LT(difference.max().item<double>(), 3.0);
}

TEST(PipelineOptions, OneSchemaForYamlAndJson) {
  const auto options = pipeline_options_from_string(
      "model: tiny\ndevice: cpu\nprecision: bf16\nthreads: 2\nnetwork_height: 128\nnetwork_width: 160\n"
      "fit: pad\nmin_depth_mm: 1.5\nmax_depth_mm: 90\ncuda_graphs: true\ncudnn_benchmark: false\n"
      "channels_last: [backbone, diffusion]\nstage_timing: false\n",
      "test.yaml");
  EXPECT_TRUE(options.cuda_graphs);
  EXPECT_FALSE(options.cudnn_benchmark);
  EXPECT_EQ(options.channels_last, (std::vector<std::string>{"backbone", "diffusion"}));
  EXPECT_FALSE(options.stage_timing);
  EXPECT_EQ(options.model, "tiny");
  EXPECT_EQ(options.precision, "bf16");
  EXPECT_EQ(options.network_width, 160);
  EXPECT_EQ(options.fit, FitMode::kPad);
  EXPECT_DOUBLE_EQ(options.max_depth_mm, 90.0);
  // JSON written from the struct reads back to the same struct.
  const auto again = pipeline_options_from_string(pipeline_options_to_json(options), "json");
  EXPECT_EQ(pipeline_options_to_json(again), pipeline_options_to_json(options));
  // Absent keys keep their defaults.
  EXPECT_EQ(pipeline_options_from_string("{}", "empty").network_height, PipelineOptions{}.network_height);
  auto expect_error = [](const std::string& document, const std::string& fragment) {
    try {
      (void)pipeline_options_from_string(document, "bad.yaml");
      ADD_FAILURE() << "accepted " << document;
    } catch (const io::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_error("thread: 2\n", "'thread' is not a known option");
  expect_error("fit: stretch\n", "'fit' has an invalid value");
  expect_error("threads: many\n", "'threads' has the wrong type");
  expect_error("network_height: 70\n", "network_height");
  expect_error("- a list\n", "must be a mapping");
  expect_error("channels_last: [spn, unet]\n", "unknown stage 'unet'");
}

}  // namespace
}  // namespace endoddc::pipeline
