// The network's inference captured once as a CUDA graph and replayed for every later frame.
//
// At batch 1 a GPU forward is bound by its launches: the backbone, the GRU iterations and every DDIM
// step's UNet add up to thousands of small kernels, each with a few microseconds of host overhead.
// A CUDA graph records them once and launches the whole forward as one unit. That needs:
//   - one input size: the graph is recorded for static input buffers, so a frame is copied into
//     them and the output is read from the graph's own output tensor;
//   - no work on the host inside the forward: no value read back (`.item()`, data-dependent
//     shapes), no copy from pageable host memory, no host random draw. The only host draw of
//     inference is the diffusion's x_T (seeded on the CPU so a seed means the same on every
//     device); with the model's fixed seed it is the same tensor every frame, so it is drawn once
//     (EndoDdc::diffusion_noise) and held as a static input, which keeps replay equal to eager.
//     DDIM with eta > 0 draws fresh noise at every step, and is therefore not capturable;
//   - autocast's weight-cast cache off while capturing (a cached cast made during capture would be
//     freed with the cache, under the graph's feet); the casts become graph nodes instead.
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

#include <torch/torch.h>

#include "endoddc/model/endoddc.h"
#include "endoddc/pipeline/precision.h"

namespace endoddc::pipeline {

/// A forward that cannot be captured; the caller runs it eagerly instead.
class GraphCaptureError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Why `model` cannot be captured on `device`, or "" when it can: a CUDA device with a libtorch
/// built with CUDA, and no per-step host noise (DDIM eta = 0).
std::string graph_capture_obstacle(const model::EndoDdc& model, const torch::Device& device);

class GraphedInference {
 public:
  /// Warms the forward up on a side stream (cuDNN's algorithm search and the allocator's first
  /// allocations happen there, not in the capture), then captures model->infer for inputs of
  /// batch x [3|1] x height x width under `precision`'s autocast, in thread-local capture mode so
  /// other threads' CUDA work (another pipeline in the same process) does not break it. Throws
  /// GraphCaptureError when it cannot; the model is then unchanged and still runs eagerly.
  GraphedInference(model::EndoDdc model, const torch::Device& device, Precision precision, int64_t batch,
                   int64_t height, int64_t width);
  ~GraphedInference();
  GraphedInference(const GraphedInference&) = delete;
  GraphedInference& operator=(const GraphedInference&) = delete;

  /// Whether the graph was captured for inputs of this size.
  bool matches(int64_t batch, int64_t height, int64_t width) const;
  /// Copies rgb [B,3,H,W] and sparse depth [B,1,H,W] (float32, host or device; pinned host memory
  /// makes the copy asynchronous) into the static inputs and replays. Returns the dense depth
  /// [B,1,H,W] in mm on the device: the graph's own output, overwritten by the next run.
  torch::Tensor run(const torch::Tensor& rgb, const torch::Tensor& sparse_depth_mm);
  /// "1x3x256x320", the captured input size.
  std::string size_text() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace endoddc::pipeline
