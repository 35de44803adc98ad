#include "endoddc/synthetic/synthetic_colon_dataset.h"

#include <algorithm>
#include <cmath>

#include "endoddc/data/data_error.h"
#include "endoddc/data/random.h"

namespace endoddc::synthetic {
// The data floor's types and helpers this file uses.
using data::DataError;
using data::DepthSample;
using data::SampleProcessing;
using data::mix_seed;
namespace {

// Scenes kept by the cache; a DataLoader with a shuffling sampler touches many sequences.
constexpr size_t kMaxCachedScenes = 8;
// Arc length between the path's end and the end of the rendered tube.
constexpr double kSceneMarginMm = 20.0;
// Noise seeds of frames are a stream of the scene seed, apart from the scene's own streams.
constexpr uint64_t kFrameNoiseStream = 1000;
// Seeds of randomized settings: a stream of the scene seed far above the frame noise streams.
constexpr uint64_t kSettingsStream = uint64_t{1} << 40;

}  // namespace

uint64_t sequence_settings_seed(uint64_t dataset_seed, int64_t sequence) {
  return mix_seed(mix_seed(dataset_seed, static_cast<uint64_t>(sequence)), kSettingsStream);
}

SyntheticColonDatasetOptions with_fixed_settings(SyntheticColonDatasetOptions options, const SceneSettings& settings) {
  options.scene = settings.scene;
  options.render = settings.render;
  options.randomization.reset();
  return options;
}

double required_scene_length_mm(const CameraPathOptions& path, int64_t frames, const ColonRenderOptions& render) {
  const double last = path.start_mm + static_cast<double>(std::max<int64_t>(frames - 1, 0)) * path.step_mm;
  return last + std::max(render.view_range_mm, path.look_ahead_mm) + kSceneMarginMm;
}

SyntheticColonDataset::SyntheticColonDataset(SyntheticColonDatasetOptions options, SampleProcessing processing)
    : options_(std::move(options)), processing_(std::move(processing)) {
  if (options_.frames < 0 || options_.frames_per_sequence <= 0) {
    throw DataError("SyntheticColonDatasetOptions", "frames must be >= 0 and frames_per_sequence > 0");
  }
  if (options_.path.step_mm < 0.0 || options_.path.start_mm < 0.0) {
    throw DataError("SyntheticColonDatasetOptions", "path start_mm and step_mm must be >= 0");
  }
  const int64_t per_sequence = std::min(options_.frames, options_.frames_per_sequence);
  options_.scene.length_mm =
      std::max(options_.scene.length_mm, required_scene_length_mm(options_.path, per_sequence, options_.render));
  options_.scene.validate();
  options_.render.validate();
  if (options_.randomization) options_.randomization->validate();
}

SceneSettings SyntheticColonDataset::settings(int64_t sequence) const {
  const SceneSettings fixed{options_.scene, options_.render};
  if (!options_.randomization) return fixed;
  return draw_settings(*options_.randomization, fixed, sequence_settings_seed(options_.seed, sequence));
}

std::shared_ptr<const SyntheticColonDataset::Sequence> SyntheticColonDataset::sequence(int64_t q) const {
  std::lock_guard<std::mutex> lock(cache_->mutex);
  auto& sequences = cache_->sequences;
  auto it = sequences.find(q);
  if (it != sequences.end()) return it->second;
  if (sequences.size() >= kMaxCachedScenes) sequences.erase(sequences.begin());
  // Building under the lock keeps one build per scene; it takes a few milliseconds.
  SceneSettings s = settings(q);
  auto built = std::make_shared<const Sequence>(Sequence{s, SyntheticColon(s.scene, mix_seed(options_.seed, q))});
  sequences.emplace(q, built);
  return built;
}

std::shared_ptr<const SyntheticColon> SyntheticColonDataset::scene(int64_t q) const {
  auto s = sequence(q);
  return std::shared_ptr<const SyntheticColon>(s, &s->colon);
}

ColonRenderOptions SyntheticColonDataset::render_options(size_t index) const {
  const auto q = static_cast<int64_t>(index) / options_.frames_per_sequence;
  const auto frame = static_cast<int64_t>(index) % options_.frames_per_sequence;
  ColonRenderOptions r = sequence(q)->settings.render;
  if (options_.randomization) {
    r.exposure *= frame_exposure_factor(*options_.randomization, sequence_settings_seed(options_.seed, q), frame);
  }
  return r;
}

RenderedFrame SyntheticColonDataset::render(size_t index) const {
  TORCH_CHECK(static_cast<int64_t>(index) < options_.frames, "SyntheticColonDataset: index ", index,
              " out of range (size ", options_.frames, ")");
  const auto q = static_cast<int64_t>(index) / options_.frames_per_sequence;
  const auto frame = static_cast<int64_t>(index) % options_.frames_per_sequence;
  const auto seq = sequence(q);
  const auto& colon = seq->colon;
  const uint64_t noise_seed = mix_seed(colon.seed(), kFrameNoiseStream + static_cast<uint64_t>(frame));
  const CameraPose pose = colon.path_pose(options_.path, frame);
  if (!options_.randomization) return colon.render(pose, seq->settings.render, noise_seed);
  return colon.render(pose, render_options(index), noise_seed);
}

DepthSample SyntheticColonDataset::get(size_t index) {
  const auto sequence = static_cast<int64_t>(index) / options_.frames_per_sequence;
  const auto frame = static_cast<int64_t>(index) % options_.frames_per_sequence;
  auto raw = to_depth_sample(render(index), "synthetic/seed" + std::to_string(options_.seed) + "/seq" +
                                                std::to_string(sequence) + "/" + std::to_string(frame));
  return processing_.apply(std::move(raw), index, epoch_);
}

torch::optional<size_t> SyntheticColonDataset::size() const { return static_cast<size_t>(options_.frames); }

}  // namespace endoddc::synthetic
