#include "endoddc/data/synthetic_colon_dataset.h"

#include <algorithm>
#include <cmath>

#include "endoddc/data/data_error.h"

namespace endoddc::data {
namespace {

// Scenes kept by the cache; a DataLoader with a shuffling sampler touches many sequences.
constexpr size_t kMaxCachedScenes = 8;
// Arc length between the path's end and the end of the rendered tube.
constexpr double kSceneMarginMm = 20.0;
// Noise seeds of frames are a stream of the scene seed, apart from the scene's own streams.
constexpr uint64_t kFrameNoiseStream = 1000;

}  // namespace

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
}

std::shared_ptr<const SyntheticColon> SyntheticColonDataset::scene(int64_t sequence) const {
  std::lock_guard<std::mutex> lock(cache_->mutex);
  auto& scenes = cache_->scenes;
  auto it = scenes.find(sequence);
  if (it != scenes.end()) return it->second;
  if (scenes.size() >= kMaxCachedScenes) scenes.erase(scenes.begin());
  // Building under the lock keeps one build per scene; it takes a few milliseconds.
  auto built = std::make_shared<const SyntheticColon>(options_.scene, mix_seed(options_.seed, sequence));
  scenes.emplace(sequence, built);
  return built;
}

RenderedFrame SyntheticColonDataset::render(size_t index) const {
  TORCH_CHECK(static_cast<int64_t>(index) < options_.frames, "SyntheticColonDataset: index ", index,
              " out of range (size ", options_.frames, ")");
  const auto sequence = static_cast<int64_t>(index) / options_.frames_per_sequence;
  const auto frame = static_cast<int64_t>(index) % options_.frames_per_sequence;
  const auto colon = scene(sequence);
  return colon->render(colon->path_pose(options_.path, frame), options_.render,
                       mix_seed(colon->seed(), kFrameNoiseStream + static_cast<uint64_t>(frame)));
}

DepthSample SyntheticColonDataset::get(size_t index) {
  const auto sequence = static_cast<int64_t>(index) / options_.frames_per_sequence;
  const auto frame = static_cast<int64_t>(index) % options_.frames_per_sequence;
  auto raw = to_depth_sample(render(index), "synthetic/seed" + std::to_string(options_.seed) + "/seq" +
                                                std::to_string(sequence) + "/" + std::to_string(frame));
  return processing_.apply(std::move(raw), index, epoch_);
}

torch::optional<size_t> SyntheticColonDataset::size() const { return static_cast<size_t>(options_.frames); }

}  // namespace endoddc::data
