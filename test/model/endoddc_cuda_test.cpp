// CPU vs CUDA agreement of the inference path. Skipped where libtorch sees no CUDA device; the
// `_CUDA` suffix lets GPU runs select these tests (--gtest_filter=*_CUDA*).
#include <gtest/gtest.h>

#include <iostream>

#include "endoddc/model/endoddc.h"
#include "support/tf32_off.h"

namespace endoddc::model {
namespace {

TEST(EndoDdcDevice, InferenceAgreesWithCpu_CUDA) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device";
  // Compare float32 with float32: TF32 tensor-core math would round far more coarsely.
  const test::Tf32Off true_fp32;
  torch::manual_seed(5);
  auto options = preset("small");
  EndoDdc model(options);
  model->eval();
  {
    torch::NoGradGuard no_grad;  // a spread in the coarse depth, as a trained model has
    model->named_parameters()["backbone.dep_dec0.0.bias"].fill_(30.0);
  }
  const auto rgb = torch::randn({1, 3, 128, 160});
  const auto sparse = 50.0 * (torch::rand({1, 1, 128, 160}) < 0.02).to(torch::kFloat);
  const auto cpu = model->infer(rgb, sparse).depth_mm;
  model->to(torch::kCUDA);
  const auto cuda = model->infer(rgb.cuda(), sparse.cuda()).depth_mm;
  ASSERT_TRUE(cuda.is_cuda());
  // Seeded noise is drawn on the CPU, so both devices sample the same diffusion; only the kernels'
  // float32 rounding differs (amplified by the 10 DDIM steps, see the golden README).
  const double scale = std::max(1.0, cpu.abs().max().item<double>());
  EXPECT_LE((cuda.cpu() - cpu).abs().max().item<double>(), 2e-3 * scale);
}

// The paper preset at its own size, 256x320, with the reference's 20 DDIM steps: the parity
// tolerance of the golden README (2e-3 of the largest value downstream of the diffusion, 1e-4
// before it).
TEST(EndoDdcDevice, PaperPresetAgreesWithCpuInFp32_CUDA) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device";
  const test::Tf32Off true_fp32;
  torch::manual_seed(6);
  EndoDdc model(preset("paper"));
  model->eval();
  {
    torch::NoGradGuard no_grad;
    model->named_parameters()["backbone.dep_dec0.0.bias"].fill_(30.0);
  }
  const auto rgb = torch::randn({1, 3, 256, 320});
  const auto sparse = 50.0 * (torch::rand({1, 1, 256, 320}) < 0.01).to(torch::kFloat);
  ForwardOptions keep_gru;
  keep_gru.keep_last_gru_depth = true;
  const auto cpu = model->infer(rgb, sparse, keep_gru);
  model->to(torch::kCUDA);
  const auto cuda = model->infer(rgb.cuda(), sparse.cuda(), keep_gru);
  auto expect_close = [](const torch::Tensor& device, const torch::Tensor& host, double relative, const char* what) {
    const double scale = std::max(1.0, host.abs().max().item<double>());
    const double gap = (device.cpu() - host).abs().max().item<double>();
    std::cout << what << ": max |cuda - cpu| " << gap << " (" << gap / scale << " of the largest value)\n";
    EXPECT_LE(gap, relative * scale) << what;
  };
  expect_close(cuda.init_depth, cpu.init_depth, 1e-4, "coarse depth");
  expect_close(cuda.gru_depth, cpu.gru_depth, 1e-4, "GRU depth");
  expect_close(cuda.diffusion_depth, cpu.diffusion_depth, 2e-3, "diffusion depth");
  expect_close(cuda.depth_mm, cpu.depth_mm, 2e-3, "depth");
}

}  // namespace
}  // namespace endoddc::model
