// SyntheticColon scenes as a torch::data dataset, rendered on the fly.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>

#include <torch/torch.h>

#include "endoddc/data/sample_processing.h"
#include "endoddc/data/synthetic_colon.h"

namespace endoddc::data {

/// `frames` frames in sequences of `frames_per_sequence`: sequence q is the scene with seed
/// mix_seed(seed, q), seen from a camera path (CameraPathOptions, step_mm apart); frame f of it is
/// index q * frames_per_sequence + f.
struct SyntheticColonDatasetOptions {
  /// scene.length_mm is raised to what the path needs (required_scene_length_mm); the default 0
  /// builds exactly that much tube.
  ColonSceneOptions scene = [] {
    ColonSceneOptions s;
    s.length_mm = 0.0;
    return s;
  }();
  ColonRenderOptions render;
  CameraPathOptions path = [] {
    CameraPathOptions p;
    p.step_mm = 2.0;
    return p;
  }();
  int64_t frames = 100;
  int64_t frames_per_sequence = 50;
  uint64_t seed = 0;
};

/// The scene length a path of `frames` frames needs.
double required_scene_length_mm(const CameraPathOptions& path, int64_t frames, const ColonRenderOptions& render);

class SyntheticColonDataset : public torch::data::datasets::Dataset<SyntheticColonDataset, DepthSample> {
 public:
  /// Throws DataError for invalid options.
  explicit SyntheticColonDataset(SyntheticColonDatasetOptions options, SampleProcessing processing = {});

  DepthSample get(size_t index) override;
  torch::optional<size_t> size() const override;

  /// The raw rendered frame `index` (what get() processes). Thread-safe.
  RenderedFrame render(size_t index) const;
  /// The scene of sequence q (built on first use; the last few are kept for reuse).
  std::shared_ptr<const SyntheticColon> scene(int64_t sequence) const;
  const SyntheticColonDatasetOptions& options() const { return options_; }
  void set_epoch(uint64_t epoch) { epoch_ = epoch; }

 private:
  SyntheticColonDatasetOptions options_;
  SampleProcessing processing_;
  uint64_t epoch_ = 0;
  struct SceneCache {
    std::mutex mutex;
    std::map<int64_t, std::shared_ptr<const SyntheticColon>> scenes;
  };
  // Shared so the dataset stays movable (torch::data takes datasets by value).
  std::shared_ptr<SceneCache> cache_ = std::make_shared<SceneCache>();
};

}  // namespace endoddc::data
