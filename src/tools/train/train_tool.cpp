#include "train/train_tool.h"

#include <cmath>
#include <filesystem>
#include <iostream>

#include "endoddc/eval/eval_error.h"
#include "endoddc/eval/line_plot.h"
#include "endoddc/train/trainer.h"

namespace endoddc::tools {

train::TrainOptions resolve_train_options(const std::string& config_path, const TrainOverrides& o) {
  auto options = train::load_train_options(config_path);
  auto apply = [](auto& field, const auto& value) {
    if (value) field = *value;
  };
  apply(options.out_dir, o.out_dir);
  apply(options.model, o.model);
  apply(options.device, o.device);
  apply(options.precision, o.precision);
  apply(options.init_weights, o.init_weights);
  apply(options.init_prefix, o.init_prefix);
  apply(options.max_steps, o.max_steps);
  apply(options.epochs, o.epochs);
  apply(options.batch_size, o.batch_size);
  apply(options.threads, o.threads);
  apply(options.data.workers, o.workers);
  apply(options.data.frames, o.frames);
  apply(options.data.val_frames, o.val_frames);
  apply(options.data.points, o.points);
  apply(options.optimizer.lr, o.lr);
  apply(options.seed, o.seed);
  // The overrides pass through the same validation as the file (and name the key on error).
  return train::train_options_from_string(train::train_options_to_json(options), config_path + " with overrides");
}

int run_training(const train::TrainOptions& options, bool resume, bool progress_bar) {
  const auto context = train::DistributedContext::from_environment();
  train::TrainerHooks hooks;
  hooks.progress_bar = progress_bar;
  train::Trainer trainer(options, resume, context, hooks);
  const auto result = trainer.run();
  if (context.rank == 0) {
    std::cout << "endoddc_train: " << result.steps << " steps (" << result.epochs_completed << " epochs this run, "
              << result.skipped_steps << " skipped), " << context.world_size << " process(es); "
              << (std::isfinite(result.best_val_rmse_mm)
                      ? "best validation RMSE " + std::to_string(result.best_val_rmse_mm) + " mm"
                      : std::string("no validation"))
              << "; outputs in " << options.out_dir << "\n";
  }
  return 0;
}

std::vector<std::string> plot_training(const std::string& run_dir) {
  namespace fs = std::filesystem;
  auto column = [](const auto& columns, const std::string& name) -> const std::vector<double>& {
    for (const auto& [key, values] : columns) {
      if (key == name) return values;
    }
    throw eval::EvalError("no column '" + name + "'");
  };
  std::vector<std::string> written;
  const auto train = eval::read_numeric_csv((fs::path(run_dir) / "train_log.csv").string());
  std::vector<eval::PlotSeries> losses;
  for (const char* name : {"total", "l1", "l2", "grad", "noise"}) {
    losses.push_back({name, column(train, "step"), column(train, name)});
  }
  eval::LinePlotOptions options;
  options.title = "training losses (weighted, per sample): " + run_dir;
  options.x_label = "step";
  options.y_label = "loss";
  options.log_y = true;
  written.push_back((fs::path(run_dir) / "loss_curves.png").string());
  eval::write_line_plot(written.back(), losses, options);
  const auto val_path = fs::path(run_dir) / "val_log.csv";
  if (fs::exists(val_path)) {
    const auto val = eval::read_numeric_csv(val_path.string());
    options.title = "validation: " + run_dir;
    options.x_label = "epoch";
    options.y_label = "RMSE mm";
    options.log_y = false;
    written.push_back((fs::path(run_dir) / "validation.png").string());
    eval::write_line_plot(written.back(),
                          {{"model", column(val, "epoch"), column(val, "rmse_mm")},
                           {"nearest fill", column(val, "epoch"), column(val, "nearest_rmse_mm")}},
                          options);
  }
  return written;
}

}  // namespace endoddc::tools
