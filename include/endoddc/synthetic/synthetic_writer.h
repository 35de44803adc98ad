// Writes synthetic colon datasets and sequences to disk (the logic of endoddc_synth).
//
// Dataset layout (DIR = out_dir):
//   c3vd: DIR/<split>/seq_QQQ/NNNN_color.png + NNNN_depth.tiff   (ImageFolderDataset, c3vd preset)
//   h5:   DIR/<split>/seq_QQQ/NNNN.h5 and DIR/split.json         (H5ListDataset)
//   both: DIR/manifest.json (format, size, intrinsics, seeds, frame counts)
// Split s of a dataset with seed S holds exactly the frames of the SyntheticColonDataset
// synthetic_split_options(options, s) (scenes are never shared between splits).
// Sequence layout (one temporally coherent camera path, for bags):
//   DIR/sequence/NNNN_color.png + NNNN_depth.tiff, or DIR/sequence/NNNN.h5 (+ DIR/split.json
//   listing them as "test"), and DIR/sequence.json with the frame rate, intrinsics, and per frame
//   the time stamp, files and camera pose (world-from-camera rotation, position in mm).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "endoddc/synthetic/scene_randomization.h"
#include "endoddc/synthetic/synthetic_colon.h"
#include "endoddc/synthetic/synthetic_colon_dataset.h"

namespace endoddc::synthetic {

enum class SynthFormat { kC3vd, kH5 };
/// "c3vd" or "h5"; throws DataError("format", ...) otherwise.
SynthFormat parse_synth_format(const std::string& name);

/// Which renderer settings the written scenes have.
enum class SynthSettings {
  kDefault,     ///< every scene the renderer's defaults (inside the training ranges)
  kRandomized,  ///< each scene drawn from the training ranges (training_randomization())
  kHeldOut,     ///< one fixed held-out setting (SynthWriterOptions::held_out), outside them
};
/// The settings named "default", "randomized" or a held-out setting's name ("light_placement",
/// "exposure_mode", "tissue", "wall_shape", "all"); throws DataError("settings", ...) otherwise.
struct SynthSettingsChoice {
  SynthSettings kind = SynthSettings::kDefault;
  HeldOutSetting held_out = HeldOutSetting::kAll;  ///< kind == kHeldOut only
};
SynthSettingsChoice parse_synth_settings(const std::string& name);
/// The name parse_synth_settings reads back.
std::string synth_settings_name(const SynthSettingsChoice& choice);
/// Every name parse_synth_settings accepts.
std::vector<std::string> synth_settings_names();

enum class DataSplit { kTrain = 0, kVal = 1, kTest = 2 };
const char* split_name(DataSplit split);

struct SynthWriterOptions {
  std::string out_dir;
  int64_t frames = 100;             ///< total over the splits (or the sequence length)
  uint64_t seed = 0;
  SynthFormat format = SynthFormat::kC3vd;
  int64_t height = 256;
  int64_t width = 320;
  int64_t frames_per_sequence = 50; ///< frames per scene in dataset mode
  std::array<double, 3> split_fractions{0.8, 0.1, 0.1};  ///< train, val, test
  bool sequence = false;            ///< write one sequence instead of a split dataset
  double dataset_step_mm = 2.0;     ///< camera advance between dataset frames
  double sequence_step_mm = 1.0;    ///< camera advance between sequence frames
  double frame_rate_hz = 30.0;      ///< time stamps of sequence frames
  ColonSceneOptions scene = SyntheticColonDatasetOptions{}.scene;  ///< length 0: what the path needs
  ColonRenderOptions render;        ///< height and width are taken from above
  CameraPathOptions path;           ///< step_mm is taken from above
  /// Applied on top of scene and render; recorded in the manifest so an evaluation says what it ran on.
  SynthSettingsChoice settings;
};

/// The frames of each split: round(frames * fraction) for train and val, the rest for test.
std::array<int64_t, 3> split_counts(int64_t frames, const std::array<double, 3>& fractions);
/// Seed of a split's scenes.
uint64_t split_seed(uint64_t seed, DataSplit split);
/// The on-the-fly dataset holding exactly the frames written for `split`.
SyntheticColonDatasetOptions synthetic_split_options(const SynthWriterOptions& options, DataSplit split);
/// The scene and path of sequence mode.
SyntheticColonDatasetOptions synthetic_sequence_options(const SynthWriterOptions& options);

struct SynthWriteReport {
  std::array<int64_t, 3> split_frames{0, 0, 0};  ///< dataset mode
  int64_t sequence_frames = 0;                    ///< sequence mode
  std::vector<std::string> files;                 ///< every file written
};

/// Writes the dataset or sequence; progress(done, total) is called after each frame. Throws
/// DataError for bad options or a file that cannot be written.
SynthWriteReport write_synthetic(const SynthWriterOptions& options,
                                 const std::function<void(int64_t, int64_t)>& progress = {});

struct RenderBenchmark {
  int64_t frames = 0;
  double scene_build_s = 0.0;
  double render_s = 0.0;      ///< wall time of the rendering (all frames)
  double render_cpu_s = 0.0;  ///< CPU time of this thread for it (unaffected by other load)
  double frames_per_second = 0.0;      ///< frames / render_s
  double frames_per_cpu_second = 0.0;  ///< frames / render_cpu_s
};
/// Renders `frames` frames of one sequence at the options' size, in this thread.
RenderBenchmark benchmark_renderer(const SynthWriterOptions& options, int64_t frames);

}  // namespace endoddc::synthetic
