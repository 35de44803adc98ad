// Checkpoints: complete round trips, bit-identical continuation after a resume, atomic files that
// survive truncation, stale temporaries and SIGKILL.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>
#include <type_traits>

#include "child_process.h"
#include "data/temp_dir.h"
#include "endoddc/diffusion/seeded_noise.h"
#include "endoddc/io/safetensors.h"
#include "endoddc/io/state_dict.h"
#include "endoddc/model/endoddc.h"
#include "endoddc/train/checkpoint.h"
#include "endoddc/train/depth_losses.h"
#include "endoddc/train/lr_schedule.h"
#include "endoddc/train/train_options.h"

namespace endoddc::train {
namespace {

namespace fs = std::filesystem;
using endoddc::test::TempDir;

constexpr uint64_t kDataSeed = 1234;
constexpr const char* kKillDirVariable = "ENDODDC_CHECKPOINT_KILL_DIR";

// ---------------------------------------------------------------------------------------------
// A small module with parameters, buffers (BatchNorm) and a draw from the global CPU generator
// (Dropout), trained on batches that are a function of the step.

torch::nn::Sequential make_small_model(uint64_t init_seed) {
  torch::manual_seed(init_seed);
  return torch::nn::Sequential(torch::nn::Linear(6, 16), torch::nn::BatchNorm1d(16), torch::nn::ReLU(),
                               torch::nn::Dropout(0.25), torch::nn::Linear(16, 3));
}

std::shared_ptr<torch::optim::AdamW> make_adamw(torch::nn::Module& model, const TrainOptions& options) {
  torch::optim::AdamWOptions o(options.optimizer.lr);
  o.weight_decay(options.optimizer.weight_decay);
  o.betas(std::make_tuple(options.optimizer.betas[0], options.optimizer.betas[1]));
  o.eps(options.optimizer.eps);
  return std::make_shared<torch::optim::AdamW>(model.parameters(), o);
}

void set_lr(torch::optim::Optimizer& optimizer, double lr) {
  for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
}

TrainOptions small_run_options() {
  TrainOptions options;
  options.optimizer.lr = 1e-2;
  options.schedule.milestones = {1, 2};
  return options;
}

constexpr int64_t kItersPerEpoch = 3;

// One optimizer step with the schedule's rate; progress advances like a trainer's.
void small_model_step(torch::nn::Sequential& model, torch::optim::AdamW& optimizer, const TrainOptions& options,
                      TrainingProgress& progress) {
  auto generator = diffusion::make_cpu_generator(diffusion::derive_seed(progress.data_seed, progress.step));
  const auto x = torch::randn({8, 6}, generator);                                   // [8,6]
  const auto target = torch::randn({8, 3}, generator);                              // [8,3]
  model->train();
  optimizer.zero_grad();
  const auto loss = (model->forward(x) - target).pow(2).mean();
  loss.backward();
  set_lr(optimizer, learning_rate(options, progress.epoch, progress.step_in_epoch + 1, kItersPerEpoch));
  optimizer.step();
  ++progress.step;
  if (++progress.step_in_epoch == kItersPerEpoch) {
    ++progress.epoch;
    progress.step_in_epoch = 0;
  }
}

void expect_modules_identical(torch::nn::Module& a, torch::nn::Module& b) {
  const auto ta = io::ordered_state_dict(a), tb = io::ordered_state_dict(b);
  ASSERT_EQ(ta.size(), tb.size());
  for (size_t i = 0; i < ta.size(); ++i) {
    ASSERT_EQ(ta[i].first, tb[i].first);
    EXPECT_TRUE(torch::equal(ta[i].second, tb[i].second)) << ta[i].first << " differs";
  }
}

// Whether an optimizer state key is the parameter's: the printed TensorImpl pointer in libtorch
// 1.x (string keys), the pointer itself in 2.x (void* keys).
template <typename Key>
bool is_key_of(const Key& key, const torch::Tensor& p) {
  if constexpr (std::is_same_v<Key, std::string>) {
    std::ostringstream text;
    text << p.unsafeGetTensorImpl();
    return key == text.str();
  } else {
    return key == static_cast<Key>(p.unsafeGetTensorImpl());
  }
}

// The optimizer's state of one parameter, found through the public state() map.
const torch::optim::AdamWParamState& adamw_state(const torch::optim::AdamW& optimizer, const torch::Tensor& p) {
  for (const auto& [key, state] : optimizer.state())
    if (is_key_of(key, p)) return static_cast<const torch::optim::AdamWParamState&>(*state);
  throw std::runtime_error("no optimizer state for a parameter");
}

class CheckpointTest : public ::testing::Test {
 protected:
  void SetUp() override { torch::set_num_threads(1); }
};

TEST_F(CheckpointTest, FileNamesAndListing) {
  TempDir dir("ckpt_names");
  EXPECT_EQ(fs::path(checkpoint_path(dir.path(), 1234)).filename(), "step_00001234.safetensors");
  EXPECT_TRUE(list_checkpoints(dir.file("absent")).empty());
  for (const char* name : {"step_00000003.safetensors", "step_00000010.safetensors", "step_00000002.safetensors",
                           "step_00000004.safetensors.tmp.Ab12Cd", "step_x.safetensors", "model_best.safetensors",
                           "notes.txt"})
    endoddc::test::write_text(dir.file(name), "x");
  const auto files = list_checkpoints(dir.path());
  ASSERT_EQ(files.size(), 3u);
  EXPECT_EQ(files[0].step, 2);
  EXPECT_EQ(files[1].step, 3);
  EXPECT_EQ(files[2].step, 10);
  const auto removed = remove_stale_temporaries(dir.path());
  ASSERT_EQ(removed.size(), 1u);
  EXPECT_FALSE(fs::exists(dir.file("step_00000004.safetensors.tmp.Ab12Cd")));
  EXPECT_TRUE(fs::exists(dir.file("notes.txt")));
}

TEST_F(CheckpointTest, SaveLoadRestoresParametersOptimizerStateAndCounters) {
  TempDir dir("ckpt_roundtrip");
  const auto options = small_run_options();
  auto model = make_small_model(1);
  auto optimizer = make_adamw(*model, options);
  TrainingState state{model.ptr(), optimizer, {}, train_options_to_json(options), {}};
  state.progress.data_seed = kDataSeed;
  for (int i = 0; i < 4; ++i) small_model_step(model, *optimizer, options, state.progress);
  state.progress.consecutive_nonfinite = 2;
  state.progress.best_val_rmse = 3.25;
  state.progress.best_epoch = 1;
  state.cpu_rng_state = capture_cpu_rng_state();
  const auto path = save_checkpoint(dir.path(), state);
  EXPECT_EQ(path, checkpoint_path(dir.path(), 4));

  // The file's layout (documented in checkpoint.h).
  const auto file = io::read_safetensors(path);
  EXPECT_TRUE(file.contains("model.0.weight"));
  EXPECT_TRUE(file.contains("model.1.running_mean"));
  EXPECT_TRUE(file.contains("optimizer.0.exp_avg"));
  EXPECT_TRUE(file.contains("optimizer.0.exp_avg_sq"));
  EXPECT_TRUE(file.contains("optimizer.0.step"));
  EXPECT_TRUE(file.contains("rng.cpu"));
  EXPECT_EQ(file.metadata.at("format"), kCheckpointFormat);

  auto fresh_model = make_small_model(99);
  auto fresh_optimizer = make_adamw(*fresh_model, TrainOptions{});
  TrainingState restored{fresh_model.ptr(), fresh_optimizer, {}, "", {}};
  load_checkpoint(path, restored);

  expect_modules_identical(*model, *fresh_model);
  const auto params = model->parameters(), fresh_params = fresh_model->parameters();
  ASSERT_EQ(fresh_optimizer->state().size(), params.size());
  for (size_t i = 0; i < params.size(); ++i) {
    const auto& a = adamw_state(*optimizer, params[i]);
    const auto& b = adamw_state(*fresh_optimizer, fresh_params[i]);
    EXPECT_EQ(a.step(), b.step());
    EXPECT_EQ(b.step(), 4);
    EXPECT_TRUE(torch::equal(a.exp_avg(), b.exp_avg()));
    EXPECT_TRUE(torch::equal(a.exp_avg_sq(), b.exp_avg_sq()));
    // The restored state is the optimizer's own copy, not a view of the file's.
    EXPECT_NE(a.exp_avg().data_ptr(), b.exp_avg().data_ptr());
  }
  const auto& group = static_cast<const torch::optim::AdamWOptions&>(fresh_optimizer->param_groups()[0].options());
  const auto& original = static_cast<const torch::optim::AdamWOptions&>(optimizer->param_groups()[0].options());
  EXPECT_EQ(group.lr(), original.lr());
  EXPECT_EQ(group.weight_decay(), options.optimizer.weight_decay);

  EXPECT_EQ(restored.progress.epoch, state.progress.epoch);
  EXPECT_EQ(restored.progress.epoch, 2);
  EXPECT_EQ(restored.progress.step_in_epoch, 1);
  EXPECT_EQ(restored.progress.step, 4);
  EXPECT_EQ(restored.progress.data_seed, kDataSeed);
  EXPECT_EQ(restored.progress.consecutive_nonfinite, 2);
  EXPECT_EQ(restored.progress.best_val_rmse, 3.25);
  EXPECT_EQ(restored.progress.best_epoch, 1);
  EXPECT_EQ(restored.train_options_json, state.train_options_json);
  ASSERT_TRUE(restored.cpu_rng_state.defined());
  EXPECT_TRUE(torch::equal(restored.cpu_rng_state, state.cpu_rng_state));
  // The stored options are a valid TrainOptions document.
  EXPECT_EQ(train_options_to_json(train_options_from_string(restored.train_options_json, "checkpoint")),
            state.train_options_json);
}

TEST_F(CheckpointTest, NoValidationYetIsStoredAsInfinity) {
  TempDir dir("ckpt_inf");
  auto model = make_small_model(1);
  auto optimizer = make_adamw(*model, TrainOptions{});
  TrainingState state{model.ptr(), optimizer, {}, "{}", {}};
  const auto path = save_checkpoint(dir.path(), state);  // no step yet: no optimizer state either
  TrainingState restored{make_small_model(2).ptr(), nullptr, {}, "", {}};
  restored.optimizer = make_adamw(*restored.model, TrainOptions{});
  load_checkpoint(path, restored);
  EXPECT_TRUE(std::isinf(restored.progress.best_val_rmse));
  EXPECT_TRUE(restored.optimizer->state().empty());
  EXPECT_FALSE(restored.cpu_rng_state.defined());
}

TEST_F(CheckpointTest, TwoNStepsEqualNStepsSaveLoadNStepsBitForBit) {
  constexpr int kN = 4;
  TempDir dir("ckpt_continue");
  const auto options = small_run_options();

  auto straight = make_small_model(5);
  auto straight_optimizer = make_adamw(*straight, options);
  TrainingProgress straight_progress;
  straight_progress.data_seed = kDataSeed;
  torch::manual_seed(77);
  for (int i = 0; i < 2 * kN; ++i) small_model_step(straight, *straight_optimizer, options, straight_progress);

  auto first = make_small_model(5);
  auto first_optimizer = make_adamw(*first, options);
  TrainingState state{first.ptr(), first_optimizer, {}, train_options_to_json(options), {}};
  state.progress.data_seed = kDataSeed;
  torch::manual_seed(77);
  for (int i = 0; i < kN; ++i) small_model_step(first, *first_optimizer, options, state.progress);
  state.cpu_rng_state = capture_cpu_rng_state();
  save_checkpoint(dir.path(), state);

  // Fresh objects with another initialisation and a disturbed global generator: everything that
  // matters must come from the file.
  torch::manual_seed(12345);
  auto second = make_small_model(6);
  auto second_optimizer = make_adamw(*second, TrainOptions{});
  TrainingState resumed{second.ptr(), second_optimizer, {}, "", {}};
  const auto loaded = load_latest_checkpoint(dir.path(), resumed);
  ASSERT_TRUE(loaded.has_value());
  EXPECT_EQ(loaded->step, kN);
  EXPECT_TRUE(loaded->skipped.empty());
  restore_cpu_rng_state(resumed.cpu_rng_state);
  for (int i = 0; i < kN; ++i) small_model_step(second, *second_optimizer, options, resumed.progress);

  expect_modules_identical(*straight, *second);
  EXPECT_EQ(resumed.progress.step, straight_progress.step);
  EXPECT_EQ(resumed.progress.epoch, straight_progress.epoch);
  EXPECT_EQ(resumed.progress.step_in_epoch, straight_progress.step_in_epoch);
}

// The real network: the tiny preset, trained with the reference losses, drawing its diffusion
// noise from the module's own stream (training_calls) and its drop path from the global generator.
struct TinyRun {
  model::EndoDdc net{nullptr};
  std::shared_ptr<torch::optim::AdamW> optimizer;
};

TinyRun make_tiny(uint64_t init_seed, const TrainOptions& options) {
  torch::manual_seed(init_seed);
  TinyRun run;
  run.net = model::EndoDdc(model::preset("tiny"));
  run.optimizer = make_adamw(*run.net, options);
  return run;
}

void tiny_step(TinyRun& run, const TrainOptions& options, TrainingProgress& progress) {
  auto generator = diffusion::make_cpu_generator(diffusion::derive_seed(progress.data_seed, progress.step));
  const auto rgb = torch::randn({2, 3, 32, 32}, generator);                         // [2,3,32,32]
  const auto gt_mm = 20.0 + 60.0 * torch::rand({2, 1, 32, 32}, generator);           // [2,1,32,32]
  const auto sparse_mm = gt_mm * (torch::rand({2, 1, 32, 32}, generator) < 0.1).to(torch::kFloat);
  run.net->train();
  run.optimizer->zero_grad();
  const auto out = run.net->forward_train(rgb, sparse_mm);
  const auto& l = options.loss;
  const auto terms = combine_losses(seq_l1_loss(out.depth_mm, gt_mm, l.max_depth_mm, l.gamma),
                                    seq_l2_loss(out.depth_mm, gt_mm, l.max_depth_mm, l.gamma),
                                    seq_grad_l1_loss(out.depth_grad, gt_mm, l.max_depth_mm, l.gamma,
                                                     /*log_depth=*/false, model::kGruDownsampleRate),
                                    noise_loss(out.noise_predicted, out.noise_target), l.weights, 2);
  terms.total.backward();
  set_lr(*run.optimizer, learning_rate(options, progress.epoch, progress.step_in_epoch + 1, kItersPerEpoch));
  run.optimizer->step();
  ++progress.step;
  if (++progress.step_in_epoch == kItersPerEpoch) {
    ++progress.epoch;
    progress.step_in_epoch = 0;
  }
}

TEST_F(CheckpointTest, TinyEndoDdcResumesBitForBit) {
  constexpr int kN = 2;
  TempDir dir("ckpt_tiny");
  auto options = small_run_options();
  options.model = "tiny";
  options.optimizer.lr = 1e-3;

  auto straight = make_tiny(3, options);
  TrainingProgress straight_progress;
  straight_progress.data_seed = kDataSeed;
  torch::manual_seed(21);
  for (int i = 0; i < 2 * kN; ++i) tiny_step(straight, options, straight_progress);
  EXPECT_EQ(straight.net->training_calls(), 2u * kN);

  auto first = make_tiny(3, options);
  TrainingState state{first.net.ptr(), first.optimizer, {}, train_options_to_json(options), {}};
  state.progress.data_seed = kDataSeed;
  torch::manual_seed(21);
  for (int i = 0; i < kN; ++i) tiny_step(first, options, state.progress);
  state.cpu_rng_state = capture_cpu_rng_state();
  const auto path = save_checkpoint(dir.path(), state);
  EXPECT_TRUE(io::read_safetensors(path).metadata.count("model_options"));

  torch::manual_seed(999);
  auto second = make_tiny(4, options);
  TrainingState resumed{second.net.ptr(), second.optimizer, {}, "", {}};
  ASSERT_TRUE(load_latest_checkpoint(dir.path(), resumed).has_value());
  EXPECT_EQ(second.net->training_calls(), static_cast<uint64_t>(kN));
  restore_cpu_rng_state(resumed.cpu_rng_state);
  for (int i = 0; i < kN; ++i) tiny_step(second, options, resumed.progress);

  expect_modules_identical(*straight.net, *second.net);
  EXPECT_EQ(second.net->training_calls(), straight.net->training_calls());
}

TEST_F(CheckpointTest, OtherModelOptionsAreRejectedAndLeaveTheStateUntouched) {
  TempDir dir("ckpt_other_model");
  auto tiny = make_tiny(3, TrainOptions{});
  TrainingState state{tiny.net.ptr(), tiny.optimizer, {}, "{}", {}};
  const auto path = save_checkpoint(dir.path(), state);

  auto other_options = model::preset("tiny");
  other_options.gru_iters = 3;
  torch::manual_seed(8);
  model::EndoDdc other(other_options);
  auto other_optimizer = make_adamw(*other, TrainOptions{});
  const auto before = io::ordered_state_dict(*other).front().second.clone();
  TrainingState target{other.ptr(), other_optimizer, {}, "untouched", {}};
  target.progress.step = 77;
  EXPECT_THROW(load_checkpoint(path, target), CheckpointError);
  EXPECT_EQ(target.progress.step, 77);
  EXPECT_EQ(target.train_options_json, "untouched");
  EXPECT_TRUE(torch::equal(io::ordered_state_dict(*other).front().second, before));

  // A module of another shape: the strict model load names the mismatch.
  auto small = make_small_model(1);
  auto small_optimizer = make_adamw(*small, TrainOptions{});
  TrainingState small_state{small.ptr(), small_optimizer, {}, "", {}};
  EXPECT_THROW(load_checkpoint(path, small_state), std::exception);
}

TEST_F(CheckpointTest, TruncatedNewestCheckpointFallsBackToThePreviousOne) {
  TempDir dir("ckpt_truncated");
  const auto options = small_run_options();
  auto model = make_small_model(1);
  auto optimizer = make_adamw(*model, options);
  TrainingState state{model.ptr(), optimizer, {}, "{}", {}};
  small_model_step(model, *optimizer, options, state.progress);
  save_checkpoint(dir.path(), state);
  const auto good = io::ordered_state_dict(*model).front().second.clone();
  small_model_step(model, *optimizer, options, state.progress);
  const auto newest = save_checkpoint(dir.path(), state);
  endoddc::test::truncate_file(newest, fs::file_size(newest) / 2);

  auto fresh = make_small_model(2);
  TrainingState restored{fresh.ptr(), make_adamw(*fresh, options), {}, "", {}};
  const auto loaded = load_latest_checkpoint(dir.path(), restored);
  ASSERT_TRUE(loaded.has_value());
  EXPECT_EQ(loaded->step, 1);
  EXPECT_EQ(restored.progress.step, 1);
  ASSERT_EQ(loaded->skipped.size(), 1u);
  EXPECT_NE(loaded->skipped[0].find(newest), std::string::npos) << loaded->skipped[0];
  EXPECT_TRUE(torch::equal(io::ordered_state_dict(*fresh).front().second, good));

  // When no checkpoint loads at all, that is an error naming them, not a silent fresh start.
  endoddc::test::truncate_file(checkpoint_path(dir.path(), 1), 5);
  try {
    load_latest_checkpoint(dir.path(), restored);
    FAIL() << "expected a CheckpointError";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("step_00000001"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("step_00000002"), std::string::npos) << e.what();
  }
}

TEST_F(CheckpointTest, StaleTemporaryIsIgnoredAndRemoved) {
  TempDir dir("ckpt_stale");
  auto model = make_small_model(1);
  auto optimizer = make_adamw(*model, TrainOptions{});
  TrainingState state{model.ptr(), optimizer, {}, "{}", {}};
  state.progress.step = 5;
  save_checkpoint(dir.path(), state);
  // What a writer killed mid-write leaves: a partial file under write_safetensors' temporary name.
  const auto stale = checkpoint_path(dir.path(), 6) + ".tmp.Qx81zP";
  endoddc::test::write_text(stale, "\x10\x00\x00\x00\x00\x00\x00\x00{\"a\":");

  auto fresh = make_small_model(2);
  TrainingState restored{fresh.ptr(), make_adamw(*fresh, TrainOptions{}), {}, "", {}};
  const auto loaded = load_latest_checkpoint(dir.path(), restored, /*remove_temporaries=*/false);
  ASSERT_TRUE(loaded.has_value());
  EXPECT_EQ(loaded->step, 5);
  EXPECT_TRUE(loaded->skipped.empty());
  EXPECT_TRUE(fs::exists(stale));  // left alone when asked to

  const auto again = load_latest_checkpoint(dir.path(), restored);
  ASSERT_TRUE(again.has_value());
  ASSERT_EQ(again->removed_temporaries.size(), 1u);
  EXPECT_FALSE(fs::exists(stale));
}

TEST_F(CheckpointTest, EmptyFolderHasNothingToResume) {
  TempDir dir("ckpt_empty");
  auto model = make_small_model(1);
  TrainingState state{model.ptr(), make_adamw(*model, TrainOptions{}), {}, "", {}};
  EXPECT_FALSE(load_latest_checkpoint(dir.path(), state).has_value());
  EXPECT_FALSE(load_latest_checkpoint(dir.file("absent"), state).has_value());
  TrainingState incomplete;
  EXPECT_THROW(save_checkpoint(dir.path(), incomplete), CheckpointError);
}

TEST_F(CheckpointTest, KeepsOnlyTheNewestN) {
  TempDir dir("ckpt_keep");
  auto model = make_small_model(1);
  TrainingState state{model.ptr(), make_adamw(*model, TrainOptions{}), {}, "{}", {}};
  for (int64_t step = 1; step <= 5; ++step) {
    state.progress.step = step;
    save_checkpoint(dir.path(), state, /*keep=*/3);
  }
  const auto files = list_checkpoints(dir.path());
  ASSERT_EQ(files.size(), 3u);
  EXPECT_EQ(files[0].step, 3);
  EXPECT_EQ(files[2].step, 5);
  // Nothing else was left behind.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator{}), 3);
}

TEST_F(CheckpointTest, NotACheckpointIsRejected) {
  TempDir dir("ckpt_foreign");
  auto model = make_small_model(1);
  io::save_weights(checkpoint_path(dir.path(), 1), *model, {{"format", "something-else"}});
  TrainingState state{model.ptr(), make_adamw(*model, TrainOptions{}), {}, "", {}};
  EXPECT_THROW(load_checkpoint(checkpoint_path(dir.path(), 1), state), CheckpointError);
}

// ---------------------------------------------------------------------------------------------
// SIGKILL while checkpoints are being written: the child (this binary, filtered to the test below)
// saves a ~12 MB checkpoint in a loop until the parent kills it.

TEST(CheckpointKillChild, SavesUntilKilled) {
  const std::string dir = endoddc::test::env_or_empty(kKillDirVariable);
  if (dir.empty()) GTEST_SKIP() << "child mode of CheckpointKill only";
  torch::set_num_threads(1);
  torch::manual_seed(1);
  auto model = torch::nn::Linear(1024, 1024);
  auto optimizer = std::make_shared<torch::optim::AdamW>(model->parameters(), torch::optim::AdamWOptions(1e-3));
  TrainingState state{model.ptr(), optimizer, {}, "{}", {}};
  load_latest_checkpoint(dir, state);  // a killed predecessor's last complete checkpoint, if any
  while (true) {
    optimizer->zero_grad();
    model->forward(torch::ones({1, 1024})).sum().backward();
    optimizer->step();
    ++state.progress.step;
    save_checkpoint(dir, state, /*keep=*/3);
  }
}

TEST(CheckpointKill, SigkillDuringWritesLeavesOnlyCompleteCheckpoints) {
  TempDir dir("ckpt_kill");
  const auto folder = dir.file("checkpoints");
  int64_t previous_newest = 0;
  for (int round = 0; round < 3; ++round) {
    endoddc::test::ChildProcess child("CheckpointKillChild.SavesUntilKilled", {{kKillDirVariable, folder}});
    // Wait until the child (resumed from the last round's newest checkpoint) has written two
    // more, then kill it at a moment unrelated to its progress.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    const auto newest = [&] {
      const auto files = list_checkpoints(folder);
      return files.empty() ? int64_t{0} : files.back().step;
    };
    while (newest() < previous_newest + 2 && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::this_thread::sleep_for(std::chrono::milliseconds(23 * (round + 1)));
    child.kill_now();
    EXPECT_EQ(child.wait(std::chrono::seconds(10)), 128 + SIGKILL);
    ASSERT_GE(newest(), previous_newest + 2) << "the child wrote no checkpoints in time";

    // Every file that carries a checkpoint name is complete; the newest one resumes.
    for (const auto& file : list_checkpoints(folder)) EXPECT_NO_THROW(io::read_safetensors(file.path)) << file.path;
    auto model = torch::nn::Linear(1024, 1024);
    TrainingState state{model.ptr(), std::make_shared<torch::optim::AdamW>(model->parameters()), {}, "", {}};
    const auto loaded = load_latest_checkpoint(folder, state);
    ASSERT_TRUE(loaded.has_value());
    EXPECT_TRUE(loaded->skipped.empty());
    EXPECT_EQ(state.progress.step, newest());
    // Whether the kill landed inside a write (a partial temporary was left) varies from run to run.
    std::cout << "[kill] round " << round << ": newest step " << newest() << ", partial temporaries removed: "
              << loaded->removed_temporaries.size() << "\n";
    // The optimizer state is the one of that step (AdamW counts its own steps).
    for (const auto& p : model->parameters()) EXPECT_EQ(adamw_state(*state.optimizer, p).step(), state.progress.step);
    for (const auto& entry : fs::directory_iterator(folder))
      EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
    previous_newest = newest();
  }
}

}  // namespace
}  // namespace endoddc::train
