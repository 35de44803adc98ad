// endoddc_train's command line: overrides on top of a config file, and the loss-curve plots.
#include "train/train_tool.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "endoddc/eval/eval_error.h"
#include "endoddc/io/config_error.h"
#include "support/shared_paths.h"

namespace endoddc::tools {
namespace {

namespace fs = std::filesystem;

std::string shipped_config() { return test::source_dir() + "/config/train/synthetic.yaml"; }

TEST(TrainTool, OverridesReplaceTheConfigsValues) {
  const auto plain = resolve_train_options(shipped_config(), {});
  TrainOverrides o;
  o.out_dir = "/tmp/elsewhere";
  o.max_steps = 7;
  o.batch_size = 3;
  o.lr = 1e-3;
  o.frames = 12;
  o.seed = 99;
  const auto changed = resolve_train_options(shipped_config(), o);
  EXPECT_EQ(changed.out_dir, "/tmp/elsewhere");
  EXPECT_EQ(changed.max_steps, 7);
  EXPECT_EQ(changed.batch_size, 3);
  EXPECT_DOUBLE_EQ(changed.optimizer.lr, 1e-3);
  EXPECT_EQ(changed.data.frames, 12);
  EXPECT_EQ(changed.seed, 99u);
  // Everything not overridden is the file's.
  EXPECT_EQ(changed.model, plain.model);
  EXPECT_EQ(changed.epochs, plain.epochs);
  EXPECT_EQ(changed.schedule.milestones, plain.schedule.milestones);
}

TEST(TrainTool, BadOverridesNameTheKey) {
  TrainOverrides o;
  o.batch_size = 0;
  try {
    resolve_train_options(shipped_config(), o);
    FAIL() << "accepted batch_size 0";
  } catch (const io::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("batch_size"), std::string::npos) << e.what();
  }
  EXPECT_THROW(resolve_train_options("/nonexistent/train.yaml", {}), io::ConfigError);
}

TEST(TrainTool, PlotsTheLogsAsPngs) {
  const fs::path dir = fs::temp_directory_path() / ("endoddc_train_plot_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  {
    std::ofstream log(dir / "train_log.csv");
    log << "step,epoch,lr,l1,l2,grad,noise,deployed,total,skipped,images_per_s,elapsed_s\n";
    for (int step = 1; step <= 20; ++step) {
      const double t = 10.0 / step;
      log << step << ",1,0.0005," << t << "," << t * t << "," << 0.5 * t << "," << 0.1 << ",0," << 2 * t + t * t
          << ",0,1.5," << step << "\n";
    }
  }
  auto written = plot_training(dir.string());
  ASSERT_EQ(written.size(), 1u);
  EXPECT_GT(fs::file_size(written[0]), 1000u);
  {
    std::ofstream val(dir / "val_log.csv");
    val << "epoch,step,rmse_mm,mae_mm,rel,delta1,nearest_rmse_mm,nearest_mae_mm\n1,10,4,2,0.1,0.9,3,1\n2,20,3,1.5,0.08,0.93,3,1\n";
  }
  written = plot_training(dir.string());
  ASSERT_EQ(written.size(), 2u);
  EXPECT_TRUE(fs::exists(dir / "validation.png"));
  fs::remove_all(dir);
  EXPECT_THROW(plot_training(dir.string()), eval::EvalError);
}

}  // namespace
}  // namespace endoddc::tools
