// Data-parallel training over libtorch's own c10d process groups (DESIGN.md §7).
//
// Launched by the standard `torchrun --no_python` (Debian: `/usr/bin/torchrun` from python3-torch),
// which sets RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR and MASTER_PORT; without them the trainer is
// one process. The ranks meet at a c10d::TCPStore at MASTER_ADDR:MASTER_PORT and join a Gloo
// process group through it, following torchrun's store contract as torch's env:// does: where
// torchrun's agent already serves that store (TORCHELASTIC_USE_AGENT_STORE=True: a static
// multi-node rendezvous) every rank is its client, under the prefix /worker/attempt_<restart>;
// otherwise (--standalone, c10d rendezvous, a hand launch) rank 0 serves it. Gloo needs a libtorch built with USE_C10D_GLOO (Debian's is) and gloo's
// headers (Debian: libgloo-dev) at build time; without them this still builds and a multi-rank
// Communicator throws DistributedError saying so.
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

/// A Gloo process group of all ranks (or a no-op group of one process). Collectives block until
/// every rank has called them, in the same order with the same tensor sizes.
/// Tensors passed to the collectives must be dense, contiguous CPU tensors (Gloo on the CPU).
class Communicator {
 public:
  /// A world of one: every collective returns at once and leaves the tensors unchanged.
  Communicator();
  /// Joins the group of `context` (a no-op group when !context.enabled()): rank 0 serves the
  /// TCPStore, all ranks connect within `timeout`, which also bounds every later collective.
  /// Throws DistributedError (no Gloo in this build, connection failure, timeout).
  explicit Communicator(const DistributedContext& context,
                        std::chrono::milliseconds timeout = std::chrono::minutes(10));
  ~Communicator();
  Communicator(const Communicator&) = delete;
  Communicator& operator=(const Communicator&) = delete;

  int rank() const { return rank_; }
  int world_size() const { return world_size_; }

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
};

/// The default bucket size of the gradient all-reduce (as torch's DDP).
inline constexpr int64_t kDefaultBucketBytes = 25 * 1024 * 1024;

/// Averages gradients over all ranks after backward(), the way torch's DDP does: consecutive
/// gradients of one dtype are flattened into buckets of about `bucket_bytes`, each bucket is
/// all-reduced once (sum), divided by the world size and copied back.
///
/// A parameter without a gradient on some ranks counts as a zero gradient there; a parameter
/// without a gradient on every rank keeps none (so AdamW skips it, as in a single process).
/// Gradients on an accelerator are reduced through host buffers (Gloo reduces host memory).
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

/// The sample order of one epoch for one rank, as torch's DistributedSampler (shuffle, no
/// drop_last): a permutation of 0..num_samples-1 drawn from (seed, epoch), padded by wrapping to a
/// multiple of world_size, and every world_size-th entry from `rank`. The same on every rank and
/// every run, so a resumed run continues the same order (TrainingProgress::step_in_epoch).
/// Throws std::invalid_argument for num_samples < 1, world_size < 1 or rank outside [0, world_size).
std::vector<int64_t> epoch_sample_order(int64_t num_samples, uint64_t seed, int64_t epoch, int rank = 0,
                                        int world_size = 1);

}  // namespace endoddc::train
