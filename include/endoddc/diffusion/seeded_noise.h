// Gaussian noise that is the same on every device for a given seed.
#pragma once

#include <cstdint>

#include <torch/torch.h>

namespace endoddc::diffusion {

/// An independent seed for stream `stream` of `seed` (SplitMix64 of both): seeds derived for
/// different streams, or from consecutive seeds, are unrelated.
uint64_t derive_seed(uint64_t seed, uint64_t stream);

/// A CPU generator seeded with `seed` (the only generator kind the diffusion draws from, so a seed
/// gives the same numbers on the CPU and on any accelerator).
torch::Generator make_cpu_generator(uint64_t seed);

/// N(0, I) of `shape` drawn in float32 on the CPU from `generator` (which must be a CPU generator:
/// TORCH_CHECK), then moved to `options`' device and dtype. Advances the generator.
torch::Tensor seeded_standard_normal(torch::IntArrayRef shape, torch::Generator& generator,
                                     const torch::TensorOptions& options);

/// `count` integers uniform in [low, high) drawn on the CPU from `generator` (int64, CPU tensor [count]).
torch::Tensor seeded_randint(int64_t low, int64_t high, int64_t count, torch::Generator& generator);

}  // namespace endoddc::diffusion
