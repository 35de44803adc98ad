#include "endoddc/train/trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <vector>

#include "endoddc/data/data_error.h"
#include "endoddc/data/depth_sample.h"
#include "endoddc/data/h5_list_dataset.h"
#include "endoddc/data/image_folder_dataset.h"
#include "endoddc/data/random.h"
#include "endoddc/synthetic/synthetic_colon_dataset.h"
#include "endoddc/data/transforms.h"
#include "endoddc/diffusion/seeded_noise.h"
#include "endoddc/eval/evaluator.h"
#include "endoddc/io/safetensors.h"
#include "endoddc/model/endoddc.h"
#include "endoddc/model/model_options_io.h"
#include "endoddc/model/model_weights.h"
#include "endoddc/pipeline/completion_pipeline.h"
#include "endoddc/pipeline/device.h"
#include "endoddc/pipeline/precision.h"
#include "endoddc/train/checkpoint.h"
#include "endoddc/train/deployed_depth.h"
#include "endoddc/train/depth_losses.h"
#include "endoddc/train/lr_schedule.h"

namespace endoddc::train {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Streams of data::mix_seed / derive_seed, so no two uses of the run seed draw the same numbers.
constexpr uint64_t kValidationScenes = 0x76616c;  // validation scenes and samples differ from training
constexpr uint64_t kStepNoise = 0x6e6f6973;       // per-step diffusion seeds
constexpr uint64_t kStepRandom = 0x72616e64;      // per-step, per-rank seeds of libtorch's generator
constexpr uint64_t kDataOrder = 0x6f726472;       // epoch sample orders

// A dataset of DepthSample behind one interface, whatever its format.
struct SampleSource {
  std::function<data::DepthSample(size_t)> get;
  std::function<void(uint64_t)> set_epoch;
  size_t size = 0;
};

template <typename Dataset>
SampleSource wrap(Dataset dataset) {
  auto shared = std::make_shared<Dataset>(std::move(dataset));
  SampleSource source;
  source.size = *shared->size();
  source.get = [shared](size_t i) { return shared->get(i); };
  source.set_epoch = [shared](uint64_t epoch) { shared->set_epoch(epoch); };
  return source;
}

// A split folder of endoddc_synth (dir/train, dir/val) or the folder itself.
std::string split_folder(const std::string& dir, const std::string& split) {
  const fs::path candidate = fs::path(dir) / split;
  return fs::is_directory(candidate) ? candidate.string() : dir;
}

data::SampleProcessing processing_for(const TrainDataOptions& d, bool training) {
  data::SampleProcessing p;
  if (training && d.augment) {
    data::TrainAugmentationOptions a;
    a.short_side = std::min(d.height, d.width);
    a.crop_height = d.height;
    a.crop_width = d.width;
    p.transform = std::make_shared<data::TrainAugmentation>(a);
  } else if (d.format != DataFormat::kSynthetic) {
    // Recorded frames come at the camera's size: the network trains and validates at height x width.
    data::EvalPreprocessOptions e;
    e.short_side = std::min(d.height, d.width);
    e.crop_height = d.height;
    e.crop_width = d.width;
    p.transform = std::make_shared<data::EvalPreprocess>(e);
  }
  data::SparseSamplerOptions sparse;
  sparse.uniform_count = d.points;
  p.sparse = sparse;
  if (training && d.sensor_range) p.sensor_range = d.sensors;
  if (training) {
    p.rgb_dropout = d.rgb_dropout;
    p.relight = d.relight;
    p.depth_warp = d.depth_warp;
  }
  p.seed = training ? d.seed : data::mix_seed(d.seed, kValidationScenes);
  return p;
}

// The training (or validation) samples; validation may be empty (size 0).
SampleSource make_source(const TrainDataOptions& d, bool training) {
  auto processing = processing_for(d, training);
  switch (d.format) {
    case DataFormat::kSynthetic: {
      if (!training && d.val_frames == 0) return {};
      synthetic::SyntheticColonDatasetOptions o;
      o.render.height = d.height;
      o.render.width = d.width;
      o.frames = training ? d.frames : d.val_frames;
      o.frames_per_sequence = std::min(o.frames, d.frames_per_scene);
      o.seed = training ? d.seed : data::mix_seed(d.seed, kValidationScenes);
      if (d.randomize) o.randomization = synthetic::training_randomization();
      return wrap(synthetic::SyntheticColonDataset(o, processing));
    }
    case DataFormat::kC3vd: {
      const auto folder = split_folder(d.dir, training ? "train" : "val");
      if (!training && folder == d.dir) return {};  // no val/ split: no validation
      return wrap(data::ImageFolderDataset(folder, data::FolderFormat::c3vd(), processing));
    }
    case DataFormat::kH5: {
      const fs::path split = fs::path(d.split).is_absolute() ? fs::path(d.split) : fs::path(d.dir) / d.split;
      try {
        return wrap(data::H5ListDataset(split.string(), training ? "train" : "val", d.dir, processing));
      } catch (const data::DataError&) {
        if (training) throw;
        return {};  // a split file without "val": no validation
      }
    }
  }
  return {};
}

// One host synchronisation for all gradients, not one per parameter.
bool all_finite(const std::vector<torch::Tensor>& parameters) {
  std::vector<torch::Tensor> checks;
  for (const auto& p : parameters) {
    if (p.grad().defined()) checks.push_back(torch::isfinite(p.grad()).all());
  }
  return checks.empty() || torch::stack(checks).all().item<bool>();
}

std::string format_duration(double seconds) {
  const auto s = static_cast<int64_t>(std::max(0.0, seconds));
  std::ostringstream out;
  out << s / 3600 << ":" << std::setw(2) << std::setfill('0') << (s / 60) % 60 << ":" << std::setw(2) << s % 60;
  return out.str();
}

}  // namespace

int64_t initialise_from_weights(torch::nn::Module& model, const std::string& path, const std::string& prefix) {
  const auto file = io::read_safetensors(path);
  std::vector<std::string> missing, mismatched;
  int64_t loaded = 0;
  torch::NoGradGuard no_grad;
  for (const auto& [name, tensor] : io::ordered_state_dict(model)) {
    if (name.rfind(prefix, 0) != 0) continue;
    if (!file.contains(name)) {
      missing.push_back(name);
      continue;
    }
    const auto& source = file.at(name);
    if (source.sizes() != tensor.sizes()) {
      mismatched.push_back(name);
      continue;
    }
    auto target = tensor;  // shares the module's storage
    target.copy_(source);
    ++loaded;
  }
  if (!missing.empty() || !mismatched.empty() || loaded == 0) {
    std::ostringstream what;
    what << path << ": cannot initialise '" << (prefix.empty() ? std::string("<all>") : prefix) << "': " << loaded
         << " tensors loaded, " << missing.size() << " missing" << (missing.empty() ? "" : " (first " + missing[0] + ")")
         << ", " << mismatched.size() << " mis-shaped" << (mismatched.empty() ? "" : " (first " + mismatched[0] + ")");
    throw TrainingError(what.str());
  }
  return loaded;
}

struct Trainer::Impl {
  TrainOptions options;
  TrainerHooks hooks;
  DistributedContext context;
  std::unique_ptr<Communicator> communicator;
  torch::Device device{torch::kCPU};
  pipeline::Precision precision = pipeline::Precision::kFp32;
  model::EndoDdc model{nullptr};
  std::shared_ptr<torch::optim::AdamW> optimizer;
  std::vector<torch::Tensor> parameters;
  std::unique_ptr<GradientAllReducer> reducer;
  SampleSource train_data, val_data;
  TrainingState state;
  bool resumed = false;
  std::string checkpoint_dir;
  std::ofstream log;

  bool rank0() const { return context.rank == 0; }
  void prepare(bool resume);
  void check_ranks_resumed_alike();
  int64_t ranks_where(bool condition);
  data::DepthBatch load_batch(const std::vector<int64_t>& order, int64_t first) const;
  StepRecord step(const data::DepthBatch& batch, int64_t epoch, int64_t iteration, int64_t iters_per_epoch);
  double validate(int64_t epoch);
  std::string save_checkpoint_now();
  int64_t checkpointed_step = -1;  // the same on every rank (collective decisions depend on it)
};

// Every rank must go on from where rank 0 goes on: only rank 0 writes checkpoints, so with a
// local disk per node another rank finds none (or an older one) and would start elsewhere, with
// its own progress and optimizer state. Rank 0's position is the reference; any other stops the
// run on every rank, with the reason, before the first step.
// How many ranks see `condition` (a collective: every rank calls it at the same point).
int64_t Trainer::Impl::ranks_where(bool condition) {
  std::vector<torch::Tensor> count{torch::tensor({condition ? 1.0 : 0.0}, torch::kDouble)};
  communicator->all_reduce_sum(count);
  return static_cast<int64_t>(count[0].item<double>());
}

void Trainer::Impl::check_ranks_resumed_alike() {
  if (context.world_size < 2) return;
  const auto& p = state.progress;
  const auto own = torch::tensor({static_cast<double>(p.step), static_cast<double>(p.epoch),
                                  static_cast<double>(p.step_in_epoch)}, torch::kDouble);
  std::vector<torch::Tensor> reference{own.clone()};
  communicator->broadcast(reference, 0);
  const bool differs = !torch::equal(own, reference[0]);
  const int64_t differing = ranks_where(differs);
  if (differing == 0) return;
  const auto reference_step = static_cast<int64_t>(reference[0][0].item<double>());
  throw TrainingError(
      (differs ? "rank " + std::to_string(context.rank) + " would go on from step " + std::to_string(p.step) +
                     " but rank 0 from step " + std::to_string(reference_step)
               : std::to_string(differing) + " rank(s) would go on from another step than rank 0's " +
                     std::to_string(reference_step)) +
      ": every rank must resume from rank 0's checkpoints (only rank 0 writes them). Give the ranks one "
      "shared out_dir (a network file system), or copy rank 0's " + checkpoint_dir + " to every node, then --resume");
}

void Trainer::Impl::prepare(bool resume) {
  options.validate();
  if (options.threads > 0) torch::set_num_threads(static_cast<int>(options.threads));
  // "cuda" means this rank's own GPU: LOCAL_RANK's (torchrun starts one process per GPU of a node).
  device = pipeline::parse_device(context.enabled() && options.device == "cuda"
                                      ? "cuda:" + std::to_string(context.local_rank)
                                      : options.device);
  // Ranks each on their own GPU (cuda:LOCAL_RANK) exchange gradients with NCCL, device to device;
  // Gloo through host memory otherwise: on the CPU, where this libtorch has no NCCL, and for ranks
  // that share a GPU (an explicit cuda:N), which NCCL does not allow. (A rank whose GPU is missing
  // gets the Communicator's error.)
  const bool own_gpu = device.is_cuda() && device.index() == context.local_rank;
  const auto backend = own_gpu && nccl_available() ? CommunicatorBackend::kNccl : CommunicatorBackend::kGloo;
  if (context.enabled() && device.is_cuda() && backend == CommunicatorBackend::kGloo && rank0()) {
    std::cerr << "endoddc_train: " << (nccl_available() ? "ranks not each on their own GPU" : "this build has no NCCL")
              << ": gradients travel through the host over Gloo\n";
  }
  precision = pipeline::parse_precision(options.precision);
  pipeline::check_precision_supported(precision, device);
  communicator = std::make_unique<Communicator>(
      context, std::chrono::milliseconds(static_cast<int64_t>(options.collective_timeout_s * 1000.0)), backend);
  checkpoint_dir = (fs::path(options.out_dir) / "checkpoints").string();

  // The same seed on every rank gives the same initialisation; the broadcast below makes sure.
  torch::manual_seed(options.seed);
  model = model::EndoDdc(model::resolve_model_options(options.model));
  if (!options.init_weights.empty()) {
    const auto n = initialise_from_weights(*model, options.init_weights, options.init_prefix);
    if (rank0()) std::cerr << "endoddc_train: initialised " << n << " tensors from " << options.init_weights << "\n";
  }
  model->to(device);
  model->train();
  parameters = model->parameters();
  optimizer = std::make_shared<torch::optim::AdamW>(
      parameters, torch::optim::AdamWOptions(options.optimizer.lr)
                      .betas({options.optimizer.betas[0], options.optimizer.betas[1]})
                      .eps(options.optimizer.eps)
                      .weight_decay(options.optimizer.weight_decay));

  train_data = make_source(options.data, /*training=*/true);
  val_data = make_source(options.data, /*training=*/false);
  const auto per_rank = static_cast<int64_t>(train_data.size) / context.world_size;
  if (per_rank < options.batch_size) {
    throw TrainingError("the training set has " + std::to_string(train_data.size) + " samples: fewer than " +
                        std::to_string(options.batch_size) + " per rank, so no batch can be formed");
  }

  state.model = model.ptr();
  state.optimizer = optimizer;
  state.train_options_json = train_options_to_json(options);
  state.progress.data_seed = data::mix_seed(options.seed, kDataOrder);
  if (resume) {
    const auto found = load_latest_checkpoint(checkpoint_dir, state, /*remove_temporaries=*/rank0());
    if (found) {
      resumed = true;
      checkpointed_step = state.progress.step;
      restore_cpu_rng_state(state.cpu_rng_state);
      for (const auto& skipped : found->skipped) std::cerr << "endoddc_train: skipped checkpoint " << skipped << "\n";
      if (rank0()) {
        std::cerr << "endoddc_train: resuming from " << found->path << " (step " << state.progress.step << ", epoch "
                  << state.progress.epoch << ")\n";
      }
    } else if (rank0()) {
      std::cerr << "endoddc_train: --resume: no checkpoint in " << checkpoint_dir << ", starting afresh\n";
    }
  }
  broadcast_parameters(*communicator, *model);
  check_ranks_resumed_alike();
  reducer = std::make_unique<GradientAllReducer>(*communicator, parameters);

  if (rank0()) {
    fs::create_directories(options.out_dir);
    const auto log_path = fs::path(options.out_dir) / "train_log.csv";
    const bool fresh = !resumed || !fs::exists(log_path);
    log.open(log_path, fresh ? std::ios::trunc : std::ios::app);
    if (!log) throw TrainingError("cannot write " + log_path.string());
    if (fresh) log << "step,epoch,lr,l1,l2,grad,noise,deployed,total,skipped,images_per_s,elapsed_s\n";
  }
}

data::DepthBatch Trainer::Impl::load_batch(const std::vector<int64_t>& order, int64_t first) const {
  std::vector<data::DepthSample> samples(static_cast<size_t>(options.batch_size));
  auto load = [&](int64_t i) { samples[i] = train_data.get(static_cast<size_t>(order[first + i])); };
  if (options.data.workers <= 1) {
    for (int64_t i = 0; i < options.batch_size; ++i) load(i);
  } else {
    // Samples are functions of (seed, epoch, index) only, so loading them in parallel changes nothing.
    std::vector<std::future<void>> pending;
    for (int64_t i = 0; i < options.batch_size; ++i) pending.push_back(std::async(std::launch::async, load, i));
    for (auto& f : pending) f.get();
  }
  return data::collate(samples);
}

StepRecord Trainer::Impl::step(const data::DepthBatch& batch, int64_t epoch, int64_t iteration, int64_t iters_per_epoch) {
  StepRecord record;
  record.step = state.progress.step + 1;
  // Every rank draws its own randomness (drop path and whatever else uses libtorch's generator),
  // a function of the run seed, the step and the rank alone: ranks differ as data-parallel ranks
  // should, and a resumed run draws what the unbroken one drew. The initial weights come from the
  // run seed before any step, the same on every rank.
  const uint64_t stream = static_cast<uint64_t>(record.step) * context.world_size + context.rank;
  torch::manual_seed(diffusion::derive_seed(options.seed ^ kStepRandom, stream));
  record.epoch = epoch;
  record.lr = learning_rate(options, epoch, iteration, iters_per_epoch);
  for (auto& group : optimizer->param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(record.lr);

  auto rgb = data::imagenet_normalize(batch.rgb).to(device);
  if (hooks.input_override) rgb = hooks.input_override(record.step, rgb);
  const auto sparse = batch.sparse_depth_mm.to(device);
  const auto gt = batch.gt_depth_mm.to(device);
  model::ForwardOptions forward;
  forward.seed = diffusion::derive_seed(options.seed ^ kStepNoise, stream);
  // The forward moves BatchNorm's running statistics; a skipped step must leave them as they were
  // (a non-finite activation would reach them, and from there checkpoints and model files).
  std::vector<torch::Tensor> buffers_before;
  for (const auto& b : model->buffers()) buffers_before.push_back(b.clone());
  // Mixed precision covers the network alone: the losses compare in float32 (bf16 outputs promote).
  const auto out = [&] {
    const pipeline::AutocastScope autocast(precision, device);
    return model->forward_train(rgb, sparse, forward);
  }();
  const auto& loss = options.loss;
  const bool log_depth = model->options().depth_format == model::DepthFormat::kExp;
  auto in_gt_dtype = [&gt](std::vector<torch::Tensor> tensors) {
    for (auto& t : tensors) t = t.to(gt.scalar_type());
    return tensors;
  };
  const auto depth_mm = in_gt_dtype(out.depth_mm);
  const auto terms = combine_losses(
      seq_l1_loss(depth_mm, gt, loss.max_depth_mm, loss.gamma), seq_l2_loss(depth_mm, gt, loss.max_depth_mm, loss.gamma),
      seq_grad_l1_loss(in_gt_dtype(out.depth_grad), gt, loss.max_depth_mm, loss.gamma, log_depth,
                       model::kGruDownsampleRate),
      out.noise_predicted.defined()
          ? noise_loss(out.noise_predicted.to(gt.scalar_type()), out.noise_target.to(gt.scalar_type()))
          : torch::Tensor(),
      loss.weights, options.batch_size,
      // The depth the pipeline would publish from the last prediction (train/deployed_depth.h),
      // computed only when it is weighted: it triangulates every sample's points.
      loss.weights.deployed > 0.0 ? deployed_depth_loss(depth_mm.back(), sparse, gt, loss.max_depth_mm,
                                                        loss.deployed_relative ? loss.deployed_floor_mm : 0.0)
                                  : torch::Tensor());
  auto total = hooks.loss_override ? hooks.loss_override(record.step, terms.total) : terms.total;

  optimizer->zero_grad();
  // One decision per step, taken by all ranks together and before any collective that depends on
  // it: a rank with a non-finite loss must not skip the gradient reduce the others are in. First
  // the losses (before backward), then the reduced gradients; every rank runs the same
  // collectives in the same order.
  record.skipped = ranks_where(!std::isfinite(total.item<double>())) > 0;
  if (!record.skipped) {
    total.backward();
    reducer->all_reduce();
    if (hooks.after_gradients) hooks.after_gradients(record.step, *model);
    record.skipped = ranks_where(!all_finite(parameters)) > 0;
  }
  if (record.skipped) {
    optimizer->zero_grad();
    torch::NoGradGuard no_grad;
    const auto buffers = model->buffers();
    for (size_t i = 0; i < buffers.size(); ++i) buffers[i].copy_(buffers_before[i]);
    ++state.progress.consecutive_nonfinite;
  } else {
    optimizer->step();
    state.progress.consecutive_nonfinite = 0;
  }
  auto value = [](const torch::Tensor& t) { return t.defined() ? t.item<double>() : 0.0; };
  record.l1 = value(terms.l1);
  record.l2 = value(terms.l2);
  record.grad = value(terms.grad);
  record.noise = value(terms.noise);
  record.deployed = value(terms.deployed);
  record.total = value(total);
  ++state.progress.step;
  ++state.progress.step_in_epoch;
  return record;
}

double Trainer::Impl::validate(int64_t epoch) {
  if (val_data.size == 0) return std::numeric_limits<double>::quiet_NaN();
  pipeline::PipelineOptions p;
  p.network_height = options.data.height;
  p.network_width = options.data.width;
  p.max_depth_mm = options.loss.max_depth_mm * 1.5;
  pipeline::CompletionPipeline completion(model, p);  // puts the model in eval mode per frame, then back
  eval::EvaluatorOptions e;
  e.points = options.data.points;
  e.seed = data::mix_seed(options.seed, kValidationScenes);
  e.baselines = {"nearest"};
  std::ostringstream folder;
  folder << "epoch_" << std::setw(3) << std::setfill('0') << epoch;
  e.out_dir = (fs::path(options.out_dir) / "val" / folder.str()).string();
  e.panel_frames = 4;
  eval::DatasetFrameSource source(val_data.get, val_data.size, "validation");
  const auto summary = eval::Evaluator(completion, e).run(source);
  const double rmse = summary.model_summary.metrics.rmse;
  const auto log_path = fs::path(options.out_dir) / "val_log.csv";
  const bool fresh = !fs::exists(log_path);
  std::ofstream val_log(log_path, std::ios::app);
  if (fresh) val_log << "epoch,step,rmse_mm,mae_mm,rel,delta1,nearest_rmse_mm,nearest_mae_mm\n";
  const auto& m = summary.model_summary.metrics;
  const auto& n = summary.baselines.at(0).metrics;
  val_log << epoch << "," << state.progress.step << "," << m.rmse << "," << m.mae << "," << m.rel << ","
          << m.delta_1_25 << "," << n.rmse << "," << n.mae << "\n";
  return rmse;
}

std::string Trainer::Impl::save_checkpoint_now() {
  std::string path;
  average_buffers(*communicator, *model);  // what is written holds every rank's statistics
  if (rank0()) {
    state.cpu_rng_state = capture_cpu_rng_state();
    path = save_checkpoint(checkpoint_dir, state, options.keep_checkpoints);
  }
  checkpointed_step = state.progress.step;
  communicator->barrier();
  return path;
}

Trainer::Trainer(TrainOptions options, bool resume, DistributedContext context, TrainerHooks hooks)
    : impl_(std::make_unique<Impl>()) {
  impl_->options = std::move(options);
  impl_->hooks = std::move(hooks);
  impl_->context = context;
  impl_->prepare(resume);
}

Trainer::~Trainer() = default;

TrainResult Trainer::run() {
  auto& s = *impl_;
  auto& progress = s.state.progress;
  const auto started = Clock::now();
  const int64_t per_rank = static_cast<int64_t>(s.train_data.size) / s.context.world_size;
  const int64_t iters_per_epoch = per_rank / s.options.batch_size;  // the last partial batch is dropped
  const int64_t total_steps = s.options.max_steps > 0 ? std::min(s.options.max_steps, s.options.epochs * iters_per_epoch)
                                                      : s.options.epochs * iters_per_epoch;
  TrainResult result;
  result.resumed = s.resumed;
  const int64_t first_step = progress.step;
  auto out_of_steps = [&] { return s.options.max_steps > 0 && progress.step >= s.options.max_steps; };

  while (progress.epoch <= s.options.epochs && !out_of_steps()) {
    const int64_t epoch = progress.epoch;
    s.train_data.set_epoch(static_cast<uint64_t>(epoch));
    const auto order = epoch_sample_order(static_cast<int64_t>(s.train_data.size), progress.data_seed, epoch,
                                          s.context.rank, s.context.world_size);
    // One batch is loaded ahead while the current one trains (workers > 0).
    std::future<data::DepthBatch> next;
    auto start_loading = [&](int64_t iteration) {
      const int64_t first = iteration * s.options.batch_size;
      if (s.options.data.workers > 0) {
        next = std::async(std::launch::async, [&s, &order, first] { return s.load_batch(order, first); });
      } else {
        next = std::async(std::launch::deferred, [&s, &order, first] { return s.load_batch(order, first); });
      }
    };
    if (progress.step_in_epoch < iters_per_epoch) start_loading(progress.step_in_epoch);
    while (progress.step_in_epoch < iters_per_epoch && !out_of_steps()) {
      const auto step_started = Clock::now();
      const auto batch = next.get();
      if (progress.step_in_epoch + 1 < iters_per_epoch) start_loading(progress.step_in_epoch + 1);
      auto record = s.step(batch, epoch, progress.step_in_epoch + 1, iters_per_epoch);
      const double step_s = std::chrono::duration<double>(Clock::now() - step_started).count();
      record.images_per_s = static_cast<double>(s.options.batch_size * s.context.world_size) / step_s;
      record.elapsed_s = std::chrono::duration<double>(Clock::now() - started).count();
      if (record.skipped) ++result.skipped_steps;
      if (s.rank0()) {
        s.log << record.step << "," << record.epoch << "," << record.lr << "," << record.l1 << "," << record.l2 << ","
              << record.grad << "," << record.noise << "," << record.deployed << "," << record.total << ","
              << (record.skipped ? 1 : 0) << "," << record.images_per_s << "," << record.elapsed_s << "\n";
        s.log.flush();
        if (s.hooks.progress_bar) {
          const double done = static_cast<double>(progress.step - first_step);
          const double eta = done > 0 ? record.elapsed_s / done * static_cast<double>(total_steps - progress.step) : 0.0;
          std::cerr << "\r[epoch " << epoch << "/" << s.options.epochs << "] step " << progress.step << "/"
                    << total_steps << "  loss " << std::fixed << std::setprecision(4) << record.total << "  "
                    << std::setprecision(2) << record.images_per_s << " img/s  ETA " << format_duration(eta)
                    << (record.skipped ? "  (skipped: non-finite)" : "") << "   " << std::flush;
        }
      }
      if (s.hooks.on_step) s.hooks.on_step(record);
      if (progress.consecutive_nonfinite >= s.options.max_consecutive_nonfinite) {
        throw TrainingError(std::to_string(progress.consecutive_nonfinite) +
                            " consecutive steps with a non-finite loss or gradient (at step " +
                            std::to_string(progress.step) + "); stopping without writing them. The last checkpoint "
                            "in " + s.checkpoint_dir + " holds finite weights; lower optimizer.lr or check the data.");
      }
      if (s.options.checkpoint_every_steps > 0 && progress.step % s.options.checkpoint_every_steps == 0) {
        result.last_checkpoint = s.save_checkpoint_now();
      }
    }
    if (progress.step_in_epoch < iters_per_epoch) break;  // max_steps inside the epoch
    if (s.rank0() && s.hooks.progress_bar) std::cerr << "\n";
    // The epoch is complete: validate, keep the best, and start the next epoch's position. The
    // model validated is the one the checkpoint below holds: BatchNorm statistics of all ranks.
    average_buffers(*s.communicator, *s.model);
    if (s.rank0()) {
      const double rmse = s.validate(epoch);
      if (std::isfinite(rmse)) {
        std::cerr << "endoddc_train: epoch " << epoch << " validation RMSE " << rmse << " mm\n";
        if (rmse < progress.best_val_rmse) {
          progress.best_val_rmse = rmse;
          progress.best_epoch = epoch;
          model::save_model((fs::path(s.options.out_dir) / "model_best.safetensors").string(), s.model);
        }
      }
    }
    progress.epoch = epoch + 1;
    progress.step_in_epoch = 0;
    ++result.epochs_completed;
    result.last_checkpoint = s.save_checkpoint_now();
  }
  if (s.rank0() && s.hooks.progress_bar) std::cerr << "\n";
  if (s.checkpointed_step != progress.step) result.last_checkpoint = s.save_checkpoint_now();
  if (s.rank0()) model::save_model((fs::path(s.options.out_dir) / "model_last.safetensors").string(), s.model);
  result.steps = progress.step;
  result.best_val_rmse_mm = progress.best_val_rmse;
  if (s.hooks.on_finish) s.hooks.on_finish(*s.model);
  return result;
}

}  // namespace endoddc::train
