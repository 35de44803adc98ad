// endoddc_synth: writes synthetic colon datasets (c3vd folders or HDF5 lists) and sequences.
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/tool_main.h"
#include "endoddc/data/data_error.h"
#include "endoddc/synthetic/synthetic_writer.h"

int main(int argc, char** argv) {
  using namespace endoddc::synthetic;
  using endoddc::data::DataError;
  CLI::App app{"Writes synthetic colon frames (RGB, exact depth in mm, C3VD-like intrinsics)."};
  SynthWriterOptions o;
  std::string format = "c3vd";
  std::string settings = "default";
  bool benchmark = false;
  bool quiet = false;
  app.add_option("--out", o.out_dir, "output folder");
  app.add_option("--frames", o.frames, "frames in all splits together, or in the sequence")->check(CLI::PositiveNumber);
  app.add_option("--seed", o.seed, "seed of every random choice");
  app.add_option("--format", format, "c3vd (PNG + uint16 TIFF) or h5 (HDF5 list + split.json)")
      ->check(CLI::IsMember({"c3vd", "h5"}));
  app.add_option("--height", o.height, "image height")->check(CLI::PositiveNumber);
  app.add_option("--width", o.width, "image width")->check(CLI::PositiveNumber);
  app.add_option("--frames-per-sequence", o.frames_per_sequence, "frames per scene in a dataset")
      ->check(CLI::PositiveNumber);
  std::vector<double> split{o.split_fractions.begin(), o.split_fractions.end()};
  app.add_option("--split", split, "train, val and test fractions (sum 1)")->expected(3);
  app.add_option("--step-mm", o.dataset_step_mm, "camera advance between dataset frames (mm)");
  app.add_flag("--sequence", o.sequence, "write one temporally coherent sequence (for bags) instead");
  app.add_option("--sequence-step-mm", o.sequence_step_mm, "camera advance between sequence frames (mm)");
  app.add_option("--frame-rate", o.frame_rate_hz, "time stamps of sequence frames (Hz)");
  app.add_option("--sensor-noise", o.render.sensor_noise, "std. dev. of RGB noise on [0,1] values");
  app.add_option("--settings", settings,
                 "renderer settings of the scenes: default, randomized (drawn from the training ranges) or a "
                 "held-out setting outside them (light_placement, exposure_mode, tissue, wall_shape, all)")
      ->check(CLI::IsMember(synth_settings_names()));
  app.add_flag("--benchmark", benchmark, "render --frames frames in this thread and print frames/s; writes nothing");
  app.add_flag("--quiet", quiet, "no progress output");
  CLI11_PARSE(app, argc, argv);

  return endoddc::tools::run_tool("endoddc_synth", [&] {
    o.format = parse_synth_format(format);
    o.settings = parse_synth_settings(settings);
    std::copy(split.begin(), split.end(), o.split_fractions.begin());
    if (benchmark) {
      const auto b = benchmark_renderer(o, o.frames);
      std::printf(
          "rendered %lld frames of %lldx%lld in %.3f s wall (%.1f frames/s), %.3f s thread CPU "
          "(%.1f frames/s per core); scene build %.3f s\n",
          static_cast<long long>(b.frames), static_cast<long long>(o.height), static_cast<long long>(o.width),
          b.render_s, b.frames_per_second, b.render_cpu_s, b.frames_per_cpu_second, b.scene_build_s);
      return 0;
    }
    if (o.out_dir.empty()) throw DataError("--out", "required unless --benchmark");
    const auto report = write_synthetic(o, [&](int64_t done, int64_t total) {
      if (!quiet && (done == total || done % 50 == 0)) {
        std::fprintf(stderr, "\r%lld / %lld frames", static_cast<long long>(done), static_cast<long long>(total));
        if (done == total) std::fprintf(stderr, "\n");
      }
    });
    if (o.sequence) {
      std::printf("wrote a sequence of %lld frames to %s\n", static_cast<long long>(report.sequence_frames),
                  o.out_dir.c_str());
    } else {
      std::printf("wrote %lld train, %lld val, %lld test frames (%s) to %s\n",
                  static_cast<long long>(report.split_frames[0]), static_cast<long long>(report.split_frames[1]),
                  static_cast<long long>(report.split_frames[2]), format.c_str(), o.out_dir.c_str());
    }
    return 0;
  });
}
