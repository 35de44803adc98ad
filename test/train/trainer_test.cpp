// The training loop on the tiny preset and small synthetic frames: logs, checkpoints, validation and
// weights; resuming is bit-identical; non-finite steps are skipped and repeated ones stop the run;
// two ranks over Gloo stay identical and follow one process trained on the same global batch.
#include "endoddc/train/trainer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "endoddc/io/safetensors.h"
#include "endoddc/model/endoddc.h"
#include "endoddc/model/model_options_io.h"
#include "endoddc/model/model_weights.h"
#include "endoddc/pipeline/completion_pipeline.h"
#include "endoddc/train/checkpoint.h"
#include "child_process.h"

namespace endoddc::train {
namespace {

namespace fs = std::filesystem;

struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name)
      : path(fs::temp_directory_path() / ("endoddc_trainer_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string operator/(const std::string& leaf) const { return (path / leaf).string(); }
};

TrainOptions tiny_options(const std::string& out_dir) {
  TrainOptions o;
  o.model = "tiny";
  o.data.format = DataFormat::kSynthetic;
  o.data.height = 64;
  o.data.width = 96;
  o.data.frames = 6;  // 3 steps per epoch at batch 2
  o.data.val_frames = 2;
  o.data.points = 100;
  o.data.seed = 5;
  o.batch_size = 2;
  o.epochs = 2;
  o.schedule.milestones = {2};
  o.checkpoint_every_steps = 2;
  o.keep_checkpoints = 10;
  o.threads = 1;
  o.out_dir = out_dir;
  return o;
}

TrainerHooks quiet_hooks() {
  TrainerHooks hooks;
  hooks.progress_bar = false;
  return hooks;
}

std::vector<std::string> lines_of(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::map<std::string, torch::Tensor> tensors_of(const std::string& path) {
  const auto file = io::read_safetensors(path);
  return {file.tensors.begin(), file.tensors.end()};
}

// loss.deployed adds the loss on the depth the pipeline publishes to the reference's terms and
// changes nothing else: the same first step (same seed, data and forward) with and without it.
TEST(Trainer, TheDeployedDepthLossJoinsTheTotalOnlyWhenWeighted) {
  auto first_step = [](double weight, const std::string& name) {
    TempDir dir(name);
    auto options = tiny_options(dir.path.string());
    options.max_steps = 1;
    options.data.val_frames = 0;
    options.loss.weights.deployed = weight;
    StepRecord record;
    auto hooks = quiet_hooks();
    hooks.on_step = [&](const StepRecord& r) { record = r; };
    Trainer(options, /*resume=*/false, {}, hooks).run();
    return record;
  };
  const auto reference = first_step(0.0, "deployed_off");
  const auto weighted = first_step(3.0, "deployed_on");
  EXPECT_EQ(reference.deployed, 0.0);
  EXPECT_GT(weighted.deployed, 0.0);
  EXPECT_DOUBLE_EQ(weighted.l1, reference.l1);
  EXPECT_DOUBLE_EQ(weighted.noise, reference.noise);
  EXPECT_NEAR(weighted.total, reference.total + weighted.deployed, 1e-4 * weighted.total);
}

TEST(Trainer, ShortRunWritesLogsCheckpointsValidationAndWeights) {
  TempDir dir("short");
  const auto options = tiny_options(dir.path.string());
  std::vector<StepRecord> steps;
  auto hooks = quiet_hooks();
  hooks.on_step = [&](const StepRecord& r) { steps.push_back(r); };
  const auto result = Trainer(options, /*resume=*/false, {}, hooks).run();
  EXPECT_EQ(result.steps, 6);
  EXPECT_EQ(result.epochs_completed, 2);
  EXPECT_EQ(result.skipped_steps, 0);
  ASSERT_EQ(steps.size(), 6u);
  // The reference schedule: warm-up in epoch 1 (n / (iters + 1)), lr0 in epoch 2 (milestone after 2).
  EXPECT_DOUBLE_EQ(steps[0].lr, options.optimizer.lr * 1.0 / 4.0);
  EXPECT_DOUBLE_EQ(steps[2].lr, options.optimizer.lr * 3.0 / 4.0);
  EXPECT_DOUBLE_EQ(steps[3].lr, options.optimizer.lr);
  for (const auto& r : steps) {
    EXPECT_TRUE(std::isfinite(r.total) && r.total > 0) << r.step;
    EXPECT_GT(r.noise, 0.0);
    EXPECT_GT(r.images_per_s, 0.0);
  }

  const auto log = lines_of(dir / "train_log.csv");
  ASSERT_EQ(log.size(), 7u);
  EXPECT_EQ(log[0], "step,epoch,lr,l1,l2,grad,noise,deployed,total,skipped,images_per_s,elapsed_s");
  EXPECT_EQ(log[6].rfind("6,2,", 0), 0u) << log[6];
  EXPECT_EQ(lines_of(dir / "val_log.csv").size(), 3u);
  EXPECT_TRUE(fs::exists(dir / "val/epoch_001/summary.json"));
  EXPECT_TRUE(fs::exists(dir / "val/epoch_002/summary.json"));
  EXPECT_FALSE(fs::is_empty(dir / "val/epoch_002/panels"));
  std::vector<int64_t> saved;
  for (const auto& c : list_checkpoints(dir / "checkpoints")) saved.push_back(c.step);
  EXPECT_EQ(saved, (std::vector<int64_t>{2, 3, 4, 6}));  // every 2 steps and at each epoch's end
  EXPECT_TRUE(std::isfinite(result.best_val_rmse_mm));

  // The weights load where users load them: the completion pipeline.
  for (const char* name : {"model_best.safetensors", "model_last.safetensors"}) {
    pipeline::PipelineOptions p;
    p.weights = dir / name;
    pipeline::CompletionPipeline completion(p);
    EXPECT_EQ(completion.model_options().preset, "tiny") << name;
  }
}

TEST(Trainer, ResumingGivesTheSameParametersAsOneRun) {
  TempDir dir("resume");
  auto once = tiny_options(dir / "once");
  once.max_steps = 5;  // crosses an epoch end (validation) and a mid-epoch checkpoint
  Trainer(once, false, {}, quiet_hooks()).run();

  auto split = tiny_options(dir / "split");
  split.max_steps = 2;
  EXPECT_EQ(Trainer(split, false, {}, quiet_hooks()).run().steps, 2);
  split.max_steps = 5;
  const auto resumed = Trainer(split, /*resume=*/true, {}, quiet_hooks()).run();
  EXPECT_TRUE(resumed.resumed);
  EXPECT_EQ(resumed.steps, 5);

  const auto a = tensors_of(dir / "once/model_last.safetensors");
  const auto b = tensors_of(dir / "split/model_last.safetensors");
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, tensor] : a) EXPECT_TRUE(torch::equal(tensor, b.at(name))) << name;
  // The logs join up: one header, steps 1..5 once each.
  const auto log = lines_of(dir / "split/train_log.csv");
  ASSERT_EQ(log.size(), 6u);
  for (int64_t step = 1; step <= 5; ++step) EXPECT_EQ(log[step].rfind(std::to_string(step) + ",", 0), 0u);
}

TEST(Trainer, NonFiniteStepsAreSkippedAndRepeatedOnesStopTheRun) {
  TempDir dir("nonfinite");
  auto options = tiny_options(dir.path.string());
  options.max_consecutive_nonfinite = 2;
  auto hooks = quiet_hooks();
  // Step 2 alone is poisoned first: skipped, counted, no update.
  std::map<std::string, torch::Tensor> before_step_2;
  hooks.loss_override = [&](int64_t step, const torch::Tensor& total) {
    return step == 2 || step >= 4 ? total * std::numeric_limits<double>::quiet_NaN() : total;
  };
  std::vector<StepRecord> steps;
  hooks.on_step = [&](const StepRecord& r) { steps.push_back(r); };
  try {
    Trainer(options, false, {}, hooks).run();
    FAIL() << "the run went on after repeated non-finite losses";
  } catch (const TrainingError& e) {
    EXPECT_NE(std::string(e.what()).find("2 consecutive steps with a non-finite loss"), std::string::npos) << e.what();
  }
  ASSERT_EQ(steps.size(), 5u);
  EXPECT_FALSE(steps[0].skipped);
  EXPECT_TRUE(steps[1].skipped);
  EXPECT_FALSE(steps[2].skipped);
  EXPECT_TRUE(steps[3].skipped && steps[4].skipped);
  // Nothing non-finite reached the disk: every checkpoint and the best model are finite.
  for (const auto& c : list_checkpoints(dir / "checkpoints")) {
    for (const auto& [name, tensor] : tensors_of(c.path)) {
      if (tensor.is_floating_point()) EXPECT_TRUE(torch::isfinite(tensor).all().item<bool>()) << c.path << " " << name;
    }
  }
  const auto log = lines_of(dir / "train_log.csv");
  ASSERT_EQ(log.size(), 6u);
  EXPECT_NE(log[2].find(",1,"), std::string::npos) << log[2];  // the skipped column of step 2
}

TEST(Trainer, SkippedStepLeavesTheParametersUnchanged) {
  TempDir dir("skip");
  auto options = tiny_options(dir.path.string());
  options.max_steps = 2;
  options.checkpoint_every_steps = 1;
  auto hooks = quiet_hooks();
  hooks.loss_override = [](int64_t step, const torch::Tensor& total) {
    return step == 2 ? total * std::numeric_limits<double>::infinity() : total;
  };
  Trainer(options, false, {}, hooks).run();
  const auto checkpoints = list_checkpoints(dir / "checkpoints");
  ASSERT_EQ(checkpoints.size(), 2u);
  const auto after_1 = tensors_of(checkpoints[0].path), after_2 = tensors_of(checkpoints[1].path);
  // Parameters, BatchNorm's running statistics (which the skipped step's forward moved) and the
  // optimizer's state are all as the first step left them.
  int64_t buffers = 0, optimizer_state = 0;
  for (const auto& [name, tensor] : after_1) {
    if (name.rfind("model.", 0) != 0 && name.rfind("optimizer.", 0) != 0) continue;
    EXPECT_TRUE(torch::equal(tensor, after_2.at(name))) << name;
    buffers += name.find("running_") != std::string::npos;
    optimizer_state += name.rfind("optimizer.", 0) == 0;
  }
  EXPECT_GT(buffers, 0);
  EXPECT_GT(optimizer_state, 0);
}

TEST(Trainer, InitialisesByPrefixFromAWeightsFile) {
  TempDir dir("init");
  torch::manual_seed(77);
  model::EndoDdc source(model::preset("tiny"));
  model::save_model(dir / "source.safetensors", source);
  torch::manual_seed(78);
  model::EndoDdc target(model::preset("tiny"));
  const auto loaded = initialise_from_weights(*target, dir / "source.safetensors", "backbone.");
  EXPECT_GT(loaded, 0);
  torch::manual_seed(78);
  const auto untouched = model::EndoDdc(model::preset("tiny"))->named_parameters();
  const auto s = source->named_parameters(), t = target->named_parameters();
  int64_t compared = 0;
  for (const auto& p : s) {
    // Constant initialisations (norm scales, zeroed layers) are equal whatever was loaded.
    if (torch::equal(p.value(), untouched[p.key()])) continue;
    const bool in_prefix = p.key().rfind("backbone.", 0) == 0;
    EXPECT_EQ(torch::equal(p.value(), t[p.key()]), in_prefix) << p.key();
    ++compared;
  }
  EXPECT_GT(compared, 10);
  EXPECT_THROW(initialise_from_weights(*target, dir / "source.safetensors", "no_such_module."), TrainingError);
  model::EndoDdc other(model::preset("small"));
  EXPECT_THROW(initialise_from_weights(*other, dir / "source.safetensors", ""), TrainingError);
}

TEST(Trainer, EmptyDataIsAClearError) {
  TempDir dir("empty");
  auto options = tiny_options(dir.path.string());
  options.data.frames = 1;  // fewer than one batch
  try {
    Trainer(options, false, {}, quiet_hooks());
    FAIL() << "accepted a data set without a batch";
  } catch (const TrainingError& e) {
    EXPECT_NE(std::string(e.what()).find("no batch can be formed"), std::string::npos) << e.what();
  }
}

int free_port() {
  // The kernel's next ephemeral ports are unlikely to be taken within the test; Gloo fails loudly if so.
  return 20000 + static_cast<int>(::getpid() % 20000);
}

// Concatenated gradients of a module (the averaged ones, when captured after the all-reduce).
torch::Tensor flat_gradients(torch::nn::Module& model) {
  std::vector<torch::Tensor> parts;
  for (const auto& p : model.parameters()) {
    if (p.grad().defined()) parts.push_back(p.grad().detach().reshape({-1}).to(torch::kDouble));
  }
  return torch::cat(parts);
}

// The tiny preset without the diffusion and stochastic depth (so two ranks differ only where the
// test makes them), from one saved initialisation: rank threads share the global generator, so
// their own initialisations would interleave (separate processes would not).
TrainOptions deterministic_tiny_options(const fs::path& dir, const fs::path& out_dir, uint64_t seed) {
  {
    std::ofstream model(dir / "tiny_no_diffusion.yaml");
    model << "preset: tiny\nuse_diffusion: false\nbackbone: {pvt: {drop_path_rate: 0.0}}\n";
  }
  torch::manual_seed(seed);
  model::EndoDdc initial(model::load_model_options(dir / "tiny_no_diffusion.yaml"));
  model::save_model(dir / "initial.safetensors", initial);
  auto options = tiny_options(out_dir.string());
  options.model = dir / "tiny_no_diffusion.yaml";
  options.init_weights = dir / "initial.safetensors";
  return options;
}

// Rank `rank` of two over Gloo on 127.0.0.1 (the ranks are threads of this process).
DistributedContext loopback_rank(int rank, int port) {
  DistributedContext context;
  context.rank = rank;
  context.world_size = 2;
  context.local_rank = rank;
  context.master_addr = "127.0.0.1";
  context.master_port = port;
  return context;
}

// bf16 autocast (the GPU check's training measurement) on the CPU's autocast: the first step's
// loss is fp32's within bf16's precision, every step is finite, and the weights stay float32.
TEST(Trainer, Bf16AutocastTrainsNearFp32WithFloat32Weights) {
  TempDir dir("bf16");
  auto run = [&](const std::string& precision) {
    auto options = deterministic_tiny_options(dir.path, dir / precision, 9);
    options.precision = precision;
    options.max_steps = 3;
    options.data.val_frames = 0;
    options.checkpoint_every_steps = 0;
    std::vector<double> losses;
    std::vector<torch::ScalarType> weight_types;
    auto hooks = quiet_hooks();
    hooks.on_step = [&losses](const StepRecord& r) {
      EXPECT_FALSE(r.skipped) << "step " << r.step;
      losses.push_back(r.total);
    };
    hooks.on_finish = [&weight_types](torch::nn::Module& model) {
      for (const auto& p : model.parameters()) weight_types.push_back(p.scalar_type());
    };
    Trainer(options, false, {}, hooks).run();
    EXPECT_FALSE(weight_types.empty());
    for (const auto type : weight_types) EXPECT_EQ(type, torch::kFloat);
    return losses;
  };
  const auto fp32 = run("fp32");
  const auto bf16 = run("bf16");
  ASSERT_EQ(fp32.size(), 3u);
  ASSERT_EQ(bf16.size(), 3u);
  for (const double loss : bf16) EXPECT_TRUE(std::isfinite(loss));
  std::cout << "first-step loss: fp32 " << fp32[0] << ", bf16 " << bf16[0] << "\n";
  EXPECT_NEAR(bf16[0] / fp32[0], 1.0, 0.05);
  EXPECT_NE(bf16[0], fp32[0]);  // autocast did run in bf16
}

TEST(Trainer, TwoRanksStayIdenticalAndFollowOneProcessOnTheSameGlobalBatch) {
  if (!gloo_available()) GTEST_SKIP() << "this libtorch has no Gloo";
  TempDir dir("ranks");
  // Without the diffusion and stochastic depth, what differs between two ranks of batch 1 and one
  // process of batch 2 on the same global batch is BatchNorm alone: each rank normalises its own
  // sample (no SyncBatchNorm). The diffusion would add each rank's own noise draw, and drop path
  // each rank's own draws from the shared generator.
  auto base = deterministic_tiny_options(dir.path, dir / "single", 3);
  base.max_steps = 2;
  base.data.val_frames = 0;
  base.data.augment = false;
  base.checkpoint_every_steps = 0;
  torch::Tensor single_gradient;
  auto single_hooks = quiet_hooks();
  single_hooks.after_gradients = [&](int64_t step, torch::nn::Module& model) {
    if (step == 1) single_gradient = flat_gradients(model);
  };
  Trainer(base, false, {}, single_hooks).run();

  auto ranked = base;
  ranked.batch_size = 1;
  const int port = free_port();
  std::vector<std::string> errors(2);
  std::vector<torch::Tensor> rank_gradient(2);
  std::vector<std::map<std::string, torch::Tensor>> trained(2), own_statistics(2), written_statistics(2);
  std::vector<std::thread> ranks;
  for (int rank = 0; rank < 2; ++rank) {
    // Two ranks over Gloo on 127.0.0.1: threads of this process, one process group each.
    ranks.emplace_back([&, rank] {
      try {
        const auto context = loopback_rank(rank, port);
        auto options = ranked;
        options.out_dir = dir / ("rank" + std::to_string(rank));
        auto hooks = quiet_hooks();
        hooks.after_gradients = [&, rank](int64_t step, torch::nn::Module& model) {
          if (step == 1) rank_gradient[rank] = flat_gradients(model);
          // After the last forward: the BatchNorm statistics of this rank's own samples.
          if (step == 2) {
            for (const auto& b : model.named_buffers()) own_statistics[rank][b.key()] = b.value().detach().clone();
          }
        };
        hooks.on_finish = [&trained, &written_statistics, rank](torch::nn::Module& model) {
          for (const auto& p : model.named_parameters()) trained[rank][p.key()] = p.value().detach().clone();
          for (const auto& b : model.named_buffers()) written_statistics[rank][b.key()] = b.value().detach().clone();
        };
        Trainer(options, false, context, hooks).run();
      } catch (const std::exception& e) {
        errors[rank] = e.what();
      }
    });
  }
  for (auto& t : ranks) t.join();
  ASSERT_EQ(errors[0], "");
  ASSERT_EQ(errors[1], "");
  // The ranks average to the same gradient and end with bit-identical parameters; rank 0 alone writes.
  EXPECT_TRUE(torch::equal(rank_gradient[0], rank_gradient[1]));
  ASSERT_EQ(trained[0].size(), trained[1].size());
  for (const auto& [name, tensor] : trained[0]) EXPECT_TRUE(torch::equal(tensor, trained[1].at(name))) << name;
  EXPECT_TRUE(fs::exists(dir / "rank0/model_last.safetensors"));
  EXPECT_FALSE(fs::exists(dir / "rank1/model_last.safetensors"));
  // Each rank's BatchNorm statistics follow its own sample; what the final checkpoint and
  // model_last hold, on both ranks, is their mean (integer counters stay as they are).
  int64_t differed = 0;
  ASSERT_EQ(own_statistics[0].size(), written_statistics[0].size());
  for (const auto& [name, written] : written_statistics[0]) {
    const auto& own0 = own_statistics[0].at(name);
    const auto& own1 = own_statistics[1].at(name);
    EXPECT_TRUE(torch::equal(written, written_statistics[1].at(name))) << name;
    if (!written.is_floating_point()) {
      EXPECT_TRUE(torch::equal(written, own0)) << name;
      continue;
    }
    differed += !torch::equal(own0, own1);
    EXPECT_TRUE(torch::equal(written, (own0 + own1) / 2.0)) << name;
  }
  EXPECT_GT(differed, 10);
  const auto saved = tensors_of(dir / "rank0/model_last.safetensors");
  for (const auto& [name, written] : written_statistics[0]) {
    if (saved.count(name)) EXPECT_TRUE(torch::equal(saved.at(name), written)) << name;
  }
  // Against one process on the same two samples: the averaged gradient points the same way and has
  // about the same size (per-rank BatchNorm statistics are the only difference).
  ASSERT_EQ(single_gradient.sizes(), rank_gradient[0].sizes());
  const double cosine = (single_gradient * rank_gradient[0]).sum().item<double>() /
                        (single_gradient.norm().item<double>() * rank_gradient[0].norm().item<double>());
  const double norm_ratio = rank_gradient[0].norm().item<double>() / single_gradient.norm().item<double>();
  std::cout << "two ranks vs one process, first-step gradient: cosine " << cosine << ", norm ratio " << norm_ratio
            << "\n";
  // Measured on this setup: cosine 0.983, norm ratio 1.005 (deterministic: one initialisation, fixed data).
  EXPECT_GT(cosine, 0.95);
  EXPECT_NEAR(norm_ratio, 1.0, 0.1);
}


// The runs of the non-finite-step tests: 4 steps of one image per rank, no validation; rank 1's
// input poisoned (NaN, so BatchNorm's running statistics see it) at kPoisonedSteps, or, for the
// reference, every rank's loss made NaN at those steps.
const std::set<int64_t> kPoisonedSteps{2, 3};

TrainOptions nonfinite_run_options(const fs::path& dir, const fs::path& out_dir) {
  auto options = deterministic_tiny_options(dir, out_dir, 4);
  options.max_steps = 4;
  options.batch_size = 1;
  options.data.val_frames = 0;
  options.data.augment = false;
  options.checkpoint_every_steps = 0;
  return options;
}

struct RankResult {
  std::vector<int64_t> skipped;
  std::map<std::string, torch::Tensor> state;  ///< parameters and buffers at the end
  std::string error;
};

TrainerHooks nonfinite_run_hooks(bool poison, int rank, RankResult& result) {
  auto hooks = quiet_hooks();
  if (poison && rank == 1) {
    hooks.input_override = [](int64_t step, const torch::Tensor& rgb) {
      return kPoisonedSteps.count(step) ? rgb * std::numeric_limits<float>::quiet_NaN() : rgb;
    };
  } else if (!poison) {
    hooks.loss_override = [](int64_t step, const torch::Tensor& total) {
      return kPoisonedSteps.count(step) ? total * std::numeric_limits<double>::quiet_NaN() : total;
    };
  }
  hooks.on_step = [&result](const StepRecord& r) {
    if (r.skipped) result.skipped.push_back(r.step);
  };
  hooks.on_finish = [&result](torch::nn::Module& model) {
    for (const auto& p : model.named_parameters()) result.state[p.key()] = p.value().detach().clone();
    for (const auto& b : model.named_buffers()) result.state[b.key()] = b.value().detach().clone();
  };
  return hooks;
}

// Both ranks skipped exactly kPoisonedSteps and end bit for bit where the reference ends, finite.
void expect_same_skips_and_state(const std::vector<RankResult>& poisoned, const std::vector<RankResult>& reference) {
  const std::vector<int64_t> expected(kPoisonedSteps.begin(), kPoisonedSteps.end());
  for (size_t rank = 0; rank < poisoned.size(); ++rank) {
    ASSERT_EQ(poisoned[rank].error, "") << "rank " << rank;
    ASSERT_EQ(reference[rank].error, "") << "rank " << rank;
    EXPECT_EQ(poisoned[rank].skipped, expected) << "rank " << rank;
    EXPECT_EQ(reference[rank].skipped, expected) << "rank " << rank;
    ASSERT_EQ(poisoned[rank].state.size(), reference[rank].state.size());
    int64_t running = 0;
    for (const auto& [name, tensor] : reference[rank].state) {
      const auto& got = poisoned[rank].state.at(name);
      EXPECT_TRUE(torch::equal(got, tensor)) << "rank " << rank << ": " << name;
      if (got.is_floating_point()) EXPECT_TRUE(torch::isfinite(got).all().item<bool>()) << name;
      running += name.find("running_mean") != std::string::npos;
    }
    EXPECT_GT(running, 0);
  }
}

// One rank's activations turn non-finite at chosen steps: both ranks skip exactly those steps,
// nobody waits in a collective the other skipped (a hang would end in the Communicator's timeout,
// an error here), and the final parameters and buffers are bit for bit those of a run in which
// both ranks skip the same steps by their loss. The ranks are threads here;
// test/train/torchrun_training_ranks.sh runs the same under torchrun, as processes.
TEST(Trainer, ARankWithNonFiniteActivationsMakesEveryRankSkipTheSameSteps) {
  if (!gloo_available()) GTEST_SKIP() << "this libtorch has no Gloo";
  TempDir dir("poisoned");
  const auto base = nonfinite_run_options(dir.path, dir / "unused");
  auto run = [&](bool poison, int port, const std::string& name) {
    std::vector<RankResult> results(2);
    std::vector<std::thread> ranks;
    for (int rank = 0; rank < 2; ++rank) {
      ranks.emplace_back([&, rank] {
        try {
          auto options = base;
          options.out_dir = dir / (name + std::to_string(rank));
          Trainer(options, false, loopback_rank(rank, port), nonfinite_run_hooks(poison, rank, results[rank])).run();
        } catch (const std::exception& e) {
          results[rank].error = e.what();
        }
      });
    }
    for (auto& t : ranks) t.join();
    return results;
  };
  const int port = free_port();
  const auto poisoned = run(true, port, "poisoned");
  const auto reference = run(false, port + 1, "reference");
  expect_same_skips_and_state(poisoned, reference);
}

// Resuming with a checkpoint folder per rank (local disks): only rank 0 wrote checkpoints, so
// rank 1 would start at step 0 while rank 0 goes on from step 2. Both ranks stop before the first
// step with the reason instead; with rank 0's checkpoints copied to rank 1 they resume together.
TEST(Trainer, RanksThatWouldResumeFromDifferentStepsStopWithTheReason) {
  if (!gloo_available()) GTEST_SKIP() << "this libtorch has no Gloo";
  TempDir dir("resume_ranks");
  auto base = nonfinite_run_options(dir.path, dir / "unused");
  base.max_steps = 2;
  base.checkpoint_every_steps = 1;
  auto run = [&](bool resume, int port) {
    std::vector<std::string> errors(2);
    std::vector<int64_t> first_step(2, -1);
    std::vector<std::thread> ranks;
    for (int rank = 0; rank < 2; ++rank) {
      ranks.emplace_back([&, rank] {
        try {
          auto options = base;
          options.out_dir = dir / ("rank" + std::to_string(rank));
          auto hooks = quiet_hooks();
          hooks.on_step = [&first_step, rank](const StepRecord& r) {
            if (first_step[rank] < 0) first_step[rank] = r.step;
          };
          Trainer(options, resume, loopback_rank(rank, port), hooks).run();
        } catch (const TrainingError& e) {
          errors[rank] = e.what();
        }
      });
    }
    for (auto& t : ranks) t.join();
    return std::make_pair(errors, first_step);
  };
  const int port = free_port();
  const auto first = run(false, port);
  ASSERT_EQ(first.first[0], "");
  ASSERT_EQ(first.first[1], "");
  ASSERT_FALSE(list_checkpoints(dir / "rank0/checkpoints").empty());
  EXPECT_FALSE(fs::exists(dir / "rank1/checkpoints"));  // rank 0 alone writes

  base.max_steps = 3;
  const auto apart = run(true, port + 1);
  EXPECT_NE(apart.first[1].find("rank 1 would go on from step 0 but rank 0 from step 2"), std::string::npos)
      << apart.first[1];
  EXPECT_NE(apart.first[0].find("1 rank(s) would go on from another step than rank 0's 2"), std::string::npos)
      << apart.first[0];
  EXPECT_NE(apart.first[0].find("copy rank 0's"), std::string::npos) << apart.first[0];
  EXPECT_EQ(apart.second[0], -1);  // no step was taken
  EXPECT_EQ(apart.second[1], -1);

  fs::create_directories(dir / "rank1");
  fs::copy(dir / "rank0/checkpoints", dir / "rank1/checkpoints", fs::copy_options::recursive);
  const auto together = run(true, port + 2);
  EXPECT_EQ(together.first[0], "");
  EXPECT_EQ(together.first[1], "");
  EXPECT_EQ(together.second[0], 3);
  EXPECT_EQ(together.second[1], 3);
}

// A rank of a torchrun launch (test/train/torchrun_training_ranks.sh): ENDODDC_TRAINER_CHILD is
// "poison" or "reference"; the rank writes its skipped steps and final state under
// ENDODDC_TRAINER_CHILD_OUT/rank<R>/.
TEST(TrainerChild, RunsARankOfATorchrunLaunch) {
  const auto mode = test::env_or_empty("ENDODDC_TRAINER_CHILD");
  if (mode.empty()) GTEST_SKIP() << "child mode of test/train/torchrun_training_ranks.sh only";
  ASSERT_TRUE(mode == "poison" || mode == "reference" || mode == "draws") << mode;
  const auto context = DistributedContext::from_environment();
  ASSERT_TRUE(context.enabled());
  const fs::path work = fs::path(test::env_or_empty("ENDODDC_TRAINER_CHILD_OUT")) / ("rank" + std::to_string(context.rank));
  fs::create_directories(work);
  RankResult result;
  auto hooks = nonfinite_run_hooks(mode == "poison", context.rank, result);
  std::ofstream draws(work / "draws.txt");
  if (mode == "draws") {
    // What libtorch's generator gives this rank at each step (before the forward).
    hooks.loss_override = nullptr;
    hooks.input_override = [&draws](int64_t step, const torch::Tensor& rgb) {
      draws << step << " " << torch::rand({1}, torch::kDouble).item<double>() << "\n";
      return rgb;
    };
  }
  Trainer(nonfinite_run_options(work, work / "train"), false, context, hooks).run();
  io::write_safetensors((work / "final.safetensors").string(), {result.state.begin(), result.state.end()});
  std::ofstream skipped(work / "skipped.txt");
  for (const auto step : result.skipped) skipped << step << "\n";
}

// The draws launch: at every step each rank drew something else, and every step differs.
TEST(TrainerChild, EveryRankDrawsItsOwnRandomness) {
  const fs::path root = test::env_or_empty("ENDODDC_TRAINER_COMPARE");
  if (root.empty()) GTEST_SKIP() << "comparison step of test/train/torchrun_training_ranks.sh only";
  std::vector<std::map<int64_t, double>> draws(2);
  for (int rank = 0; rank < 2; ++rank) {
    std::ifstream in(root / "draws" / ("rank" + std::to_string(rank)) / "draws.txt");
    int64_t step = 0;
    double value = 0.0;
    while (in >> step >> value) draws[rank][step] = value;
  }
  ASSERT_EQ(draws[0].size(), 4u);
  ASSERT_EQ(draws[1].size(), 4u);
  std::set<double> seen;
  for (const auto& [step, value] : draws[0]) {
    EXPECT_NE(value, draws[1].at(step)) << "both ranks drew the same at step " << step;
    seen.insert(value);
    seen.insert(draws[1].at(step));
  }
  EXPECT_EQ(seen.size(), 8u);
}

// The comparison of the two launches (ENDODDC_TRAINER_COMPARE: the folder with poison/ and reference/).
TEST(TrainerChild, ThePoisonedLaunchEndsWhereTheReferenceEnds) {
  const fs::path root = test::env_or_empty("ENDODDC_TRAINER_COMPARE");
  if (root.empty()) GTEST_SKIP() << "comparison step of test/train/torchrun_training_ranks.sh only";
  auto load = [&](const std::string& mode) {
    std::vector<RankResult> results(2);
    for (int rank = 0; rank < 2; ++rank) {
      const auto work = root / mode / ("rank" + std::to_string(rank));
      results[rank].state = tensors_of((work / "final.safetensors").string());
      std::ifstream skipped(work / "skipped.txt");
      for (int64_t step = 0; skipped >> step;) results[rank].skipped.push_back(step);
    }
    return results;
  };
  expect_same_skips_and_state(load("poison"), load("reference"));
}

}  // namespace
}  // namespace endoddc::train
