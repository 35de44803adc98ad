// CPU vs CUDA agreement of the inference path. Skipped where libtorch sees no CUDA device; the
// `_CUDA` suffix lets GPU runs select these tests (--gtest_filter=*_CUDA*).
#include <gtest/gtest.h>

#include "endoddc/model/endoddc.h"

namespace endoddc::model {
namespace {

TEST(EndoDdcDevice, InferenceAgreesWithCpu_CUDA) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device";
  // Compare float32 with float32: TF32 tensor-core math would round far more coarsely.
  at::globalContext().setAllowTF32CuDNN(false);
  at::globalContext().setAllowTF32CuBLAS(false);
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

}  // namespace
}  // namespace endoddc::model
