// Behaviour of the assembled model: determinism, input sizes, switches, the paper-size forward.
#include <gtest/gtest.h>

#include <ATen/record_function.h>

#include <algorithm>
#include <array>
#include <set>
#include <string>
#include <vector>

#include "endoddc/model/endoddc.h"

namespace endoddc::model {
namespace {

struct Inputs {
  torch::Tensor rgb, sparse_mm;
};

Inputs make_inputs(int64_t height, int64_t width, uint64_t seed = 7) {
  torch::manual_seed(seed);
  Inputs in;
  in.rgb = torch::randn({1, 3, height, width});
  auto gt = 20.0 + 60.0 * torch::rand({1, 1, height, width});
  in.sparse_mm = gt * (torch::rand({1, 1, height, width}) < 0.01).to(torch::kFloat);  // ~1% valid
  return in;
}

EndoDdc make_model(ModelOptions options) {
  torch::manual_seed(1);
  EndoDdc model(options);
  model->eval();
  // An untrained ReLU depth head is often all zero, and a constant coarse depth collapses the
  // diffusion's quantile range to a point; a positive bias gives it a spread, as a trained model has.
  torch::NoGradGuard no_grad;
  model->named_parameters()["backbone.dep_dec0.0.bias"].fill_(30.0);
  return model;
}

TEST(EndoDdcBehaviour, SameInputAndSeedGiveBitIdenticalDepth) {
  auto model = make_model(preset("tiny"));
  const auto in = make_inputs(64, 80);
  const auto a = model->infer(in.rgb, in.sparse_mm).depth_mm;
  const auto b = model->infer(in.rgb, in.sparse_mm).depth_mm;
  EXPECT_TRUE(torch::equal(a, b));
  ForwardOptions other_seed;
  other_seed.seed = 12345;
  EXPECT_FALSE(torch::equal(a, model->infer(in.rgb, in.sparse_mm, other_seed).depth_mm));
}

TEST(EndoDdcBehaviour, TheDiffusionNoiseIsTheDrawInferMakes) {
  // What lets a CUDA graph hold the noise fixed: passing it in reproduces infer exactly.
  for (auto grid : {diffusion::DiffusionGrid::kNative, diffusion::DiffusionGrid::kOfficial}) {
    auto options = preset("tiny");
    options.diffusion.grid = grid;
    auto model = make_model(options);
    auto in = make_inputs(64, 80);
    in.rgb = torch::cat({in.rgb, in.rgb.flip({3})});
    in.sparse_mm = torch::cat({in.sparse_mm, in.sparse_mm.flip({3})});
    ForwardOptions fixed;
    fixed.x_T = model->diffusion_noise(2, 64, 80, in.rgb.options());
    EXPECT_TRUE(torch::equal(model->infer(in.rgb, in.sparse_mm).depth_mm,
                             model->infer(in.rgb, in.sparse_mm, fixed).depth_mm))
        << to_string(grid);
    // And it is real noise: other noise gives other depth.
    fixed.x_T = fixed.x_T->flip({2});
    EXPECT_FALSE(torch::equal(model->infer(in.rgb, in.sparse_mm).depth_mm,
                              model->infer(in.rgb, in.sparse_mm, fixed).depth_mm));
  }
}

// Records the operators that read tensor values on the host (what a CUDA graph cannot contain:
// a host sync or a data-dependent shape), with the operators they were called from.
class HostReadRecorder {
 public:
  HostReadRecorder() : handle_(at::addThreadLocalCallback(at::RecordFunctionCallback(&enter, &leave))) {
    active_ = this;
  }
  ~HostReadRecorder() {
    at::removeCallback(handle_);
    active_ = nullptr;
  }
  const std::vector<std::string>& reads() const { return reads_; }

 private:
  static std::unique_ptr<at::ObserverContext> enter(const at::RecordFunction& fn) {
    if (active_ == nullptr) return nullptr;
    const std::string name = fn.name();
    static const std::set<std::string> host_reads{"aten::item",          "aten::_local_scalar_dense",
                                                  "aten::is_nonzero",    "aten::nonzero",
                                                  "aten::masked_select", "aten::_unique2",
                                                  "aten::unique_dim",    "aten::equal"};
    // ATen range-checks quantile levels on the host only for CPU inputs, to spare other devices the
    // sync; that read does not happen on a GPU.
    const bool cpu_only_check = std::count(active_->stack_.begin(), active_->stack_.end(), "aten::quantile") > 0;
    // One read is one entry: item() calls _local_scalar_dense.
    const bool inside_a_read = std::any_of(active_->stack_.begin(), active_->stack_.end(),
                                           [](const std::string& op) { return host_reads.count(op) > 0; });
    if (host_reads.count(name) > 0 && !cpu_only_check && !inside_a_read) {
      std::string where = name;
      for (auto it = active_->stack_.rbegin(); it != active_->stack_.rend(); ++it) where += " < " + *it;
      active_->reads_.push_back(where);
    }
    active_->stack_.push_back(name);
    return nullptr;
  }
  static void leave(const at::RecordFunction&, at::ObserverContext*) {
    if (active_ != nullptr && !active_->stack_.empty()) active_->stack_.pop_back();
  }

  static thread_local HostReadRecorder* active_;
  at::CallbackHandle handle_;
  std::vector<std::string> stack_;
  std::vector<std::string> reads_;
};
thread_local HostReadRecorder* HostReadRecorder::active_ = nullptr;

TEST(EndoDdcBehaviour, InferenceWithFixedNoiseReadsNoTensorValueOnTheHost) {
  {
    // The recorder sees a read: this test can fail.
    HostReadRecorder recorder;
    (void)torch::ones({3}).sum().item<float>();
    (void)torch::nonzero(torch::ones({3}));
    EXPECT_EQ(recorder.reads().size(), 2u);
  }
  auto model = make_model(preset("tiny"));
  const auto in = make_inputs(64, 80);
  ForwardOptions fixed;
  fixed.x_T = model->diffusion_noise(1, 64, 80, in.rgb.options());
  HostReadRecorder recorder;
  (void)model->infer(in.rgb, in.sparse_mm, fixed);
  for (const auto& read : recorder.reads()) ADD_FAILURE() << "host read in the inference: " << read;
}

TEST(EndoDdcBehaviour, WorksAtPaperAndReferenceSizesInBothGrids) {
  for (auto grid : {diffusion::DiffusionGrid::kNative, diffusion::DiffusionGrid::kOfficial}) {
    auto options = preset("tiny");
    options.diffusion.grid = grid;
    auto model = make_model(options);
    for (auto [h, w] : std::vector<std::pair<int64_t, int64_t>>{{256, 320}, {228, 304}, {96, 132}}) {
      const auto in = make_inputs(h, w);
      const auto out = model->infer(in.rgb, in.sparse_mm);
      EXPECT_EQ(out.depth_mm.sizes(), (std::vector<int64_t>{1, 1, h, w})) << to_string(grid);
      EXPECT_EQ(out.diffusion_depth.sizes(), (std::vector<int64_t>{1, 1, h / 4, w / 4}));
      EXPECT_TRUE(torch::isfinite(out.depth_mm).all().item<bool>()) << h << "x" << w;
    }
  }
}

TEST(EndoDdcBehaviour, RejectsSizesThatAreNotMultiplesOfFour) {
  auto model = make_model(preset("tiny"));
  const auto in = make_inputs(66, 80);
  EXPECT_THROW(model->infer(in.rgb, in.sparse_mm), c10::Error);
  EXPECT_THROW(model->infer(in.rgb, in.sparse_mm.narrow(3, 0, 40)), c10::Error);
}

TEST(EndoDdcBehaviour, WithoutDiffusionTheGruDepthIsUpsampled) {
  auto options = preset("tiny");
  options.use_diffusion = false;
  auto model = make_model(options);
  const auto in = make_inputs(64, 64);
  const auto out = model->infer(in.rgb, in.sparse_mm);
  EXPECT_FALSE(out.diffusion_depth.defined());
  ASSERT_TRUE(out.gru_depth.defined());
  EXPECT_EQ(out.depth_mm.sizes(), in.sparse_mm.sizes());
}

TEST(EndoDdcBehaviour, ExpFormatExponentiatesBeforeSpn) {
  auto linear_options = preset("tiny");
  linear_options.use_diffusion = false;
  auto exp_options = linear_options;
  exp_options.depth_format = DepthFormat::kExp;
  auto linear = make_model(linear_options);
  auto exponential = make_model(exp_options);  // same seed: same weights
  const auto in = make_inputs(64, 64);
  const auto a = linear->infer(in.rgb, in.sparse_mm).depth_before_spn_mm;
  const auto b = exponential->infer(in.rgb, in.sparse_mm).depth_before_spn_mm;
  EXPECT_TRUE(torch::allclose(torch::exp(a), b, 1e-5, 1e-6));
}

TEST(EndoDdcBehaviour, SparseDepthIsReinjectedBySpn) {
  auto model = make_model(preset("tiny"));
  const auto in = make_inputs(64, 64);
  const auto out = model->infer(in.rgb, in.sparse_mm);
  const auto mask = in.sparse_mm > 0;
  // DySPN blends towards the sparse value wherever one exists: the residual there must shrink.
  const auto before = (out.depth_before_spn_mm - in.sparse_mm).abs().masked_select(mask).mean().item<double>();
  const auto after = (out.depth_mm - in.sparse_mm).abs().masked_select(mask).mean().item<double>();
  EXPECT_LT(after, before);
}

// Counts the stage boundaries the network reports; every begin must be closed by its end.
class StageCounter : public StageObserver {
 public:
  void begin(Stage stage) override { ++begun[static_cast<std::size_t>(stage)]; }
  void end(Stage stage) override { ++ended[static_cast<std::size_t>(stage)]; }
  std::array<int, kStageCount> begun{}, ended{};
};

TEST(EndoDdcBehaviour, PaperPresetRunsOneFullForwardAt256x320) {
  auto model = make_model(preset("paper"));
  const auto in = make_inputs(256, 320);
  StageCounter stages;
  ForwardOptions forward;
  forward.observer = &stages;
  const auto out = model->infer(in.rgb, in.sparse_mm, forward);
  EXPECT_EQ(out.depth_mm.sizes(), (std::vector<int64_t>{1, 1, 256, 320}));
  EXPECT_TRUE(torch::isfinite(out.depth_mm).all().item<bool>());
  // Inference: one backbone, one GRU block per iteration, one diffusion, upsampling and SPN once.
  const std::array<int, kStageCount> expected{1, static_cast<int>(model->options().gru_iters), 1, 1, 1};
  EXPECT_EQ(stages.begun, expected);
  EXPECT_EQ(stages.ended, expected);
}

}  // namespace
}  // namespace endoddc::model
