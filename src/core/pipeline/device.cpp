#include "endoddc/pipeline/device.h"

#include <sys/resource.h>

#include <optional>

#ifdef ENDODDC_WITH_CUDA
#include <c10/cuda/CUDACachingAllocator.h>
#endif

#include "endoddc/io/config_error.h"

namespace endoddc::pipeline {

torch::Device parse_device(const std::string& name) {
  std::optional<torch::Device> device;
  try {
    device.emplace(name);
  } catch (const c10::Error&) {
    throw io::ConfigError("unknown device '" + name + "' (cpu, cuda, cuda:N)");
  }
  if (!device->is_cuda() && !device->is_cpu()) throw io::ConfigError("unsupported device '" + name + "' (cpu, cuda, cuda:N)");
  if (device->is_cuda() && !torch::cuda::is_available()) {
    throw io::ConfigError("device '" + name + "' asked for, but this libtorch sees no CUDA device");
  }
  if (device->is_cuda() && device->has_index() &&
      device->index() >= static_cast<int64_t>(torch::cuda::device_count())) {
    throw io::ConfigError("device '" + name + "' asked for, but only " + std::to_string(torch::cuda::device_count()) +
                          " CUDA devices are present");
  }
  return *device;
}

double peak_host_memory_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;  // Linux reports kilobytes
}

#ifdef ENDODDC_WITH_CUDA
namespace {
c10::DeviceIndex cuda_index(const torch::Device& device) { return device.has_index() ? device.index() : 0; }
}  // namespace
#endif

void reset_device_peak_memory(const torch::Device& device) {
#ifdef ENDODDC_WITH_CUDA
  if (device.is_cuda()) c10::cuda::CUDACachingAllocator::resetPeakStats(cuda_index(device));
#endif
}

double device_peak_memory_mb(const torch::Device& device) {
#ifdef ENDODDC_WITH_CUDA
  if (device.is_cuda()) {
    const auto stats = c10::cuda::CUDACachingAllocator::getDeviceStats(cuda_index(device));
    return static_cast<double>(stats.allocated_bytes[0].peak) / (1024.0 * 1024.0);
  }
#endif
  return -1.0;
}

}  // namespace endoddc::pipeline
