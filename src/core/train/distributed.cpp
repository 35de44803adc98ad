#include "endoddc/train/distributed.h"

#include <cstdlib>
#include <numeric>
#include <unordered_map>

#include "endoddc/diffusion/seeded_noise.h"
#include "endoddc/io/state_dict.h"

#include <torch/version.h>

// libtorch defines USE_C10D_GLOO when it is built with Gloo (Debian's is, through the torch_cpu
// target's compile definitions); ProcessGroupGloo.hpp then still needs gloo's own headers.
#if defined(USE_C10D_GLOO) && __has_include(<torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>) && \
    __has_include(<gloo/context.h>)
#define ENDODDC_HAS_GLOO 1
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#else
#define ENDODDC_HAS_GLOO 0
#endif
// A CUDA libtorch defines USE_C10D_NCCL (the torch_cuda target); ProcessGroupNCCL.hpp includes
// nccl.h (PyPI: the nvidia-nccl wheel, whose include folder CMakeLists.txt adds). The API used
// here is libtorch 2's.
#if defined(ENDODDC_WITH_CUDA) && defined(USE_C10D_NCCL) && TORCH_VERSION_MAJOR >= 2 && \
    __has_include(<torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp>) && __has_include(<nccl.h>)
#define ENDODDC_HAS_NCCL 1
#include <c10/cuda/CUDAFunctions.h>
#include <torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp>
#else
#define ENDODDC_HAS_NCCL 0
#endif
#if ENDODDC_HAS_GLOO || ENDODDC_HAS_NCCL
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#endif

namespace endoddc::train {

namespace {

constexpr const char* kVariableNames[] = {"RANK", "WORLD_SIZE", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT"};
// Set by torchrun's agent, absent in a hand launch.
constexpr const char* kAgentVariableNames[] = {"TORCHELASTIC_USE_AGENT_STORE", "TORCHELASTIC_RESTART_COUNT"};

int parse_int(const std::map<std::string, std::string>& variables, const char* name) {
  const std::string& text = variables.at(name);
  size_t used = 0;
  long long value = 0;
  try {
    value = std::stoll(text, &used);
  } catch (const std::logic_error&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || value < INT32_MIN || value > INT32_MAX)
    throw io::ConfigError(std::string("environment variable ") + name + "='" + text + "' is not an integer");
  return static_cast<int>(value);
}

std::string rank_label(int rank, int world_size) {
  return "rank " + std::to_string(rank) + " of " + std::to_string(world_size);
}

// Consecutive tensors of one dtype, up to `bucket_bytes` each (a larger tensor is a bucket alone).
std::vector<std::vector<size_t>> plan_buckets(const std::vector<torch::Tensor>& tensors,
                                              const std::vector<size_t>& indices, int64_t bucket_bytes) {
  std::vector<std::vector<size_t>> buckets;
  int64_t bytes = 0;
  for (const size_t i : indices) {
    const auto& t = tensors[i];
    const int64_t size = t.numel() * static_cast<int64_t>(t.element_size());
    const bool fits = !buckets.empty() && tensors[buckets.back().front()].scalar_type() == t.scalar_type() &&
                      tensors[buckets.back().front()].device() == t.device() && bytes + size <= bucket_bytes;
    if (!fits) {
      buckets.emplace_back();
      bytes = 0;
    }
    buckets.back().push_back(i);
    bytes += size;
  }
  return buckets;
}

// One contiguous buffer of a bucket on the communicator's device: with Gloo (host memory) tensors
// on a GPU travel through the host, one copy per bucket each way; with NCCL they stay put.
torch::Tensor flatten_bucket(const std::vector<torch::Tensor>& tensors, const std::vector<size_t>& bucket,
                             torch::Device device) {
  std::vector<torch::Tensor> flat;
  flat.reserve(bucket.size());
  for (const size_t i : bucket) flat.push_back(tensors[i].reshape({-1}));
  return torch::cat(flat).to(device).contiguous();
}

void unflatten_bucket(const torch::Tensor& buffer, std::vector<torch::Tensor>& tensors,
                      const std::vector<size_t>& bucket) {
  int64_t offset = 0;
  for (const size_t i : bucket) {
    const int64_t n = tensors[i].numel();
    tensors[i].copy_(buffer.narrow(0, offset, n).view(tensors[i].sizes()));
    offset += n;
  }
}

void check_tensors(const std::vector<torch::Tensor>& tensors, const char* who) {
  for (const auto& t : tensors) {
    TORCH_CHECK(t.defined(), who, ": undefined tensor");
    TORCH_CHECK(t.is_contiguous() && t.layout() == torch::kStrided, who, ": tensors must be dense and contiguous");
  }
}

// Runs `collective` on each tensor where the group reduces (Gloo: host memory; NCCL: the rank's
// GPU); a tensor elsewhere travels there and back.
template <typename Collective>
void on_group_device(std::vector<torch::Tensor>& tensors, torch::Device device, Collective collective) {
  for (auto& tensor : tensors) {
    if (tensor.device() == device) {
      collective(tensor);
      continue;
    }
    auto staged = tensor.to(device).contiguous();
    collective(staged);
    tensor.copy_(staged);
  }
}

// Fisher-Yates with SplitMix64 draws: the same order for a seed on every platform and libtorch.
uint64_t bounded(uint64_t stream_seed, uint64_t& counter, uint64_t bound) {
  // Rejection sampling keeps the draw uniform in [0, bound).
  const uint64_t limit = UINT64_MAX - UINT64_MAX % bound;
  while (true) {
    const uint64_t x = diffusion::derive_seed(stream_seed, counter++);
    if (x < limit) return x % bound;
  }
}

}  // namespace

bool gloo_available() { return ENDODDC_HAS_GLOO != 0; }
bool nccl_available() { return ENDODDC_HAS_NCCL != 0; }

DistributedContext DistributedContext::from_environment() {
  std::map<std::string, std::string> variables;
  for (const char* name : kVariableNames)
    if (const char* value = std::getenv(name)) variables[name] = value;
  for (const char* name : kAgentVariableNames)
    if (const char* value = std::getenv(name)) variables[name] = value;
  return from_variables(variables);
}

DistributedContext DistributedContext::from_variables(const std::map<std::string, std::string>& variables) {
  std::vector<std::string> present, missing;
  for (const char* name : kVariableNames) (variables.count(name) ? present : missing).push_back(name);
  DistributedContext context;
  if (present.empty()) return context;
  if (!missing.empty()) {
    std::string text;
    for (const auto& name : missing) text += (text.empty() ? "" : ", ") + name;
    std::string set_text;
    for (const auto& name : present) set_text += (set_text.empty() ? "" : ", ") + name;
    throw io::ConfigError("distributed launch: " + set_text + " set but " + text +
                          " missing (torchrun sets RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR and MASTER_PORT; set "
                          "all of them or none)");
  }
  context.world_size = parse_int(variables, "WORLD_SIZE");
  context.rank = parse_int(variables, "RANK");
  context.local_rank = parse_int(variables, "LOCAL_RANK");
  context.master_port = parse_int(variables, "MASTER_PORT");
  context.master_addr = variables.at("MASTER_ADDR");
  if (context.world_size < 1)
    throw io::ConfigError("environment variable WORLD_SIZE=" + std::to_string(context.world_size) + " must be >= 1");
  if (context.rank < 0 || context.rank >= context.world_size)
    throw io::ConfigError("environment variable RANK=" + std::to_string(context.rank) + " must be in [0, WORLD_SIZE=" +
                          std::to_string(context.world_size) + ")");
  if (context.local_rank < 0 || context.local_rank >= context.world_size)
    throw io::ConfigError("environment variable LOCAL_RANK=" + std::to_string(context.local_rank) +
                          " must be in [0, WORLD_SIZE=" + std::to_string(context.world_size) + ")");
  if (context.master_port < 1 || context.master_port > 65535)
    throw io::ConfigError("environment variable MASTER_PORT=" + std::to_string(context.master_port) +
                          " must be in 1..65535");
  if (context.master_addr.empty()) throw io::ConfigError("environment variable MASTER_ADDR is empty");
  if (const auto it = variables.find("TORCHELASTIC_USE_AGENT_STORE"); it != variables.end()) {
    if (it->second == "True" || it->second == "true" || it->second == "1") {
      context.agent_store = true;
    } else if (it->second != "False" && it->second != "false" && it->second != "0" && !it->second.empty()) {
      throw io::ConfigError("environment variable TORCHELASTIC_USE_AGENT_STORE='" + it->second +
                            "' is neither True nor False");
    }
  }
  if (variables.count("TORCHELASTIC_RESTART_COUNT")) {
    context.restart_count = parse_int(variables, "TORCHELASTIC_RESTART_COUNT");
    if (context.restart_count < 0)
      throw io::ConfigError("environment variable TORCHELASTIC_RESTART_COUNT must be >= 0");
  }
  return context;
}

namespace {

[[noreturn]] void throw_missing_backend(const DistributedContext& context, CommunicatorBackend backend) {
  throw DistributedError(
      rank_label(context.rank, context.world_size) +
      (backend == CommunicatorBackend::kNccl
           ? ": this build has no NCCL process groups (needs a CUDA libtorch with USE_C10D_NCCL and NCCL's "
             "nccl.h at build time); train on the CPU with Gloo or rebuild"
           : ": this build has no Gloo process groups (needs a libtorch with USE_C10D_GLOO and gloo's "
             "headers, Debian: libgloo-dev); run one process or rebuild"));
}

}  // namespace

#if ENDODDC_HAS_GLOO || ENDODDC_HAS_NCCL

struct Communicator::Group {
  c10::intrusive_ptr<c10d::Store> store;
#if ENDODDC_HAS_GLOO
  c10::intrusive_ptr<c10d::ProcessGroupGloo> gloo;
#endif
#if ENDODDC_HAS_NCCL
  c10::intrusive_ptr<c10d::ProcessGroupNCCL> nccl;
#endif

  // Runs one collective, `start(process_group)`, on this group's backend to completion (NCCL: the
  // current stream waits for it), turning c10d's, gloo's and NCCL's errors into DistributedError.
  template <typename Start>
  void run(const char* what, int rank, int world_size, Start start) {
    try {
#if ENDODDC_HAS_NCCL
      if (nccl) {
        start(*nccl)->wait();
        return;
      }
#endif
#if ENDODDC_HAS_GLOO
      if (gloo) start(*gloo)->wait();
#endif
    } catch (const std::exception& e) {
      throw DistributedError(rank_label(rank, world_size) + ": " + what + " failed: " + e.what());
    }
  }
};

namespace {

bool is_loopback(const std::string& address) {
  return address == "localhost" || address.rfind("127.", 0) == 0 || address == "::1";
}

}  // namespace

Communicator::Communicator(const DistributedContext& context, std::chrono::milliseconds timeout,
                           CommunicatorBackend backend)
    : rank_(context.rank), world_size_(context.world_size) {
  if (!context.enabled()) return;
  if (backend == CommunicatorBackend::kNccl ? !nccl_available() : !gloo_available()) {
    throw_missing_backend(context, backend);
  }
  const std::string label = rank_label(context.rank, context.world_size);
  if (backend == CommunicatorBackend::kNccl) {
    // One GPU per rank, LOCAL_RANK's, checked before anything waits on the peers.
    const auto devices = torch::cuda::is_available() ? static_cast<int>(torch::cuda::device_count()) : 0;
    if (context.local_rank >= devices) {
      throw DistributedError(label + ": NCCL needs one GPU per rank of a node, but LOCAL_RANK " +
                             std::to_string(context.local_rank) + " has none (this machine has " +
                             std::to_string(devices) + " CUDA device(s))");
    }
    device_ = torch::Device(torch::kCUDA, static_cast<c10::DeviceIndex>(context.local_rank));
  }
  const std::string where = context.master_addr + ":" + std::to_string(context.master_port);
  try {
    // torchrun's store contract, as torch.distributed's env:// init keeps it: with the agent's
    // store at MASTER_PORT (a static rendezvous) every rank is a client and keeps its keys under
    // the attempt's prefix (the agent's own keys and a restarted attempt's stay apart); otherwise
    // rank 0 serves the store and waits for the others.
    c10d::TCPStoreOptions store_options;
    store_options.port = static_cast<std::uint16_t>(context.master_port);
    store_options.isServer = !context.agent_store && context.rank == 0;
    store_options.numWorkers = static_cast<std::size_t>(context.world_size);
    store_options.waitWorkers = !context.agent_store;
    store_options.timeout = timeout;
    auto group = std::make_unique<Group>();
    auto tcp_store = c10::make_intrusive<c10d::TCPStore>(context.master_addr, store_options);
    if (context.agent_store) {
      group->store = c10::make_intrusive<c10d::PrefixStore>("/worker/attempt_" + std::to_string(context.restart_count),
                                                            tcp_store);
    } else {
      group->store = tcp_store;
    }

#if ENDODDC_HAS_NCCL
    if (backend == CommunicatorBackend::kNccl) {
      c10::cuda::set_device(device_.index());
      auto options = c10d::ProcessGroupNCCL::Options::create();
      options->timeout = timeout;
      group->nccl = c10::make_intrusive<c10d::ProcessGroupNCCL>(group->store, context.rank, context.world_size, options);
      group_ = std::move(group);
      return;
    }
#endif
#if ENDODDC_HAS_GLOO
    auto options = c10d::ProcessGroupGloo::Options::create(timeout);
    // Every rank binds its Gloo transport to an address its peers reach: the loopback for a
    // single-machine launch, GLOO_SOCKET_IFNAME when set (as torch), else the host's own address.
    if (const char* interface = std::getenv("GLOO_SOCKET_IFNAME"); interface && *interface) {
      options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(interface));
    } else if (is_loopback(context.master_addr)) {
      options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    } else {
      options->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    }
    options->threads = 2;
    group->gloo = c10::make_intrusive<c10d::ProcessGroupGloo>(group->store, context.rank, context.world_size, options);
    group_ = std::move(group);
#endif
  } catch (const DistributedError&) {
    throw;
  } catch (const std::exception& e) {
    throw DistributedError(label + ": cannot join the " + (backend == CommunicatorBackend::kNccl ? "NCCL" : "Gloo") +
                           " process group at " + where + ": " + e.what());
  }
}

void Communicator::all_reduce_sum(std::vector<torch::Tensor>& tensors) {
  if (!group_ || tensors.empty()) return;
  check_tensors(tensors, "all_reduce_sum");
  // One collective per tensor: c10d's allreduce takes a list of *replicas* of one tensor.
  on_group_device(tensors, device_, [&](torch::Tensor& tensor) {
    std::vector<at::Tensor> one{tensor};
    group_->run("all_reduce", rank_, world_size_, [&](auto& group) { return group.allreduce(one); });
  });
}

void Communicator::broadcast(std::vector<torch::Tensor>& tensors, int root) {
  if (!group_ || tensors.empty()) return;
  TORCH_CHECK(root >= 0 && root < world_size_, "broadcast: root ", root, " outside [0, ", world_size_, ")");
  check_tensors(tensors, "broadcast");
  on_group_device(tensors, device_, [&](torch::Tensor& tensor) {
    std::vector<at::Tensor> one{tensor};
    c10d::BroadcastOptions options;
    options.rootRank = root;
    group_->run("broadcast", rank_, world_size_, [&](auto& group) { return group.broadcast(one, options); });
  });
}

void Communicator::barrier() {
  if (!group_) return;
  c10d::BarrierOptions options;
  // NCCL's barrier is an all-reduce on a device: this rank's, not one guessed from the rank.
  if (device_.is_cuda()) options.device_ids = {device_.index()};
  group_->run("barrier", rank_, world_size_, [&](auto& group) { return group.barrier(options); });
}

#else  // neither Gloo nor NCCL

struct Communicator::Group {};

Communicator::Communicator(const DistributedContext& context, std::chrono::milliseconds, CommunicatorBackend backend)
    : rank_(context.rank), world_size_(context.world_size) {
  if (context.enabled()) throw_missing_backend(context, backend);
}

void Communicator::all_reduce_sum(std::vector<torch::Tensor>&) {}
void Communicator::broadcast(std::vector<torch::Tensor>&, int) {}
void Communicator::barrier() {}

#endif  // ENDODDC_HAS_GLOO || ENDODDC_HAS_NCCL

Communicator::Communicator() = default;

Communicator::~Communicator() {
#if ENDODDC_HAS_NCCL
  // libtorch 2 wants an NCCL group shut down before it is destroyed (its destructor warns and
  // aborts the communicators otherwise).
  if (group_ && group_->nccl) {
    try {
      group_->nccl->shutdown();
    } catch (const std::exception&) {
      // A group whose peers are gone cannot shut down cleanly; destruction aborts it instead.
    }
  }
#endif
}

GradientAllReducer::GradientAllReducer(Communicator& communicator, std::vector<torch::Tensor> parameters,
                                       int64_t bucket_bytes)
    : communicator_(communicator), parameters_(std::move(parameters)), bucket_bytes_(bucket_bytes) {
  TORCH_CHECK(bucket_bytes_ > 0, "GradientAllReducer: bucket_bytes must be > 0");
  for (const auto& p : parameters_) TORCH_CHECK(p.defined(), "GradientAllReducer: undefined parameter");
}

void GradientAllReducer::all_reduce() {
  if (communicator_.world_size() <= 1) return;
  const size_t n = parameters_.size();

  // Which parameters have a gradient on some rank (one small collective), so every rank builds
  // the same buckets even where backward left some gradients undefined.
  auto has_grad = torch::zeros({static_cast<int64_t>(n)}, torch::kInt32);
  auto* flags = has_grad.data_ptr<int32_t>();
  for (size_t i = 0; i < n; ++i) flags[i] = parameters_[i].grad().defined() ? 1 : 0;
  std::vector<torch::Tensor> flag_list{has_grad};
  communicator_.all_reduce_sum(flag_list);

  torch::NoGradGuard no_grad;
  std::vector<size_t> reduced;
  std::vector<torch::Tensor> grads(n);
  for (size_t i = 0; i < n; ++i) {
    if (flags[i] == 0) continue;
    auto& p = parameters_[i];
    if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
    grads[i] = p.grad();
    reduced.push_back(i);
  }
  buckets_ = plan_buckets(grads, reduced, bucket_bytes_);
  const double world = static_cast<double>(communicator_.world_size());
  for (const auto& bucket : buckets_) {
    std::vector<torch::Tensor> buffer{flatten_bucket(grads, bucket, communicator_.device())};
    communicator_.all_reduce_sum(buffer);
    buffer[0].div_(world);
    unflatten_bucket(buffer[0], grads, bucket);
  }
}

void broadcast_parameters(Communicator& communicator, torch::nn::Module& module, int root, int64_t bucket_bytes) {
  if (communicator.world_size() <= 1) return;
  TORCH_CHECK(bucket_bytes > 0, "broadcast_parameters: bucket_bytes must be > 0");
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> tensors;
  for (const auto& [name, tensor] : io::ordered_state_dict(module)) tensors.push_back(tensor);
  std::vector<size_t> indices(tensors.size());
  std::iota(indices.begin(), indices.end(), size_t{0});
  for (const auto& bucket : plan_buckets(tensors, indices, bucket_bytes)) {
    std::vector<torch::Tensor> buffer{flatten_bucket(tensors, bucket, communicator.device())};
    communicator.broadcast(buffer, root);
    unflatten_bucket(buffer[0], tensors, bucket);
  }
}

void average_buffers(Communicator& communicator, torch::nn::Module& module, int64_t bucket_bytes) {
  if (communicator.world_size() <= 1) return;
  TORCH_CHECK(bucket_bytes > 0, "average_buffers: bucket_bytes must be > 0");
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> buffers;
  for (const auto& b : module.buffers()) {
    if (b.is_floating_point()) buffers.push_back(b);
  }
  std::vector<size_t> indices(buffers.size());
  std::iota(indices.begin(), indices.end(), size_t{0});
  const double world = static_cast<double>(communicator.world_size());
  for (const auto& bucket : plan_buckets(buffers, indices, bucket_bytes)) {
    std::vector<torch::Tensor> buffer{flatten_bucket(buffers, bucket, communicator.device())};
    communicator.all_reduce_sum(buffer);
    buffer[0].div_(world);
    unflatten_bucket(buffer[0], buffers, bucket);
  }
}

std::vector<int64_t> epoch_sample_order(int64_t num_samples, uint64_t seed, int64_t epoch, int rank, int world_size) {
  if (num_samples < 1) throw std::invalid_argument("epoch_sample_order: num_samples must be >= 1");
  if (world_size < 1) throw std::invalid_argument("epoch_sample_order: world_size must be >= 1");
  if (rank < 0 || rank >= world_size) throw std::invalid_argument("epoch_sample_order: rank outside [0, world_size)");
  std::vector<int64_t> order(static_cast<size_t>(num_samples));
  std::iota(order.begin(), order.end(), int64_t{0});
  const uint64_t stream = diffusion::derive_seed(seed, static_cast<uint64_t>(epoch));
  uint64_t counter = 0;
  for (size_t i = order.size() - 1; i > 0; --i) std::swap(order[i], order[bounded(stream, counter, i + 1)]);

  // DistributedSampler: pad by wrapping to a multiple of world_size, then take every world_size-th.
  const int64_t per_rank = (num_samples + world_size - 1) / world_size;
  std::vector<int64_t> mine;
  mine.reserve(static_cast<size_t>(per_rank));
  for (int64_t k = 0; k < per_rank; ++k) mine.push_back(order[static_cast<size_t>((k * world_size + rank) % num_samples)]);
  return mine;
}

}  // namespace endoddc::train
