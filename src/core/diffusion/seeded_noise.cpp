#include "endoddc/diffusion/seeded_noise.h"

#include <ATen/CPUGeneratorImpl.h>

namespace endoddc::diffusion {
namespace {

void check_cpu(const torch::Generator& generator) {
  TORCH_CHECK(generator.defined(), "seeded noise: undefined generator");
  TORCH_CHECK(generator.device().is_cpu(), "seeded noise: a CPU generator is required (got one on ",
              generator.device(), ") so that a seed means the same numbers on every device");
}

}  // namespace

torch::Generator make_cpu_generator(uint64_t seed) { return at::detail::createCPUGenerator(seed); }

torch::Tensor seeded_standard_normal(torch::IntArrayRef shape, torch::Generator& generator,
                                     const torch::TensorOptions& options) {
  check_cpu(generator);
  const auto cpu = torch::TensorOptions().dtype(torch::kFloat32).device(torch::kCPU);
  return torch::randn(shape, generator, cpu).to(options);
}

torch::Tensor seeded_randint(int64_t low, int64_t high, int64_t count, torch::Generator& generator) {
  check_cpu(generator);
  const auto cpu = torch::TensorOptions().dtype(torch::kLong).device(torch::kCPU);
  return torch::randint(low, high, {count}, generator, cpu);
}

}  // namespace endoddc::diffusion
