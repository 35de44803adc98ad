#include "endoddc/synthetic/synthetic_writer.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <system_error>

#include <time.h>

#include <nlohmann/json.hpp>

#include "endoddc/data/data_error.h"
#include "endoddc/data/h5_list_dataset.h"
#include "endoddc/data/image_folder_dataset.h"

namespace fs = std::filesystem;

namespace endoddc::synthetic {
// The data floor's types and helpers this file uses.
using data::DataError;
using data::DepthSample;
using data::FolderFormat;
using data::Intrinsics;
using data::SampleProcessing;
using data::mix_seed;
using data::write_folder_frame;
using data::write_h5_frame;
using data::write_split_json;
namespace {

constexpr uint64_t kSequenceStream = 7;

std::string frame_name(int64_t i) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%04lld", static_cast<long long>(i));
  return buf;
}

std::string seq_name(int64_t q) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "seq_%03lld", static_cast<long long>(q));
  return buf;
}

void check(const SynthWriterOptions& o) {
  if (o.out_dir.empty()) throw DataError("out_dir", "no output folder given");
  if (o.frames <= 0) throw DataError("frames", "must be positive");
  if (o.height <= 0 || o.width <= 0) throw DataError("height/width", "must be positive");
  if (o.frames_per_sequence <= 0) throw DataError("frames_per_sequence", "must be positive");
  double total = 0.0;
  for (double f : o.split_fractions) {
    if (f < 0.0) throw DataError("split_fractions", "must be non-negative");
    total += f;
  }
  if (std::abs(total - 1.0) > 1e-6) throw DataError("split_fractions", "must sum to 1");
  if (o.frame_rate_hz <= 0.0) throw DataError("frame_rate_hz", "must be positive");
}

ColonRenderOptions render_options(const SynthWriterOptions& o) {
  ColonRenderOptions r = o.render;
  r.height = o.height;
  r.width = o.width;
  return r;
}

// Writes a frame in the chosen format; returns the written paths (relative to out_dir).
std::vector<std::string> write_frame(const SynthWriterOptions& o, const std::string& rel_prefix,
                                     const DepthSample& sample) {
  const std::string prefix = (fs::path(o.out_dir) / rel_prefix).string();
  if (o.format == SynthFormat::kC3vd) {
    const auto f = FolderFormat::c3vd();
    write_folder_frame(prefix, sample, f);
    return {rel_prefix + f.color_suffix, rel_prefix + f.depth_suffix};
  }
  write_h5_frame(prefix + ".h5", sample);
  return {rel_prefix + ".h5"};
}

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

void write_json(const std::string& path, const nlohmann::json& j) {
  std::ofstream out(path);
  out << j.dump(1) << "\n";
  if (!out) throw DataError(path, "cannot write");
}

nlohmann::json intrinsics_json(const Intrinsics& k) { return {k.fx, k.fy, k.cx, k.cy}; }

}  // namespace

SynthFormat parse_synth_format(const std::string& name) {
  if (name == "c3vd") return SynthFormat::kC3vd;
  if (name == "h5") return SynthFormat::kH5;
  throw DataError("format", "unknown format '" + name + "' (c3vd or h5)");
}

const char* split_name(DataSplit split) {
  switch (split) {
    case DataSplit::kTrain:
      return "train";
    case DataSplit::kVal:
      return "val";
    case DataSplit::kTest:
      return "test";
  }
  return "?";
}

std::array<int64_t, 3> split_counts(int64_t frames, const std::array<double, 3>& f) {
  const auto train = static_cast<int64_t>(std::llround(frames * f[0]));
  const auto val = std::min(frames - train, static_cast<int64_t>(std::llround(frames * f[1])));
  return {train, val, frames - train - val};
}

uint64_t split_seed(uint64_t seed, DataSplit split) { return mix_seed(seed, 1 + static_cast<uint64_t>(split)); }

SynthSettingsChoice parse_synth_settings(const std::string& name) {
  if (name == "default") return {};
  if (name == "randomized") return {SynthSettings::kRandomized};
  for (const auto h : held_out_settings()) {
    if (name == held_out_name(h)) return {SynthSettings::kHeldOut, h};
  }
  std::string known;
  for (const auto& n : synth_settings_names()) known += (known.empty() ? "" : ", ") + n;
  throw DataError("settings", "unknown '" + name + "' (known: " + known + ")");
}

std::string synth_settings_name(const SynthSettingsChoice& choice) {
  switch (choice.kind) {
    case SynthSettings::kDefault:
      return "default";
    case SynthSettings::kRandomized:
      return "randomized";
    case SynthSettings::kHeldOut:
      return held_out_name(choice.held_out);
  }
  return "?";
}

std::vector<std::string> synth_settings_names() {
  std::vector<std::string> names{"default", "randomized"};
  for (const auto h : held_out_settings()) names.emplace_back(held_out_name(h));
  return names;
}

namespace {

// The writer's settings choice applied to a dataset built from its scene and render options.
SyntheticColonDatasetOptions with_settings(SyntheticColonDatasetOptions d, const SynthSettingsChoice& choice) {
  switch (choice.kind) {
    case SynthSettings::kDefault:
      return d;
    case SynthSettings::kRandomized:
      d.randomization = training_randomization();
      return d;
    case SynthSettings::kHeldOut:
      return with_fixed_settings(d, held_out(choice.held_out, {d.scene, d.render}));
  }
  return d;
}

}  // namespace

SyntheticColonDatasetOptions synthetic_split_options(const SynthWriterOptions& o, DataSplit split) {
  SyntheticColonDatasetOptions d;
  d.scene = o.scene;
  d.render = render_options(o);
  d.path = o.path;
  d.path.step_mm = o.dataset_step_mm;
  d.frames = split_counts(o.frames, o.split_fractions)[static_cast<size_t>(split)];
  d.frames_per_sequence = o.frames_per_sequence;
  d.seed = split_seed(o.seed, split);
  return with_settings(d, o.settings);
}

SyntheticColonDatasetOptions synthetic_sequence_options(const SynthWriterOptions& o) {
  SyntheticColonDatasetOptions d;
  d.scene = o.scene;
  d.render = render_options(o);
  d.path = o.path;
  d.path.step_mm = o.sequence_step_mm;
  d.frames = o.frames;
  d.frames_per_sequence = o.frames;
  d.seed = mix_seed(o.seed, kSequenceStream);
  return with_settings(d, o.settings);
}

SynthWriteReport write_synthetic(const SynthWriterOptions& o,
                                 const std::function<void(int64_t, int64_t)>& progress) {
  check(o);
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec) throw DataError(o.out_dir, "cannot create folder: " + ec.message());
  SynthWriteReport report;
  SampleProcessing raw;
  raw.sparse.reset();
  const std::string format = o.format == SynthFormat::kC3vd ? "c3vd" : "h5";

  if (o.sequence) {
    const auto opts = synthetic_sequence_options(o);
    SyntheticColonDataset data(opts, raw);
    nlohmann::json frames = nlohmann::json::array();
    std::vector<std::string> h5_files;
    for (int64_t i = 0; i < o.frames; ++i) {
      const RenderedFrame frame = data.render(static_cast<size_t>(i));
      const auto files = write_frame(o, "sequence/" + frame_name(i), to_depth_sample(frame, frame_name(i)));
      report.files.insert(report.files.end(), files.begin(), files.end());
      if (o.format == SynthFormat::kH5) h5_files.push_back(files.front());
      frames.push_back({{"index", i},
                        {"stamp_s", static_cast<double>(i) / o.frame_rate_hz},
                        {"files", files},
                        {"pose", {{"rotation", frame.pose.rotation}, {"position_mm", frame.pose.position_mm}}}});
      if (progress) progress(i + 1, o.frames);
    }
    report.sequence_frames = o.frames;
    if (o.format == SynthFormat::kH5) {
      write_split_json((fs::path(o.out_dir) / "split.json").string(), {{"test", h5_files}});
      report.files.push_back("split.json");
    }
    write_json((fs::path(o.out_dir) / "sequence.json").string(),
               {{"format", format},
                {"height", o.height},
                {"width", o.width},
                {"intrinsics", intrinsics_json(opts.render.resolved_intrinsics())},
                {"max_depth_mm", opts.render.max_depth_mm},
                {"frame_rate_hz", o.frame_rate_hz},
                {"step_mm", opts.path.step_mm},
                {"seed", o.seed},
                {"settings", synth_settings_name(o.settings)},
                {"frames", frames}});
    report.files.push_back("sequence.json");
    return report;
  }

  const int64_t total = o.frames;
  int64_t done = 0;
  std::map<std::string, std::vector<std::string>> split_files;
  nlohmann::json splits = nlohmann::json::object();
  for (DataSplit split : {DataSplit::kTrain, DataSplit::kVal, DataSplit::kTest}) {
    const auto opts = synthetic_split_options(o, split);
    const std::string name = split_name(split);
    auto& list = split_files[name];
    if (opts.frames > 0) {
      SyntheticColonDataset data(opts, raw);
      for (int64_t i = 0; i < opts.frames; ++i) {
        const auto rel = name + "/" + seq_name(i / opts.frames_per_sequence) + "/" +
                         frame_name(i % opts.frames_per_sequence);
        const auto files = write_frame(o, rel, data.get(static_cast<size_t>(i)));
        report.files.insert(report.files.end(), files.begin(), files.end());
        list.push_back(files.front());
        if (progress) progress(++done, total);
      }
    }
    report.split_frames[static_cast<size_t>(split)] = opts.frames;
    splits[name] = {{"frames", opts.frames},
                    {"sequences", (opts.frames + opts.frames_per_sequence - 1) / opts.frames_per_sequence},
                    {"seed", opts.seed}};
  }
  if (o.format == SynthFormat::kH5) {
    write_split_json((fs::path(o.out_dir) / "split.json").string(), split_files);
    report.files.push_back("split.json");
  }
  const auto render = render_options(o);
  write_json((fs::path(o.out_dir) / "manifest.json").string(),
             {{"format", format},
              {"height", o.height},
              {"width", o.width},
              {"intrinsics", intrinsics_json(render.resolved_intrinsics())},
              {"max_depth_mm", render.max_depth_mm},
              {"depth_encoding", o.format == SynthFormat::kC3vd ? "uint16 tiff, mm = v / 65535 * 100, 0 and 65535 invalid"
                                                                 : "float32 mm, 0 invalid"},
              {"frames_per_sequence", o.frames_per_sequence},
              {"step_mm", o.dataset_step_mm},
              {"seed", o.seed},
              {"settings", synth_settings_name(o.settings)},
              {"splits", splits}});
  report.files.push_back("manifest.json");
  return report;
}

RenderBenchmark benchmark_renderer(const SynthWriterOptions& o, int64_t frames) {
  if (frames <= 0) throw DataError("frames", "must be positive");
  auto opts = synthetic_sequence_options(o);
  opts.frames = frames;
  opts.frames_per_sequence = frames;
  opts.scene.length_mm = std::max(opts.scene.length_mm, required_scene_length_mm(opts.path, frames, opts.render));
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  const SyntheticColon colon(opts.scene, opts.seed);
  const auto t1 = clock::now();
  const double cpu0 = thread_cpu_seconds();
  for (int64_t i = 0; i < frames; ++i) colon.render(colon.path_pose(opts.path, i), opts.render, i);
  const double cpu1 = thread_cpu_seconds();
  const auto t2 = clock::now();
  RenderBenchmark b;
  b.frames = frames;
  b.scene_build_s = std::chrono::duration<double>(t1 - t0).count();
  b.render_s = std::chrono::duration<double>(t2 - t1).count();
  b.render_cpu_s = cpu1 - cpu0;
  b.frames_per_second = frames / b.render_s;
  b.frames_per_cpu_second = frames / b.render_cpu_s;
  return b;
}

}  // namespace endoddc::synthetic
