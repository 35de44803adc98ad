#include "endoddc/pipeline/graphed_inference.h"

#include <sstream>

#ifdef ENDODDC_WITH_CUDA
#include <ATen/autocast_mode.h>
#include <ATen/cuda/CUDAGraph.h>
#include <c10/cuda/CUDAGuard.h>
#include <c10/cuda/CUDAStream.h>
#include <cuda_runtime_api.h>
#endif

namespace endoddc::pipeline {
namespace {

// Runs before the capture: the first runs of a shape choose cuDNN algorithms and grow the caching
// allocator, neither of which may happen inside a capture.
constexpr int kWarmupRuns = 3;

}  // namespace

std::string graph_capture_obstacle(const model::EndoDdc& model, const torch::Device& device) {
#ifndef ENDODDC_WITH_CUDA
  (void)model;
  (void)device;
  return "this libtorch was built without CUDA";
#else
  if (!device.is_cuda()) return "CUDA graphs need a CUDA device, not " + device.str();
  const auto& options = model->options();
  if (options.use_diffusion && options.diffusion.eta != 0.0) {
    return "DDIM with eta > 0 draws fresh host noise at every step, which a graph cannot replay";
  }
  if (options.prefill != model::PrefillSource::kNone) {
    return std::string("the model's '") + model::to_string(options.prefill) +
           "' pre-fill runs on the host, which a graph cannot replay";
  }
  return "";
#endif
}

#ifdef ENDODDC_WITH_CUDA

struct GraphedInference::State {
  model::EndoDdc model{nullptr};
  torch::Device device{torch::kCUDA};
  int64_t batch = 0, height = 0, width = 0;
  torch::Tensor rgb, sparse_mm;  // static inputs
  torch::Tensor noise;           // the fixed x_T noise (undefined without diffusion)
  torch::Tensor depth_mm;        // the graph's output
  at::cuda::CUDAGraph graph;
};

namespace {

// Restores autocast's weight-cast cache setting on scope exit.
class AutocastCacheOff {
 public:
  AutocastCacheOff() : was_enabled_(at::autocast::is_autocast_cache_enabled()) {
    at::autocast::set_autocast_cache_enabled(false);
  }
  ~AutocastCacheOff() { at::autocast::set_autocast_cache_enabled(was_enabled_); }

 private:
  bool was_enabled_;
};

// Ends a capture that an exception interrupted, so the stream is usable again. The CUDAGraph's own
// reset (at its destruction) then returns its memory pool; libtorch 2.x's CUDAGraph handles a
// capture abandoned that way, which the CUDA build requires anyway.
void abandon_capture(cudaStream_t stream) {
  cudaStreamCaptureStatus status = cudaStreamCaptureStatusNone;
  if (cudaStreamIsCapturing(stream, &status) == cudaSuccess && status != cudaStreamCaptureStatusNone) {
    cudaGraph_t partial = nullptr;
    cudaStreamEndCapture(stream, &partial);
    if (partial != nullptr) cudaGraphDestroy(partial);
  }
  (void)cudaGetLastError();  // the capture error is reported by the exception, not left sticky
}

}  // namespace

GraphedInference::GraphedInference(model::EndoDdc model, const torch::Device& device, Precision precision,
                                   int64_t batch, int64_t height, int64_t width) {
  const auto obstacle = graph_capture_obstacle(model, device);
  if (!obstacle.empty()) throw GraphCaptureError(obstacle);
  auto state = std::make_unique<State>();
  state->model = model;
  state->device = device;
  state->batch = batch;
  state->height = height;
  state->width = width;
  const c10::cuda::CUDAGuard device_guard(device);
  const AutocastCacheOff cache_off;
  // Everything that can fail is inside: the caller must learn that capture is impossible (and run
  // eagerly from then on), not retry it at every frame.
  try {
    const auto on_device = torch::TensorOptions().device(device).dtype(torch::kFloat);
    state->rgb = torch::zeros({batch, 3, height, width}, on_device);
    // A sample every 8 pixels: the warm-up and the capture see a map like a real one.
    state->sparse_mm = torch::zeros({batch, 1, height, width}, on_device);
    state->sparse_mm.slice(2, 0, height, 8).slice(3, 0, width, 8).fill_(40.0);
    model::ForwardOptions forward;
    if (model->options().use_diffusion) {
      state->noise = model->diffusion_noise(batch, height, width, on_device);
      forward.x_T = state->noise;
    }
    auto side = c10::cuda::getStreamFromPool(/*isHighPriority=*/false, device.index());
    // The static buffers were filled on the current stream; the side stream must see them.
    torch::cuda::synchronize(device.index());
    {
      const c10::cuda::CUDAStreamGuard on_side(side);
      const AutocastScope autocast(precision, device);
      for (int i = 0; i < kWarmupRuns; ++i) state->depth_mm = model->infer(state->rgb, state->sparse_mm, forward).depth_mm;
    }
    side.synchronize();
    {
      const c10::cuda::CUDAStreamGuard on_side(side);
      const AutocastScope autocast(precision, device);
      state->graph.capture_begin({0, 0}, cudaStreamCaptureModeThreadLocal);
      try {
        state->depth_mm = model->infer(state->rgb, state->sparse_mm, forward).depth_mm;
      } catch (...) {
        abandon_capture(side.stream());
        throw;
      }
      state->graph.capture_end();
    }
    side.synchronize();
  } catch (const std::exception& e) {
    throw GraphCaptureError(std::string("CUDA graph capture failed: ") + e.what());
  }
  state_ = std::move(state);
}

GraphedInference::~GraphedInference() = default;

bool GraphedInference::matches(int64_t batch, int64_t height, int64_t width) const {
  return state_->batch == batch && state_->height == height && state_->width == width;
}

torch::Tensor GraphedInference::run(const torch::Tensor& rgb, const torch::Tensor& sparse_depth_mm) {
  auto& s = *state_;
  TORCH_CHECK(rgb.dim() == 4 && sparse_depth_mm.dim() == 4 && matches(rgb.size(0), rgb.size(2), rgb.size(3)) &&
                  rgb.size(1) == 3 && sparse_depth_mm.sizes() == s.sparse_mm.sizes(),
              "GraphedInference: the graph was captured for ", size_text(), ", got ", rgb.sizes(), " and ",
              sparse_depth_mm.sizes());
  const c10::cuda::CUDAGuard device_guard(s.device);
  // On the current stream, as the replay: the copies land before the graph reads them.
  s.rgb.copy_(rgb, /*non_blocking=*/true);
  s.sparse_mm.copy_(sparse_depth_mm, /*non_blocking=*/true);
  s.graph.replay();
  return s.depth_mm;
}

#else  // no CUDA: the constructor always refuses

struct GraphedInference::State {
  int64_t batch = 0, height = 0, width = 0;
};

GraphedInference::GraphedInference(model::EndoDdc model, const torch::Device& device, Precision, int64_t, int64_t,
                                   int64_t) {
  throw GraphCaptureError(graph_capture_obstacle(model, device));
}

GraphedInference::~GraphedInference() = default;

bool GraphedInference::matches(int64_t, int64_t, int64_t) const { return false; }

torch::Tensor GraphedInference::run(const torch::Tensor&, const torch::Tensor&) {
  TORCH_CHECK(false, "GraphedInference: no CUDA in this build");
}

#endif

std::string GraphedInference::size_text() const {
  std::ostringstream out;
  out << state_->batch << "x3x" << state_->height << "x" << state_->width;
  return out.str();
}

}  // namespace endoddc::pipeline
