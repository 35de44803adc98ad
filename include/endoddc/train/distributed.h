// Data-parallel training over libtorch's own c10d process groups (DESIGN.md §7): Gloo on the CPU,
// NCCL between GPUs where libtorch has it.
//
// Launched by the standard `torchrun --no_python` (Debian: `/usr/bin/torchrun` from python3-torch),
// which sets RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR and MASTER_PORT; without them the trainer is
// one process. The ranks meet at a c10d::TCPStore at MASTER_ADDR:MASTER_PORT and join a process
// group through it, following torchrun's store contract as torch's env:// does: where torchrun's
// agent already serves that store (TORCHELASTIC_USE_AGENT_STORE=True: a static multi-node
// rendezvous) every rank is its client, under the prefix /worker/attempt_<restart>; otherwise
// (--standalone, c10d rendezvous, a hand launch) rank 0 serves it. Gloo needs a libtorch built
// with USE_C10D_GLOO (Debian's is) and gloo's headers (Debian: libgloo-dev) at build time; NCCL
// a CUDA libtorch with USE_C10D_NCCL and nccl.h. Without them this still builds, and a multi-rank
// Communicator of the missing backend throws DistributedError saying so.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "endoddc/io/config_error.h"

namespace endoddc::train {

/// Thrown when the process group cannot be created (no Gloo in this build, the store or a peer
/// unreachable, a timeout) or a collective fails; what() says which rank and what.
class DistributedError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Whether this build can create Gloo process groups (libtorch with c10d Gloo + gloo's headers).
bool gloo_available();

/// Whether this build can create NCCL process groups: a CUDA libtorch with c10d NCCL
/// (USE_C10D_NCCL) and NCCL's header (PyPI: the nvidia-nccl wheel beside torch). A world of NCCL
/// ranks still needs one GPU per rank at run time.
bool nccl_available();

/// How the ranks exchange tensors: Gloo over host memory (any machine), or NCCL between GPUs
/// (DESIGN.md §7; tensors stay on the device).
enum class CommunicatorBackend { kGloo, kNccl };

/// The place of this process in a torchrun launch.
struct DistributedContext {
  int rank = 0;
  int world_size = 1;
  int local_rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  /// TORCHELASTIC_USE_AGENT_STORE=True: torchrun's agent serves the store at MASTER_ADDR:MASTER_PORT.
  bool agent_store = false;
  /// TORCHELASTIC_RESTART_COUNT: the attempt of this launch (its keys' prefix in the agent's store).
  int restart_count = 0;

  /// More than one process.
  bool enabled() const { return world_size > 1; }

  /// From the process environment (see from_variables).
  static DistributedContext from_environment();
  /// From RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT in `variables`: none of them = one
  /// process (the defaults). Throws io::ConfigError naming the variables when only some are set or
  /// a value is bad (non-integer, WORLD_SIZE < 1, RANK or LOCAL_RANK outside [0, WORLD_SIZE),
  /// MASTER_PORT outside 1..65535, empty MASTER_ADDR). TORCHELASTIC_USE_AGENT_STORE ("True" or
  /// "False", as torchrun writes it) and TORCHELASTIC_RESTART_COUNT are optional.
  static DistributedContext from_variables(const std::map<std::string, std::string>& variables);
};

/// A process group of all ranks, Gloo or NCCL (or a no-op group of one process). Collectives block
/// until every rank has called them, in the same order with the same tensor sizes.
/// Tensors passed to the collectives must be dense and contiguous; one that is not on device()
/// (Gloo: the CPU; NCCL: this rank's GPU) travels there and back for the collective.
class Communicator {
 public:
  /// A world of one: every collective returns at once and leaves the tensors unchanged.
  Communicator();
  /// Joins the group of `context` (a no-op group when !context.enabled()) through torchrun's
  /// store, all ranks connecting within `timeout`, which also bounds every later collective.
  /// kNccl puts this rank on cuda:LOCAL_RANK. Throws DistributedError (the backend missing from
  /// this build, no such GPU, connection failure, timeout). With Gloo a collective that fails
  /// (a peer gone, the timeout) throws DistributedError too; NCCL's collectives run on the GPU's
  /// stream, and a failed one ends the process through NCCL's watchdog after `timeout`.
  explicit Communicator(const DistributedContext& context,
                        std::chrono::milliseconds timeout = std::chrono::minutes(10),
                        CommunicatorBackend backend = CommunicatorBackend::kGloo);
  ~Communicator();
  Communicator(const Communicator&) = delete;
  Communicator& operator=(const Communicator&) = delete;

  int rank() const { return rank_; }
  int world_size() const { return world_size_; }
  /// Where the collectives' tensors live without a copy: the CPU for Gloo, the GPU for NCCL.
  torch::Device device() const { return device_; }

  /// In place: every tensor becomes the element-wise sum over all ranks (identical on every rank).
  void all_reduce_sum(std::vector<torch::Tensor>& tensors);
  /// In place: every tensor becomes the root's.
  void broadcast(std::vector<torch::Tensor>& tensors, int root = 0);
  /// Returns when every rank has reached it.
  void barrier();

 private:
  struct Group;
  std::unique_ptr<Group> group_;
  int rank_ = 0;
  int world_size_ = 1;
  torch::Device device_{torch::kCPU};
};

/// The default bucket size of the gradient all-reduce (as torch's DDP).
inline constexpr int64_t kDefaultBucketBytes = 25 * 1024 * 1024;

/// Averages gradients over all ranks after backward(), the way torch's DDP does: consecutive
/// gradients of one dtype are flattened into buckets of about `bucket_bytes`, each bucket is
/// all-reduced once (sum), divided by the world size and copied back.
///
/// A parameter without a gradient on some ranks counts as a zero gradient there; a parameter
/// without a gradient on every rank keeps none (so AdamW skips it, as in a single process).
/// Buckets are built on the communicator's device: with Gloo, gradients on a GPU travel through
/// host buffers; with NCCL they stay on the GPU.
class GradientAllReducer {
 public:
  /// `parameters`: the same list, in the same order, on every rank (e.g. model->parameters()).
  GradientAllReducer(Communicator& communicator, std::vector<torch::Tensor> parameters,
                     int64_t bucket_bytes = kDefaultBucketBytes);

  /// Averages the current gradients in place (no-op in a world of one).
  void all_reduce();

  /// The buckets of the last all_reduce, as parameter indices (for tests and logs).
  const std::vector<std::vector<size_t>>& buckets() const { return buckets_; }

 private:
  Communicator& communicator_;
  std::vector<torch::Tensor> parameters_;
  int64_t bucket_bytes_;
  std::vector<std::vector<size_t>> buckets_;
};

/// Makes every rank's parameters and buffers equal to rank `root`'s (call once before training so
/// all ranks start from the same initialisation), in buckets like GradientAllReducer. The module
/// must have the same tensors (names, shapes, dtypes) on every rank.
void broadcast_parameters(Communicator& communicator, torch::nn::Module& module, int root = 0,
                          int64_t bucket_bytes = kDefaultBucketBytes);

/// Makes every rank's floating-point buffers (BatchNorm's running statistics) their mean over all
/// ranks, in buckets like GradientAllReducer. Without SyncBatchNorm each rank's statistics follow
/// its own samples; the trainer averages them before every validation and checkpoint, so what is
/// evaluated and written is the same on every rank and stands for all ranks' data (the mean of
/// the ranks' variances leaves out the spread of their means). Integer buffers
/// (num_batches_tracked, equal on every rank) are left alone.
void average_buffers(Communicator& communicator, torch::nn::Module& module,
                     int64_t bucket_bytes = kDefaultBucketBytes);

/// The sample order of one epoch for one rank, as torch's DistributedSampler (shuffle, no
/// drop_last): a permutation of 0..num_samples-1 drawn from (seed, epoch), padded by wrapping to a
/// multiple of world_size, and every world_size-th entry from `rank`. The same on every rank and
/// every run, so a resumed run continues the same order (TrainingProgress::step_in_epoch).
/// Throws std::invalid_argument for num_samples < 1, world_size < 1 or rank outside [0, world_size).
std::vector<int64_t> epoch_sample_order(int64_t num_samples, uint64_t seed, int64_t epoch, int rank = 0,
                                        int world_size = 1);

}  // namespace endoddc::train
