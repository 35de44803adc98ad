// Device selection and memory figures of a completion process.
#pragma once

#include <string>

#include <torch/torch.h>

namespace endoddc::pipeline {

/// "cpu", "cuda" or "cuda:N". Throws io::ConfigError for an unknown name, or a CUDA device when
/// this libtorch has none (the message says which).
torch::Device parse_device(const std::string& name);

/// Peak resident set size of this process, MB.
double peak_host_memory_mb();

/// Resets the peak statistic of the CUDA caching allocator (no-op on the CPU or without CUDA).
void reset_device_peak_memory(const torch::Device& device);
/// Peak bytes held by tensors on a CUDA device since the last reset, MB; < 0 where not measurable
/// (the CPU, or a libtorch without CUDA).
double device_peak_memory_mb(const torch::Device& device);

}  // namespace endoddc::pipeline
