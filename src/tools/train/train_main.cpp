// endoddc_train: trains EndoDDC from a YAML config (see train_tool.h); run under torchrun for
// data-parallel training.
#include <CLI/CLI.hpp>
#include <iostream>

#include "common/tool_main.h"
#include "train/train_tool.h"

int main(int argc, char** argv) {
  CLI::App app{"endoddc_train: trains the EndoDDC network (single process, or one rank under torchrun)",
               "endoddc_train"};
  std::string config;
  bool resume = false, quiet = false;
  endoddc::tools::TrainOverrides o;
  std::string plot_dir;
  auto* config_option = app.add_option("--config", config, "training config YAML (config/train/*.yaml)");
  auto* plot_option = app.add_option("--plot", plot_dir, "draw RUN_DIR's logs as PNG loss and validation curves, then exit");
  config_option->excludes(plot_option);
  app.add_option("--out", o.out_dir, "output folder: train_log.csv, checkpoints/, val/, model_*.safetensors");
  app.add_option("--model", o.model, "model preset or YAML");
  app.add_option("--max-steps", o.max_steps, "stop after this many optimizer steps");
  app.add_flag("--resume", resume, "continue from the newest good checkpoint in OUT/checkpoints");
  app.add_option("--device", o.device, "cpu | cuda | cuda:N");
  app.add_option("--precision", o.precision, "fp32 | bf16 (autocast forward; float32 weights and optimizer)");
  app.add_option("--epochs", o.epochs, "epochs");
  app.add_option("--batch-size", o.batch_size, "samples per step and process");
  app.add_option("--lr", o.lr, "learning rate lr0");
  app.add_option("--threads", o.threads, "intra-op threads");
  app.add_option("--workers", o.workers, "data-loading threads");
  app.add_option("--frames", o.frames, "synthetic training frames per epoch");
  app.add_option("--val-frames", o.val_frames, "synthetic validation frames");
  app.add_option("--points", o.points, "sparse points per sample");
  app.add_option("--seed", o.seed, "run seed");
  app.add_option("--init-weights", o.init_weights, "safetensors weights to start from");
  app.add_option("--init-prefix", o.init_prefix, "only the tensors under this prefix, e.g. backbone.");
  app.add_flag("--quiet", quiet, "no progress line");
  CLI11_PARSE(app, argc, argv);
  return endoddc::tools::run_tool("endoddc_train", [&] {
    if (!plot_dir.empty()) {
      for (const auto& file : endoddc::tools::plot_training(plot_dir)) std::cout << "wrote " << file << "\n";
      return 0;
    }
    if (config.empty()) throw CLI::RequiredError("--config");
    return endoddc::tools::run_training(endoddc::tools::resolve_train_options(config, o), resume, !quiet);
  });
}
