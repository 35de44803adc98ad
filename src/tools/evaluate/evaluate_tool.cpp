#include "evaluate/evaluate_tool.h"

#include <algorithm>
#include <cstdio>
#include <set>

#include <CLI/CLI.hpp>

#include "common/pipeline_flags.h"
#include "common/tool_main.h"
#include "endoddc/data/data_error.h"
#include "endoddc/io/config_error.h"

namespace endoddc::tools {

namespace {

constexpr const char* kProgram = "endoddc_evaluate";
// Skipped frames listed one per line on stderr; the rest are counted (all are in summary.json).
constexpr size_t kMaxSkipLines = 5;

std::string format_row(const std::string& name, const eval::DepthMetrics& m, const eval::LatencyStats& latency) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), "%-10s %9.3f %9.3f %8.4f %7.4f %11.2f / %.2f\n", name.c_str(), m.rmse, m.mae, m.rel,
                m.delta_1_25, latency.median_ms, latency.p90_ms);
  return buf;
}

void report_skipped(const eval::EvalSummary& s, const std::string& program, const std::string& what,
                    std::ostream& err) {
  for (size_t i = 0; i < s.skipped.size() && i < kMaxSkipLines; ++i) {
    const auto& k = s.skipped[i];
    err << program << ": warning: " << what << "skipped frame " << k.index << " '" << k.id << "': " << k.reason << "\n";
  }
  if (s.skipped.size() > kMaxSkipLines) {
    err << program << ": warning: " << what << (s.skipped.size() - kMaxSkipLines)
        << " more frames skipped (see summary.json)\n";
  }
}

}  // namespace

pipeline::PipelineOptions EvaluateConfig::default_pipeline() {
  pipeline::PipelineOptions p;
  p.threads = 2;
  return p;
}

void add_evaluation_flags(CLI::App& app, EvaluateConfig& c) {
  app.add_option("--out", c.out_dir, "output folder: summary.json, frames.csv, panels/, plots")->required();
  add_pipeline_flags(app, c.pipeline, PipelineFlagGroups{/*correction_spacing=*/true, /*self_check=*/true});
  app.add_option("--points", c.points, "sparse points per frame drawn from the GT; 0 = the source's own sparse input");
  app.add_option("--sweep", c.sweep, "also evaluate at these point counts, e.g. 50,500,5000,50000")->delimiter(',');
  app.add_option("--pattern", c.pattern,
                 "sensor pattern of the --points samples: uniform (random valid pixels), grid (ToF grid), spots "
                 "(spot lattice), stereo (textured, unsaturated, away from depth edges)")
      ->check(CLI::IsMember(data::sparse_pattern_names()));
  app.add_option("--grid-fov", c.sensor.grid.fov_fraction, "grid: share of height and width the grid spans");
  app.add_option("--grid-jitter", c.sensor.grid.jitter_px, "grid: random offset of each point, px");
  app.add_option("--spot-radius", c.sensor.spots.radius_px, "spots: radius of a spot, px (0 = one pixel)");
  app.add_option("--spot-fov", c.sensor.spots.fov_radius_fraction, "spots: field of view, share of the half diagonal");
  app.add_option("--stereo-min-texture", c.sensor.stereo.min_texture,
                 "stereo: grey-level standard deviation below which matching fails");
  app.add_option("--noise-sigma", c.noise_sigma_mm, "depth noise: sigma in mm (plus --noise-relative * depth)");
  app.add_option("--noise-relative", c.noise_relative, "depth noise: sigma as a share of the depth");
  app.add_option("--outliers", c.outlier_fraction, "share of the samples replaced by outliers in (0, 2 * depth]");
  app.add_option("--frames", c.frames, "evaluate at most N frames (0 = all)");
  app.add_option("--seed", c.seed, "seed of the sparse sampling");
  app.add_option("--panels", c.panels, "PNG panels of the first N evaluated frames");
  app.add_option("--baselines", c.baselines, "comma-separated: nearest, ip_basic, linear, or none")->delimiter(',');
  app.add_flag("--quiet", c.quiet, "no progress output");
}

bool parse_command_line(CLI::App& app, const std::string& program, int argc, const char* const* argv,
                        std::ostream& out, std::ostream& err, int& exit_code) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    exit_code = app.exit(e, out, err);
    return false;
  } catch (const CLI::CallForAllHelp& e) {
    exit_code = app.exit(e, out, err);
    return false;
  } catch (const CLI::ParseError& e) {
    err << program << ": error: " << e.what() << " (see --help)\n";
    exit_code = e.get_exit_code() != 0 ? e.get_exit_code() : 1;
    return false;
  }
  return true;
}

std::optional<EvaluateConfig> parse_evaluate_args(int argc, const char* const* argv, std::ostream& out,
                                                  std::ostream& err, int& exit_code) {
  EvaluateConfig c;
  CLI::App app{"endoddc_evaluate: depth-completion metrics (NETWORK.md 12.5), latency and memory of the pipeline on a "
               "dataset's test frames, beside the nearest and IP-Basic baselines"};
  app.add_option("--data", c.data_dir, "dataset folder (its test/ split if it has one), or an h5 split file")
      ->required();
  app.add_option("--format", c.format, "c3vd | h5 | stereomis")->required();
  add_evaluation_flags(app, c);
  if (!parse_command_line(app, kProgram, argc, argv, out, err, exit_code)) return std::nullopt;
  if (c.baselines.size() == 1 && c.baselines.front() == "none") c.baselines.clear();
  return c;
}

void validate(const EvaluateConfig& c) {
  auto fail = [](const std::string& what) { throw io::ConfigError(what); };
  if (c.points < 0) fail("--points must be >= 0 (0 = the dataset's own sparse input)");
  if (c.frames < 0) fail("--frames must be >= 0 (0 = all)");
  const auto& p = c.pipeline;
  if (p.threads < 0) fail("--threads must be >= 0");
  if (c.panels < 0) fail("--panels must be >= 0");
  if (p.self_check.fallback != pipeline::Fallback::kNone && !p.self_check.enabled) fail("--fallback needs --self-check");
  if (c.pattern != "uniform" && c.points == 0) fail("--pattern " + c.pattern + " needs --points > 0");
  if (c.noise_sigma_mm < 0.0 || c.noise_relative < 0.0 || !(c.outlier_fraction >= 0.0 && c.outlier_fraction <= 1.0)) {
    fail("--noise-sigma and --noise-relative must be >= 0, --outliers in [0, 1]");
  }
  try {
    // A pattern shape that cannot work fails here, not at the first frame.
    const auto sensor = to_evaluator_options(c).sensor;
    data::DepthSample probe;
    probe.gt_depth_mm = torch::full({1, 16, 16}, 50.0f);
    probe.rgb = torch::full({3, 16, 16}, 0.5f);
    data::Rng rng(0);
    data::simulate_sparse_depth(probe, data::sensor_for_count(sensor, std::max<int64_t>(c.points, 1), 16, 16), rng);
  } catch (const data::DataError& e) {
    fail("--pattern " + c.pattern + ": " + e.problem());
  }
  if (p.network_height < 0 || p.network_width < 0 || (p.network_height == 0) != (p.network_width == 0)) {
    fail("--network-height and --network-width must be given together, and positive");
  }
  std::set<int64_t> seen;
  for (const auto n : c.sweep) {
    if (n <= 0) fail("--sweep: point counts must be positive, got " + std::to_string(n));
    if (!seen.insert(n).second) fail("--sweep: point count " + std::to_string(n) + " given twice");
  }
  try {
    to_evaluator_options(c).validate();
  } catch (const eval::EvalError& e) {
    fail(std::string("--baselines: ") + e.what());
  }
}

eval::EvaluatorOptions to_evaluator_options(const EvaluateConfig& c) {
  eval::EvaluatorOptions e;
  e.points = c.points;
  e.seed = c.seed;
  e.sensor = c.sensor;
  e.sensor.pattern = data::parse_sparse_pattern(c.pattern);
  if (c.noise_sigma_mm > 0.0 || c.noise_relative > 0.0 || c.outlier_fraction > 0.0) {
    e.sensor.noise = data::DepthNoiseOptions{c.noise_sigma_mm, c.noise_relative, c.outlier_fraction};
  }
  e.baselines = c.baselines;
  e.out_dir = c.out_dir;
  e.panel_frames = c.panels;
  e.write_csv = true;
  return e;
}

std::string format_summary(const eval::EvalSummary& s, const std::vector<eval::SweepPoint>& sweep) {
  std::string text;
  char buf[256];
  text += s.source + "\n";
  std::snprintf(buf, sizeof(buf), "model %s on %s (%s); %s; %lld frames evaluated, %zu skipped; coverage %.1f %%\n",
                s.model.c_str(), s.device.c_str(), s.precision.c_str(),
                s.points > 0 ? (std::to_string(s.points) + " sparse points per frame (" + s.pattern + ", seed " +
                                std::to_string(s.seed) + ")").c_str()
                             : "the dataset's own sparse input",
                static_cast<long long>(s.frames), s.skipped.size(), 100.0 * s.coverage);
  text += buf;
  text += "method       RMSE mm    MAE mm      REL      d1  latency ms median / p90\n";
  text += format_row("model", s.model_summary.metrics, s.model_summary.latency);
  for (const auto& b : s.baselines) text += format_row(b.name, b.metrics, b.latency);
  if (!sweep.empty()) {
    text += "sweep, RMSE mm:\n";
    std::snprintf(buf, sizeof(buf), "%8s %10s", "points", "model");
    text += buf;
    for (const auto& b : s.baselines) {
      std::snprintf(buf, sizeof(buf), " %10s", b.name.c_str());
      text += buf;
    }
    text += "\n";
    for (const auto& p : sweep) {
      std::snprintf(buf, sizeof(buf), "%8lld %10.3f", static_cast<long long>(p.points), p.summary.model_summary.metrics.rmse);
      text += buf;
      for (const auto& b : p.summary.baselines) {
        std::snprintf(buf, sizeof(buf), " %10.3f", b.metrics.rmse);
        text += buf;
      }
      text += "\n";
    }
  }
  if (s.self_check) {
    const auto& c = *s.self_check;
    std::snprintf(buf, sizeof(buf),
                  "self-check: %lld frames checked, model worse than nearest fill on %lld (truly: %lld), verdict "
                  "agreement %.2f, rank correlation of estimated and true MAE %.2f, fallback on %lld\n",
                  static_cast<long long>(c.checked_frames), static_cast<long long>(c.model_worse_frames),
                  static_cast<long long>(c.truly_worse_frames), c.verdict_agreement, c.mae_rank_correlation,
                  static_cast<long long>(c.fallback_frames));
    text += buf;
  }
  if (!s.summary_json.empty()) text += "summary: " + s.summary_json + "\n";
  return text;
}

eval::SweepResult run_evaluate(const EvaluateConfig& config, std::ostream& out, std::ostream& err) {
  const eval::FrameSourceFactory factory = [&config] {
    return eval::make_dataset_source(config.data_dir, config.format, config.frames);
  };
  return run_evaluation(config, factory, kProgram, out, err);
}

eval::SweepResult run_evaluation(const EvaluateConfig& config, const eval::FrameSourceFactory& factory,
                                 const std::string& program, std::ostream& out, std::ostream& err) {
  validate(config);
  auto source = factory();  // a bad folder, format or bag fails here, before the model loads

  if (!config.pipeline.model.empty()) {
    err << program << ": warning: --model: evaluating a randomly initialised '" << config.pipeline.model << "' model\n";
  }
  pipeline::CompletionPipeline pipeline(config.pipeline);

  auto options = to_evaluator_options(config);
  std::string phase;  // which run of a sweep the progress line belongs to
  int64_t evaluated = 0, skipped = 0;
  if (!config.quiet) {
    options.progress = [&](int64_t, const std::string&, bool ok) {
      ++(ok ? evaluated : skipped);
      err << "\r" << phase << evaluated << " frames evaluated, " << skipped << " skipped" << std::flush;
    };
  }
  auto end_progress = [&] {
    if (!config.quiet && evaluated + skipped > 0) err << "\n";
    evaluated = skipped = 0;
  };

  eval::SweepResult result;
  if (config.sweep.empty()) {
    try {
      result.main = eval::Evaluator(pipeline, options).run(*source);
    } catch (...) {
      end_progress();
      throw;
    }
    end_progress();
  } else {
    // run_sweep calls the factory for the main run, then for each count other than --points, in
    // order; the source opened above serves the main run.
    std::vector<int64_t> runs{config.points};
    for (const auto n : config.sweep) {
      if (n != config.points) runs.push_back(n);
    }
    size_t run = 0;
    const eval::FrameSourceFactory sweep_factory = [&]() -> std::unique_ptr<eval::FrameSource> {
      end_progress();
      if (run < runs.size()) phase = runs[run] > 0 ? std::to_string(runs[run]) + " points: " : "own sparse input: ";
      if (run++ == 0) return std::move(source);
      return factory();
    };
    try {
      result = eval::run_sweep(pipeline, options, sweep_factory, config.sweep);
    } catch (...) {
      end_progress();
      throw;
    }
    end_progress();
  }

  report_skipped(result.main, program, "", err);
  for (const auto& p : result.sweep) {
    if (p.points != config.points) report_skipped(p.summary, program, std::to_string(p.points) + " points: ", err);
  }
  out << format_summary(result.main, result.sweep);
  return result;
}

int evaluate_main(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  int exit_code = 0;
  const auto config = parse_evaluate_args(argc, argv, out, err, exit_code);
  if (!config) return exit_code;
  return run_tool(
      kProgram,
      [&] {
        run_evaluate(*config, out, err);
        return 0;
      },
      err);
}

}  // namespace endoddc::tools
