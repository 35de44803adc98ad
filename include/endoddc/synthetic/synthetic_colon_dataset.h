// SyntheticColon scenes as a torch::data dataset, rendered on the fly.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>

#include <torch/torch.h>

#include "endoddc/data/sample_processing.h"
#include "endoddc/synthetic/scene_randomization.h"
#include "endoddc/synthetic/synthetic_colon.h"

namespace endoddc::synthetic {

/// `frames` frames in sequences of `frames_per_sequence`: sequence q is the scene with seed
/// mix_seed(seed, q), seen from a camera path (CameraPathOptions, step_mm apart); frame f of it is
/// index q * frames_per_sequence + f. Without a randomization every sequence has the settings
/// `scene` and `render`; with one, sequence q draws its own from it (see `randomization`).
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
  /// Unset: every sequence uses `scene` and `render` as given (one fixed setting). Set: sequence
  /// q uses draw_settings(*randomization, {scene, render}, sequence_settings_seed(seed, q)), and
  /// frame f of it multiplies the exposure by frame_exposure_factor(*randomization, that seed, f);
  /// the settings are a function of (seed, q) only.
  std::optional<SceneRandomization> randomization;
};

/// The seed a sequence's randomized settings are drawn with.
uint64_t sequence_settings_seed(uint64_t dataset_seed, int64_t sequence);

/// `options` with one fixed setting for every sequence (e.g. held_out(which, {options.scene,
/// options.render})): its scene and render replace the options', the randomization is cleared.
SyntheticColonDatasetOptions with_fixed_settings(SyntheticColonDatasetOptions options, const SceneSettings& settings);

/// The scene length a path of `frames` frames needs.
double required_scene_length_mm(const CameraPathOptions& path, int64_t frames, const ColonRenderOptions& render);

class SyntheticColonDataset : public torch::data::datasets::Dataset<SyntheticColonDataset, data::DepthSample> {
 public:
  /// Throws DataError for invalid options.
  explicit SyntheticColonDataset(SyntheticColonDatasetOptions options, data::SampleProcessing processing = {});

  data::DepthSample get(size_t index) override;
  torch::optional<size_t> size() const override;

  /// The raw rendered frame `index` (what get() processes). Thread-safe.
  RenderedFrame render(size_t index) const;
  /// The scene of sequence q (built on first use; the last few are kept for reuse).
  std::shared_ptr<const SyntheticColon> scene(int64_t sequence) const;
  /// The settings of sequence q: drawn from the randomization, or the options' fixed ones (the
  /// scene length is the one the path needs). Per-frame exposure factors are not included.
  SceneSettings settings(int64_t sequence) const;
  /// The render options of frame `index` (its sequence's, with the frame's exposure factor).
  ColonRenderOptions render_options(size_t index) const;
  const SyntheticColonDatasetOptions& options() const { return options_; }
  void set_epoch(uint64_t epoch) { epoch_ = epoch; }

 private:
  SyntheticColonDatasetOptions options_;
  data::SampleProcessing processing_;
  uint64_t epoch_ = 0;
  struct Sequence {
    SceneSettings settings;
    SyntheticColon colon;
  };
  std::shared_ptr<const Sequence> sequence(int64_t q) const;
  struct SceneCache {
    std::mutex mutex;
    std::map<int64_t, std::shared_ptr<const Sequence>> sequences;
  };
  // Shared so the dataset stays movable (torch::data takes datasets by value).
  std::shared_ptr<SceneCache> cache_ = std::make_shared<SceneCache>();
};

}  // namespace endoddc::synthetic
