#include "endoddc/model/latency_benchmark.h"

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

#ifdef ENDODDC_WITH_CUDA
#include <c10/cuda/CUDACachingAllocator.h>
#endif

#include "endoddc/model/endoddc.h"
#include "endoddc/model/model_options_io.h"

namespace endoddc::model {
namespace {

LatencyStats summarize(std::vector<double> samples) {
  LatencyStats s;
  if (samples.empty()) return s;
  std::sort(samples.begin(), samples.end());
  // Nearest-rank percentiles: small sample counts stay honest.
  auto rank = [&](double q) {
    const auto i = static_cast<std::size_t>(std::ceil(q * samples.size())) - 1;
    return samples[std::min(i, samples.size() - 1)];
  };
  s.median_ms = rank(0.5);
  s.p90_ms = rank(0.9);
  double sum = 0;
  for (double v : samples) sum += v;
  s.mean_ms = sum / samples.size();
  return s;
}

torch::ScalarType parse_dtype(const std::string& name) {
  if (name == "fp32") return torch::kFloat;
  if (name == "bf16") return torch::kBFloat16;
  if (name == "fp16") return torch::kHalf;
  throw std::invalid_argument("unknown dtype '" + name + "' (fp32, bf16, fp16)");
}

torch::Device parse_device(const std::string& name) {
  try {
    torch::Device device(name);
    if (device.is_cuda() && !torch::cuda::is_available()) {
      throw std::invalid_argument("device '" + name + "' asked for, but this libtorch sees no CUDA device");
    }
    if (!device.is_cuda() && !device.is_cpu()) throw std::invalid_argument("unsupported device '" + name + "'");
    return device;
  } catch (const c10::Error&) {
    throw std::invalid_argument("unknown device '" + name + "' (cpu, cuda, cuda:N)");
  }
}

double peak_rss_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;  // Linux reports kilobytes
}


#ifdef ENDODDC_WITH_CUDA
c10::DeviceIndex cuda_index(const torch::Device& device) { return device.has_index() ? device.index() : 0; }
#endif

void reset_device_peak(const torch::Device& device) {
#ifdef ENDODDC_WITH_CUDA
  if (device.is_cuda()) c10::cuda::CUDACachingAllocator::resetPeakStats(cuda_index(device));
#endif
}

// Peak bytes held by tensors (the caching allocator's aggregate statistic), or -1 if not measurable.
double device_peak_mb(const torch::Device& device) {
#ifdef ENDODDC_WITH_CUDA
  if (device.is_cuda()) {
    const auto stats = c10::cuda::CUDACachingAllocator::getDeviceStats(cuda_index(device));
    return static_cast<double>(stats.allocated_bytes[0].peak) / (1024.0 * 1024.0);
  }
#endif
  return -1.0;
}

}  // namespace

BenchmarkResult run_latency_benchmark(const BenchmarkConfig& config) {
  if (config.iters < 1 || config.warmup < 0 || config.batch < 1) {
    throw std::invalid_argument("iters must be >= 1, warmup >= 0, batch >= 1");
  }
  const auto device = parse_device(config.device);
  const auto dtype = parse_dtype(config.dtype);
  if (config.threads > 0) torch::set_num_threads(static_cast<int>(config.threads));

  BenchmarkResult result;
  result.config = config;
  result.device_name = device.str();
  const auto options = resolve_model_options(config.model);
  torch::manual_seed(0);
  EndoDdc model(options);
  model->eval();
  model->to(device, dtype);
  for (const auto& p : model->parameters()) result.parameters += p.numel();

  // A synthetic frame: normalised noise RGB and `sparse_points` random depths in (20, 80) mm.
  const auto float_options = torch::TensorOptions().dtype(torch::kFloat);
  const auto rgb = torch::randn({config.batch, 3, config.height, config.width}, float_options);
  auto sparse = torch::zeros({config.batch, 1, config.height, config.width}, float_options);
  const int64_t pixels = config.height * config.width;
  for (int64_t b = 0; b < config.batch; ++b) {
    const auto chosen = torch::randperm(pixels).narrow(0, 0, std::min(config.sparse_points, pixels));
    sparse[b].view({-1}).index_put_({chosen}, 20.0 + 60.0 * torch::rand({chosen.size(0)}));
  }
  const auto rgb_d = rgb.to(device, dtype), sparse_d = sparse.to(device, dtype);

  reset_device_peak(device);  // the weights stay counted; the warm-up's transients too
  DeviceStageTimer timer(device);
  ForwardOptions forward;
  forward.observer = &timer;
  std::array<std::vector<double>, kStageCount> stage_ms;
  std::vector<double> total_ms;
  for (int64_t i = 0; i < config.warmup + config.iters; ++i) {
    timer.reset();
    const auto start = std::chrono::steady_clock::now();
    const auto out = model->infer(rgb_d, sparse_d, forward);
    if (device.is_cuda()) torch::cuda::synchronize();
    const double elapsed =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    TORCH_CHECK(out.depth_mm.defined(), "benchmark forward returned no depth");
    if (i < config.warmup) continue;
    total_ms.push_back(elapsed);
    for (std::size_t s = 0; s < kStageCount; ++s) stage_ms[s].push_back(timer.milliseconds()[s]);
  }
  for (std::size_t s = 0; s < kStageCount; ++s) result.stages[s] = summarize(stage_ms[s]);
  result.total = summarize(total_ms);
  result.peak_host_memory_mb = peak_rss_mb();
  result.peak_device_memory_mb = device_peak_mb(device);
  return result;
}

std::string benchmark_to_json(const BenchmarkResult& r) {
  nlohmann::ordered_json j;
  j["model"] = r.config.model;
  j["height"] = r.config.height;
  j["width"] = r.config.width;
  j["batch"] = r.config.batch;
  j["device"] = r.device_name;
  j["dtype"] = r.config.dtype;
  j["iters"] = r.config.iters;
  j["warmup"] = r.config.warmup;
  j["threads"] = torch::get_num_threads();
  j["parameters"] = r.parameters;
  j["total_ms_median"] = r.total.median_ms;
  j["total_ms_p90"] = r.total.p90_ms;
  j["total_ms_mean"] = r.total.mean_ms;
  for (std::size_t s = 0; s < kStageCount; ++s) {
    const std::string name = stage_name(static_cast<Stage>(s));
    j[name + "_ms_median"] = r.stages[s].median_ms;
    j[name + "_ms_p90"] = r.stages[s].p90_ms;
  }
  j["peak_host_memory_mb"] = r.peak_host_memory_mb;
  if (r.peak_device_memory_mb >= 0) j["peak_device_memory_mb"] = r.peak_device_memory_mb;
  return j.dump(2);
}

std::string benchmark_to_text(const BenchmarkResult& r) {
  std::ostringstream out;
  out << "endoddc_bench: " << r.config.model << " (" << r.parameters << " parameters), " << r.config.batch << "x"
      << r.config.height << "x" << r.config.width << ", " << r.device_name << ", " << r.config.dtype << ", "
      << torch::get_num_threads() << " threads, " << r.config.iters << " iterations after " << r.config.warmup
      << " warm-up\n";
  out << std::fixed << std::setprecision(2);
  out << "  stage         median ms      p90 ms\n";
  for (std::size_t s = 0; s < kStageCount; ++s) {
    out << "  " << std::left << std::setw(12) << stage_name(static_cast<Stage>(s)) << std::right << std::setw(11)
        << r.stages[s].median_ms << std::setw(12) << r.stages[s].p90_ms << "\n";
  }
  out << "  " << std::left << std::setw(12) << "total" << std::right << std::setw(11) << r.total.median_ms
      << std::setw(12) << r.total.p90_ms << "\n";
  out << "  peak host memory " << r.peak_host_memory_mb << " MB\n";
  if (r.peak_device_memory_mb >= 0) out << "  peak device memory " << r.peak_device_memory_mb << " MB\n";
  return out.str();
}

}  // namespace endoddc::model
