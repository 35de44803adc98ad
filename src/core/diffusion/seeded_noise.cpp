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

uint64_t derive_seed(uint64_t seed, uint64_t stream) {
  // Two SplitMix64 finalisations: the second mixes the stream into an already well-mixed state.
  auto mix = [](uint64_t z) {
    z += 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  };
  return mix(mix(seed) ^ stream);
}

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
