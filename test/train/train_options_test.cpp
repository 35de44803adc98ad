// TrainOptions: one schema for the YAML config and the checkpoint JSON; unknown keys and bad values
// are errors that name the key.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "endoddc/model/model_options_io.h"
#include "endoddc/train/train_options.h"
#include "support/shared_paths.h"

namespace endoddc::train {
namespace {

// Every key with a value other than its default, so a key the reader or writer skipped shows.
constexpr const char* kEveryKey = R"(
data:
  format: h5
  dir: /data/c3vd_h5
  split: split.json
  points: 250
  sensor_range: true
  sensors:
    min_points: 40
    max_points: 20000
    reference_height: 240
    reference_width: 300
    uniform_weight: 0.5
    grid_weight: 0.1
    spots_weight: 0.3
    stereo_weight: 0.1
    noise_probability: 0.25
    max_noise_sigma_mm: 0.3
    max_noise_relative: 0.02
    max_outlier_fraction: 0.05
  frames: 17
  val_frames: 3
  frames_per_scene: 4
  seed: 7
  workers: 2
  rgb_dropout: 0.25
  relight: 0.75
  depth_warp: 0.4
model: tiny
init_weights: /weights/imagenet.safetensors
init_prefix: backbone.
optimizer:
  lr: 0.001
  weight_decay: 0.02
  betas: [0.8, 0.99]
  eps: 1.0e-7
schedule:
  warmup_epochs: 2
  milestones: [3, 5]
  gamma: 0.25
epochs: 6
batch_size: 2
max_steps: 40
loss:
  l1: 2
  l2: 3
  grad: 4
  noise: 5
  deployed: 0.5
  max_depth_mm: 250
  gamma: 0.8
  deployed_relative: true
  deployed_floor_mm: 0.25
checkpoint_every_steps: 10
keep_checkpoints: 4
max_consecutive_nonfinite: 9
seed: 11
device: cuda:1
precision: bf16
threads: 1
collective_timeout_s: 90
out_dir: runs/test
)";

void expect_every_key(const TrainOptions& o) {
  EXPECT_EQ(o.data.format, DataFormat::kH5);
  EXPECT_EQ(o.data.dir, "/data/c3vd_h5");
  EXPECT_EQ(o.data.split, "split.json");
  EXPECT_EQ(o.data.points, 250);
  EXPECT_TRUE(o.data.sensor_range);
  EXPECT_EQ(o.data.sensors.min_points, 40);
  EXPECT_EQ(o.data.sensors.max_points, 20000);
  EXPECT_EQ(o.data.sensors.reference_height, 240);
  EXPECT_EQ(o.data.sensors.reference_width, 300);
  EXPECT_EQ(o.data.sensors.uniform_weight, 0.5);
  EXPECT_EQ(o.data.sensors.grid_weight, 0.1);
  EXPECT_EQ(o.data.sensors.spots_weight, 0.3);
  EXPECT_EQ(o.data.sensors.stereo_weight, 0.1);
  EXPECT_EQ(o.data.sensors.noise_probability, 0.25);
  EXPECT_EQ(o.data.sensors.max_noise_sigma_mm, 0.3);
  EXPECT_EQ(o.data.sensors.max_noise_relative, 0.02);
  EXPECT_EQ(o.data.sensors.max_outlier_fraction, 0.05);
  EXPECT_EQ(o.data.frames, 17);
  EXPECT_EQ(o.data.val_frames, 3);
  EXPECT_EQ(o.data.frames_per_scene, 4);
  EXPECT_EQ(o.data.rgb_dropout, 0.25);
  EXPECT_EQ(o.data.relight, 0.75);
  EXPECT_EQ(o.data.depth_warp, 0.4);
  EXPECT_EQ(o.data.seed, 7u);
  EXPECT_EQ(o.data.workers, 2);
  EXPECT_EQ(o.model, "tiny");
  EXPECT_EQ(o.init_weights, "/weights/imagenet.safetensors");
  EXPECT_EQ(o.init_prefix, "backbone.");
  EXPECT_EQ(o.optimizer.lr, 0.001);
  EXPECT_EQ(o.optimizer.weight_decay, 0.02);
  EXPECT_EQ(o.optimizer.betas[0], 0.8);
  EXPECT_EQ(o.optimizer.betas[1], 0.99);
  EXPECT_EQ(o.optimizer.eps, 1e-7);
  EXPECT_EQ(o.schedule.warmup_epochs, 2);
  EXPECT_EQ(o.schedule.milestones, (std::vector<int64_t>{3, 5}));
  EXPECT_EQ(o.schedule.gamma, 0.25);
  EXPECT_EQ(o.epochs, 6);
  EXPECT_EQ(o.batch_size, 2);
  EXPECT_EQ(o.max_steps, 40);
  EXPECT_EQ(o.loss.weights.l1, 2.0);
  EXPECT_EQ(o.loss.weights.l2, 3.0);
  EXPECT_EQ(o.loss.weights.grad, 4.0);
  EXPECT_EQ(o.loss.weights.noise, 5.0);
  EXPECT_EQ(o.loss.weights.deployed, 0.5);
  EXPECT_EQ(o.loss.max_depth_mm, 250.0);
  EXPECT_EQ(o.loss.gamma, 0.8);
  EXPECT_TRUE(o.loss.deployed_relative);
  EXPECT_EQ(o.loss.deployed_floor_mm, 0.25);
  EXPECT_EQ(o.checkpoint_every_steps, 10);
  EXPECT_EQ(o.keep_checkpoints, 4);
  EXPECT_EQ(o.max_consecutive_nonfinite, 9);
  EXPECT_EQ(o.seed, 11u);
  EXPECT_EQ(o.device, "cuda:1");
  EXPECT_EQ(o.precision, "bf16");
  EXPECT_EQ(o.threads, 1);
  EXPECT_EQ(o.collective_timeout_s, 90.0);
  EXPECT_EQ(o.out_dir, "runs/test");
}

std::string error_of(const std::string& document) {
  try {
    train_options_from_string(document, "test.yaml");
  } catch (const io::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(TrainOptions, DefaultsAreTheReferenceTrainingScript) {
  const TrainOptions o;
  EXPECT_EQ(o.optimizer.lr, 5e-4);
  EXPECT_EQ(o.optimizer.weight_decay, 0.01);
  EXPECT_EQ(o.optimizer.betas[0], 0.9);
  EXPECT_EQ(o.optimizer.betas[1], 0.999);
  EXPECT_EQ(o.optimizer.eps, 1e-8);
  EXPECT_EQ(o.schedule.warmup_epochs, 1);
  EXPECT_EQ(o.schedule.milestones, (std::vector<int64_t>{18, 24, 28, 32, 36}));
  EXPECT_EQ(o.schedule.gamma, 0.5);
  EXPECT_EQ(o.epochs, 36);
  EXPECT_EQ(o.loss.weights.l1, 1.0);
  EXPECT_EQ(o.loss.weights.l2, 1.0);
  EXPECT_EQ(o.loss.weights.grad, 10.0);
  EXPECT_EQ(o.loss.weights.noise, 10.0);
  EXPECT_EQ(o.loss.weights.deployed, 0.0);  // the reference has no loss on the published depth
  EXPECT_FALSE(o.loss.deployed_relative);
  EXPECT_EQ(o.loss.max_depth_mm, 100.0);
  EXPECT_EQ(o.loss.gamma, 0.9);
  EXPECT_EQ(o.data.points, 500);
  EXPECT_NO_THROW(o.validate());
  // An empty document is the defaults.
  EXPECT_EQ(train_options_to_json(train_options_from_string("", "empty")), train_options_to_json(o));
}

TEST(TrainOptions, EveryKeyRoundTripsYamlStructJsonStruct) {
  const TrainOptions from_yaml = train_options_from_string(kEveryKey, "every_key.yaml");
  expect_every_key(from_yaml);
  const std::string json = train_options_to_json(from_yaml);
  const TrainOptions from_json = train_options_from_string(json, "every_key.json");
  expect_every_key(from_json);
  EXPECT_EQ(train_options_to_json(from_json), json);
}

TEST(TrainOptions, UnknownKeysAreErrorsNamingTheKey) {
  EXPECT_NE(error_of("epochz: 3").find("'epochz' is not a known option"), std::string::npos) << error_of("epochz: 3");
  const auto nested = error_of("optimizer:\n  learning_rate: 0.1\n");
  EXPECT_NE(nested.find("test.yaml"), std::string::npos) << nested;
  EXPECT_NE(nested.find("'optimizer.learning_rate' is not a known option"), std::string::npos) << nested;
  EXPECT_NE(error_of("loss: {l3: 1}").find("'loss.l3'"), std::string::npos);
  EXPECT_NE(error_of("loss: {deployed: -1}").find("loss.deployed"), std::string::npos) << error_of("loss: {deployed: -1}");
  EXPECT_NE(error_of("loss: {deployed_floor_mm: 0}").find("loss.deployed_floor_mm"), std::string::npos)
      << error_of("loss: {deployed_floor_mm: 0}");
}

TEST(TrainOptions, WrongTypesAndBadEnumsNameTheKey) {
  EXPECT_NE(error_of("epochs: many").find("'epochs' has the wrong type"), std::string::npos);
  EXPECT_NE(error_of("data: {format: png}").find("'data.format' has an invalid value"), std::string::npos);
  EXPECT_NE(error_of("optimizer: {betas: [0.9]}").find("'optimizer.betas' must have 2 entries"), std::string::npos);
}

TEST(TrainOptions, InvalidValuesNameTheKey) {
  const std::pair<const char*, const char*> cases[] = {
      {"optimizer: {lr: -1}", "'optimizer.lr'"},
      {"optimizer: {lr: .nan}", "'optimizer.lr'"},
      {"optimizer: {weight_decay: -0.1}", "'optimizer.weight_decay'"},
      {"optimizer: {betas: [0.9, 1.0]}", "'optimizer.betas'"},
      {"optimizer: {eps: -1}", "'optimizer.eps'"},
      {"schedule: {milestones: [5, 3]}", "'schedule.milestones'"},
      {"schedule: {milestones: [0]}", "'schedule.milestones'"},
      {"schedule: {gamma: 0}", "'schedule.gamma'"},
      {"schedule: {warmup_epochs: -1}", "'schedule.warmup_epochs'"},
      {"epochs: 0", "'epochs'"},
      {"batch_size: 0", "'batch_size'"},
      {"max_steps: -1", "'max_steps'"},
      {"loss: {grad: -1}", "'loss.grad'"},
      {"loss: {max_depth_mm: 0}", "'loss.max_depth_mm'"},
      {"loss: {gamma: 1.5}", "'loss.gamma'"},
      {"data: {points: 0}", "'data.points'"},
      {"data: {sensors: {min_points: 100, max_points: 50}}", "'data.sensors'"},
      {"data: {sensors: {noise_probability: 2}}", "'data.sensors'"},
      {"data: {frames: 0}", "'data.frames'"},
      {"data: {frames_per_scene: 0}", "'data.frames_per_scene'"},
      {"data: {rgb_dropout: 1.5}", "'data.rgb_dropout'"},
      {"data: {rgb_dropout: -0.1}", "'data.rgb_dropout'"},
      {"data: {rgb_dropout: .nan}", "'data.rgb_dropout'"},
      {"data: {relight: 1.01}", "'data.relight'"},
      {"data: {relight: -1}", "'data.relight'"},
      {"data: {depth_warp: 1.5}", "'data.depth_warp'"},
      {"data: {depth_warp: .nan}", "'data.depth_warp'"},
      {"data: {workers: -1}", "'data.workers'"},
      {"data: {format: c3vd}", "'data.dir'"},
      {"data: {format: h5, dir: /d}", "'data.split'"},
      {"model: ''", "'model'"},
      {"init_prefix: backbone.", "'init_prefix'"},
      {"checkpoint_every_steps: -1", "'checkpoint_every_steps'"},
      {"keep_checkpoints: 0", "'keep_checkpoints'"},
      {"max_consecutive_nonfinite: 0", "'max_consecutive_nonfinite'"},
      {"device: gpu", "'device'"},
      {"device: 'cuda:'", "'device'"},
      {"precision: fp16", "'precision'"},
      {"threads: 0", "'threads'"},
      {"collective_timeout_s: 0", "'collective_timeout_s'"},
      {"collective_timeout_s: .inf", "'collective_timeout_s'"},
      {"out_dir: ''", "'out_dir'"},
  };
  for (const auto& [document, key] : cases) {
    const auto message = error_of(document);
    EXPECT_NE(message.find("test.yaml: train option "), std::string::npos) << document << " -> " << message;
    EXPECT_NE(message.find(key), std::string::npos) << document << " -> " << message;
  }
}

TrainOptions repository_config(const std::string& name) {
  return load_train_options(test::source_dir() + "/config/train/" + name + ".yaml");
}

TEST(TrainOptions, ShippedExampleConfigParses) {
  const auto options = repository_config("synthetic");
  EXPECT_EQ(options.data.format, DataFormat::kSynthetic);
  EXPECT_NO_THROW(options.validate());
}

TEST(TrainOptions, TheShippedModelsSensorStageDrawsSensorsOverTheDocumentedRange) {
  const auto options = repository_config("shipped_sensors");
  EXPECT_TRUE(options.data.sensor_range);
  EXPECT_EQ(options.data.sensors.min_points, 30);
  EXPECT_EQ(options.data.sensors.max_points, 60000);
  EXPECT_GT(options.data.sensors.stereo_weight, 0.0);
  EXPECT_GT(options.data.sensors.grid_weight, 0.0);
  EXPECT_GT(options.data.sensors.spots_weight, 0.0);
  EXPECT_GT(options.data.sensors.noise_probability, 0.0);
}

// What a run trains with, without what tells two runs of it apart (seeds, start and output).
std::string recipe_of(TrainOptions options) {
  options.seed = 0;
  options.data.seed = 0;
  options.out_dir.clear();
  options.init_weights.clear();
  return train_options_to_json(options);
}

// A weight average (endoddc_convert --average) is only a model where its runs start from the same
// weights with the same recipe: two configs that differ in their seeds and outputs alone.
void expect_two_seeds_of_one_recipe(const TrainOptions& first, const TrainOptions& second,
                                    const std::string& start_weights) {
  SCOPED_TRACE(first.out_dir + " and " + second.out_dir);
  for (const auto* run : {&first, &second}) {
    EXPECT_GT(run->data.rgb_dropout, 0.0);
    EXPECT_GT(run->data.relight, 0.0);
    EXPECT_GT(run->loss.weights.deployed, 0.0);
    EXPECT_LT(run->data.frames_per_scene, 25);
    EXPECT_TRUE(run->data.sensor_range);
    EXPECT_EQ(run->init_weights, start_weights);
  }
  EXPECT_NE(first.seed, second.seed);
  EXPECT_NE(first.data.seed, second.data.seed);
  EXPECT_NE(first.out_dir, second.out_dir);
  EXPECT_EQ(recipe_of(second), recipe_of(first));
}

TEST(TrainOptions, EveryConfigOfTheRepositoryParses) {
  int64_t configs = 0;
  for (const auto& entry : std::filesystem::directory_iterator(test::source_dir() + "/config/train")) {
    if (entry.path().extension() != ".yaml") continue;
    ++configs;
    EXPECT_NO_THROW(load_train_options(entry.path().string()).validate()) << entry.path();
  }
  EXPECT_GE(configs, 20);
}

// The shipped model's stages from the eighth on (README "Training"): stages 8 and 10 are the mean of
// two runs, the stage after each starts from that mean, and the last stage's run has a second seed
// beside it (a tuning row); one recipe throughout, each run on scenes of its own.
TEST(TrainOptions, TheShippedStagesAverageTwoSeedsOfOneRecipeAndGoOnFromTheMean) {
  // Where README "Training" writes the two means (endoddc_convert --average, steps 8 and 10).
  const std::string stage8_mean = "runs/shipped_continued_mean/model.safetensors";
  const std::string stage10_mean = "runs/stage9_mean/model.safetensors";
  const auto stage8_start = repository_config("shipped_continued");
  const auto stage8_a = repository_config("shipped_continued_seed51");
  const auto stage8_b = repository_config("shipped_continued_seed52");
  expect_two_seeds_of_one_recipe(stage8_a, stage8_b, stage8_start.out_dir + "/model_last.safetensors");
  const auto stage9 = repository_config("shipped_continued_mean_seed53");
  EXPECT_EQ(stage9.init_weights, stage8_mean);
  const auto stage10_a = repository_config("stage9_seed55");
  const auto stage10_b = repository_config("stage9_seed56");
  expect_two_seeds_of_one_recipe(stage10_a, stage10_b, stage9.out_dir + "/model_last.safetensors");
  const auto stage11_a = repository_config("stage9_mean_seed57");
  const auto stage11_b = repository_config("stage9_mean_seed58");
  expect_two_seeds_of_one_recipe(stage11_a, stage11_b, stage10_mean);
  // The same recipe at every stage, each run on scenes no other run trained on, and no run writing
  // over a mean that a later stage starts from.
  const TrainOptions* stages[] = {&stage8_start, &stage8_a, &stage8_b, &stage9,
                                  &stage10_a,    &stage10_b, &stage11_a, &stage11_b};
  std::vector<uint64_t> scene_seeds;
  for (const auto* stage : stages) {
    SCOPED_TRACE(stage->out_dir);
    EXPECT_EQ(recipe_of(*stage), recipe_of(stage8_a));
    for (const auto seed : scene_seeds) EXPECT_NE(stage->data.seed, seed);
    scene_seeds.push_back(stage->data.seed);
    EXPECT_NE(stage->out_dir + "/model.safetensors", stage8_mean);
    EXPECT_NE(stage->out_dir + "/model.safetensors", stage10_mean);
  }
}

// `run` is `recipe` with one field of its data changed and nothing else (seeds and outputs aside).
template <typename Field>
void expect_recipe_but(const TrainOptions& run, const TrainOptions& recipe, Field TrainDataOptions::*field) {
  SCOPED_TRACE(run.out_dir);
  EXPECT_NE(run.data.*field, recipe.data.*field);
  auto restored = run;
  restored.data.*field = recipe.data.*field;
  EXPECT_EQ(recipe_of(restored), recipe_of(recipe));
}

// The rows from stage 11's weights (README "Sensors and densities", rows 11 to 13): two seeds of
// its recipe, two with one frame per scene (whose mean with stage 11 is stage 12, the weights
// stage 13 starts from: README "Training") and two with reshaped surfaces, each pair with nothing
// else changed, so each row measures what it names, and every run on scenes of its own.
TEST(TrainOptions, TheRowsFromStage11KeepItsRecipeOrChangeOneThing) {
  const auto stage11 = repository_config("stage9_mean_seed57");
  const auto stage11_weights = stage11.out_dir + "/model_last.safetensors";
  const auto again_a = repository_config("stage11_seed61");
  const auto again_b = repository_config("stage11_seed62");
  expect_two_seeds_of_one_recipe(again_a, again_b, stage11_weights);
  EXPECT_EQ(recipe_of(again_a), recipe_of(stage11));
  const auto one_frame_a = repository_config("stage11_one_frame_seed59");
  const auto one_frame_b = repository_config("stage11_one_frame_seed60");
  expect_two_seeds_of_one_recipe(one_frame_a, one_frame_b, stage11_weights);
  expect_recipe_but(one_frame_a, stage11, &TrainDataOptions::frames_per_scene);
  EXPECT_EQ(one_frame_a.data.frames_per_scene, 1);
  const auto warp_a = repository_config("stage11_depth_warp_seed63");
  const auto warp_b = repository_config("stage11_depth_warp_seed64");
  expect_two_seeds_of_one_recipe(warp_a, warp_b, stage11_weights);
  expect_recipe_but(warp_a, stage11, &TrainDataOptions::depth_warp);
  EXPECT_GT(warp_a.data.depth_warp, 0.0);
  const TrainOptions* rows[] = {&again_a, &again_b, &one_frame_a, &one_frame_b, &warp_a, &warp_b};
  for (const auto* run : rows) {
    SCOPED_TRACE(run->out_dir);
    EXPECT_NE(run->data.seed, stage11.data.seed);
    for (const auto* other : rows)
      if (other != run) EXPECT_NE(run->data.seed, other->data.seed) << other->out_dir;
  }
}

// The rows from stage 12's weights with the linear pre-fill (README "Sensors and densities", rows
// 14): two seeds of stage 12's one-frame-per-scene recipe whose network differs from stage 12's in
// its pre-fill alone, each on scenes no stage-12 run trained on.
TEST(TrainOptions, TheLinearPrefillRowsChangeStage12sPrefillAndNothingElse) {
  const auto one_frame = repository_config("stage11_one_frame_seed59");
  const auto linear_a = repository_config("stage12_linear_seed65");
  const auto linear_b = repository_config("stage12_linear_seed66");
  expect_two_seeds_of_one_recipe(linear_a, linear_b, "runs/stage12_mean/model.safetensors");
  auto restored = linear_a;
  restored.model = one_frame.model;
  EXPECT_EQ(recipe_of(restored), recipe_of(one_frame));
  const auto source = test::source_dir() + "/";
  auto linear_network = model::load_model_options(source + linear_a.model);
  const auto stage12_network = model::load_model_options(source + one_frame.model);
  EXPECT_EQ(linear_network.prefill, model::PrefillSource::kLinear);
  EXPECT_EQ(stage12_network.prefill, model::PrefillSource::kNearest);
  linear_network.prefill = stage12_network.prefill;
  EXPECT_EQ(model::model_options_to_json(linear_network), model::model_options_to_json(stage12_network));
  for (const auto* name : {"stage9_mean_seed57", "stage11_one_frame_seed59", "stage11_one_frame_seed60"}) {
    const auto earlier = repository_config(name);
    EXPECT_NE(linear_a.data.seed, earlier.data.seed) << name;
    EXPECT_NE(linear_b.data.seed, earlier.data.seed) << name;
  }
}

TEST(TrainOptions, UnreadableFileIsAConfigError) {
  EXPECT_THROW(load_train_options("/nonexistent/train.yaml"), io::ConfigError);
}

}  // namespace
}  // namespace endoddc::train
