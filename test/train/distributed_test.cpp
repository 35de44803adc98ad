// Distributed training pieces: the torchrun environment, Gloo collectives between real ranks
// (threads of this process, and processes launched like torchrun does), bucketed gradient
// averaging, the initial parameter broadcast and the per-rank sample order.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <set>
#include <thread>

#include "child_process.h"
#include "endoddc/io/state_dict.h"
#include "endoddc/train/distributed.h"

namespace endoddc::train {
namespace {

using namespace std::chrono_literals;

constexpr auto kTimeout = std::chrono::milliseconds(30s);
constexpr const char* kChildVariable = "ENDODDC_DISTRIBUTED_CHILD";

// A port on 127.0.0.1 that was free a moment ago (the kernel picks it).
int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = 0;
  socklen_t length = sizeof address;
  if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) != 0) {
    if (fd >= 0) ::close(fd);
    throw std::runtime_error("no free port");
  }
  ::close(fd);
  return ntohs(address.sin_port);
}

DistributedContext local_context(int rank, int world_size, int port) {
  DistributedContext context;
  context.rank = rank;
  context.world_size = world_size;
  context.local_rank = rank;
  context.master_addr = "127.0.0.1";
  context.master_port = port;
  return context;
}

// Runs `body(communicator)` on `world_size` ranks, one thread each, every rank with its own Gloo
// process group over 127.0.0.1; rethrows the first failure.
void run_ranks(int world_size, const std::function<void(Communicator&)>& body) {
  const int port = free_port();
  std::vector<std::exception_ptr> errors(static_cast<size_t>(world_size));
  std::vector<std::thread> threads;
  for (int rank = 0; rank < world_size; ++rank) {
    threads.emplace_back([&, rank] {
      try {
        Communicator communicator(local_context(rank, world_size, port), kTimeout);
        body(communicator);
      } catch (...) {
        errors[static_cast<size_t>(rank)] = std::current_exception();
      }
    });
  }
  for (auto& t : threads) t.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

std::map<std::string, std::string> torchrun_variables(int rank, int world_size, int port) {
  return {{"RANK", std::to_string(rank)},
          {"WORLD_SIZE", std::to_string(world_size)},
          {"LOCAL_RANK", std::to_string(rank)},
          {"MASTER_ADDR", "127.0.0.1"},
          {"MASTER_PORT", std::to_string(port)}};
}

std::string config_error_of(const std::map<std::string, std::string>& variables) {
  try {
    DistributedContext::from_variables(variables);
  } catch (const io::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(DistributedContext, NoVariablesIsOneProcess) {
  const auto context = DistributedContext::from_variables({});
  EXPECT_EQ(context.rank, 0);
  EXPECT_EQ(context.world_size, 1);
  EXPECT_EQ(context.local_rank, 0);
  EXPECT_FALSE(context.enabled());
}

TEST(DistributedContext, ReadsTheTorchrunVariables) {
  auto variables = torchrun_variables(1, 3, 29511);
  variables["LOCAL_RANK"] = "0";
  variables["MASTER_ADDR"] = "node0";
  const auto context = DistributedContext::from_variables(variables);
  EXPECT_EQ(context.rank, 1);
  EXPECT_EQ(context.world_size, 3);
  EXPECT_EQ(context.local_rank, 0);
  EXPECT_EQ(context.master_addr, "node0");
  EXPECT_EQ(context.master_port, 29511);
  EXPECT_TRUE(context.enabled());
  // A launch of one process is valid and not distributed.
  EXPECT_FALSE(DistributedContext::from_variables(torchrun_variables(0, 1, 29500)).enabled());
}

TEST(DistributedContext, ReadsWhetherTorchrunsAgentServesTheStore) {
  auto variables = torchrun_variables(1, 2, 29512);
  EXPECT_FALSE(DistributedContext::from_variables(variables).agent_store);  // a hand launch
  variables["TORCHELASTIC_USE_AGENT_STORE"] = "True";
  variables["TORCHELASTIC_RESTART_COUNT"] = "3";
  const auto static_launch = DistributedContext::from_variables(variables);
  EXPECT_TRUE(static_launch.agent_store);
  EXPECT_EQ(static_launch.restart_count, 3);
  variables["TORCHELASTIC_USE_AGENT_STORE"] = "False";  // torchrun's c10d rendezvous
  EXPECT_FALSE(DistributedContext::from_variables(variables).agent_store);
  variables["TORCHELASTIC_USE_AGENT_STORE"] = "maybe";
  EXPECT_NE(config_error_of(variables).find("TORCHELASTIC_USE_AGENT_STORE"), std::string::npos);
  variables["TORCHELASTIC_USE_AGENT_STORE"] = "True";
  variables["TORCHELASTIC_RESTART_COUNT"] = "x";
  EXPECT_NE(config_error_of(variables).find("TORCHELASTIC_RESTART_COUNT"), std::string::npos);
}

TEST(DistributedContext, PartialOrBadVariablesAreErrorsNamingThem) {
  const auto partial = config_error_of({{"RANK", "0"}, {"WORLD_SIZE", "2"}});
  EXPECT_NE(partial.find("LOCAL_RANK, MASTER_ADDR, MASTER_PORT missing"), std::string::npos) << partial;
  const auto with = [](const char* name, const char* value) {
    auto v = torchrun_variables(0, 2, 29500);
    v[name] = value;
    return config_error_of(v);
  };
  EXPECT_NE(with("RANK", "one").find("RANK='one' is not an integer"), std::string::npos);
  EXPECT_NE(with("RANK", "2").find("RANK=2 must be in [0, WORLD_SIZE=2)"), std::string::npos);
  EXPECT_NE(with("RANK", "-1").find("RANK=-1"), std::string::npos);
  EXPECT_NE(with("WORLD_SIZE", "0").find("WORLD_SIZE=0"), std::string::npos);
  EXPECT_NE(with("LOCAL_RANK", "5").find("LOCAL_RANK=5"), std::string::npos);
  EXPECT_NE(with("MASTER_PORT", "70000").find("MASTER_PORT=70000"), std::string::npos);
  EXPECT_NE(with("MASTER_PORT", "29500x").find("MASTER_PORT='29500x'"), std::string::npos);
  EXPECT_NE(with("MASTER_ADDR", "").find("MASTER_ADDR is empty"), std::string::npos);
}

TEST(Communicator, WorldOfOneIsANoOp) {
  Communicator single;
  EXPECT_EQ(single.world_size(), 1);
  std::vector<torch::Tensor> tensors{torch::full({3}, 2.0)};
  single.all_reduce_sum(tensors);
  single.broadcast(tensors);
  single.barrier();
  EXPECT_TRUE(torch::equal(tensors[0], torch::full({3}, 2.0)));

  auto p = torch::ones({2}, torch::requires_grad());
  p.mutable_grad() = torch::full({2}, 3.0);
  GradientAllReducer reducer(single, {p});
  reducer.all_reduce();
  EXPECT_TRUE(torch::equal(p.grad(), torch::full({2}, 3.0)));
}

TEST(Communicator, GlooIsAvailableWhereLibtorchHasIt) {
#ifdef USE_C10D_GLOO
  // libtorch was built with c10d Gloo (Debian's is): only gloo's headers can be missing.
  EXPECT_TRUE(gloo_available()) << "libtorch has Gloo but gloo's headers were not found: install libgloo-dev";
#else
  GTEST_SKIP() << "this libtorch has no c10d Gloo: data-parallel training is unavailable";
#endif
}

TEST(Communicator, NcclIsAvailableWhereLibtorchHasIt) {
#ifdef USE_C10D_NCCL
  // A CUDA libtorch with c10d NCCL (PyPI's wheel): only nccl.h can be missing.
  EXPECT_TRUE(nccl_available()) << "libtorch has NCCL but nccl.h was not found at build time";
#else
  EXPECT_FALSE(nccl_available());
#endif
}

// An NCCL group needs NCCL in the build and a GPU for the rank: without either, joining fails at
// once with the reason, before it would wait for any peer.
TEST(Communicator, NcclWithoutNcclOrWithoutAGpuIsAClearError) {
  if (nccl_available() && torch::cuda::is_available()) GTEST_SKIP() << "this machine can run NCCL ranks";
  DistributedContext context;
  context.rank = 0;
  context.world_size = 2;
  context.master_port = 1;  // never reached
  try {
    Communicator(context, std::chrono::seconds(2), CommunicatorBackend::kNccl);
    FAIL() << "joined an NCCL group without " << (nccl_available() ? "a GPU" : "NCCL");
  } catch (const DistributedError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("rank 0 of 2"), std::string::npos) << what;
    EXPECT_NE(what.find(nccl_available() ? "NCCL needs one GPU per rank" : "this build has no NCCL"),
              std::string::npos) << what;
  }
  // A world of one needs neither: its collectives are no-ops on the CPU.
  Communicator single(DistributedContext{}, std::chrono::seconds(2), CommunicatorBackend::kNccl);
  EXPECT_EQ(single.world_size(), 1);
  EXPECT_TRUE(single.device().is_cpu());
}

class GlooTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!gloo_available()) GTEST_SKIP() << "this build has no Gloo process groups";
  }
};

TEST_F(GlooTest, TwoRanksAllReduceAndBroadcastKnownTensors) {
  run_ranks(2, [](Communicator& c) {
    const double r = c.rank();
    std::vector<torch::Tensor> tensors{torch::full({4}, 1.0 + r), torch::arange(6, torch::kFloat64).view({2, 3}) * (r + 1),
                                       torch::full({2}, static_cast<int64_t>(10 * (c.rank() + 1)), torch::kInt64)};
    c.all_reduce_sum(tensors);
    EXPECT_TRUE(torch::equal(tensors[0], torch::full({4}, 3.0)));
    EXPECT_TRUE(torch::equal(tensors[1], torch::arange(6, torch::kFloat64).view({2, 3}) * 3));
    EXPECT_TRUE(torch::equal(tensors[2], torch::full({2}, int64_t{30}, torch::kInt64)));

    std::vector<torch::Tensor> broadcast{torch::full({3}, 5.0 + r)};
    c.broadcast(broadcast, /*root=*/1);
    EXPECT_TRUE(torch::equal(broadcast[0], torch::full({3}, 6.0)));
    c.barrier();
  });
}

TEST_F(GlooTest, GradientsAreAveragedExactlyInBuckets) {
  run_ranks(2, [](Communicator& c) {
    const int r = c.rank();
    // Six parameters; #3 gets a gradient on rank 1 only, #5 on no rank (must stay undefined).
    std::vector<torch::Tensor> parameters;
    for (int i = 0; i < 6; ++i) parameters.push_back(torch::zeros({5 + i}, torch::requires_grad()));
    for (int i = 0; i < 6; ++i) {
      if (i == 5 || (i == 3 && r == 0)) continue;
      // rank 0: i + 1, rank 1: 3 (i + 1): the mean is 2 (i + 1), exactly representable.
      parameters[i].mutable_grad() = torch::full({5 + i}, (i + 1.0) * (r == 0 ? 1.0 : 3.0));
    }
    // 64-byte buckets: several parameters per bucket, several buckets.
    GradientAllReducer reducer(c, parameters, /*bucket_bytes=*/64);
    reducer.all_reduce();
    for (int i = 0; i < 5; ++i) {
      const double expected = i == 3 ? (i + 1.0) * 3.0 / 2.0 : 2.0 * (i + 1.0);
      ASSERT_TRUE(parameters[i].grad().defined()) << i;
      EXPECT_TRUE(torch::equal(parameters[i].grad(), torch::full({5 + i}, expected))) << "parameter " << i;
    }
    EXPECT_FALSE(parameters[5].grad().defined());
    EXPECT_GT(reducer.buckets().size(), 1u);
    size_t covered = 0;
    for (const auto& bucket : reducer.buckets()) covered += bucket.size();
    EXPECT_EQ(covered, 5u);
  });
}

TEST_F(GlooTest, BroadcastMakesParametersAndBuffersEqual) {
  // Values set per rank by hand: the ranks are threads here and share the global generator.
  const auto fill = [](torch::nn::Module& module, int rank) {
    torch::NoGradGuard no_grad;
    const auto tensors = io::ordered_state_dict(module);
    for (size_t i = 0; i < tensors.size(); ++i) {
      auto t = tensors[i].second;
      if (t.is_floating_point())
        t.copy_(torch::arange(t.numel(), t.options()).view(t.sizes()) * 0.125 + static_cast<double>(i + 1 + 100 * rank));
      else
        t.fill_(static_cast<int64_t>(i + 7 * rank));  // BatchNorm's num_batches_tracked
    }
  };
  run_ranks(2, [&](Communicator& c) {
    torch::nn::Sequential model(torch::nn::Linear(7, 5), torch::nn::BatchNorm1d(5), torch::nn::Linear(5, 2));
    fill(*model, c.rank());
    broadcast_parameters(c, *model, /*root=*/0, /*bucket_bytes=*/128);
    torch::nn::Sequential expected(torch::nn::Linear(7, 5), torch::nn::BatchNorm1d(5), torch::nn::Linear(5, 2));
    fill(*expected, 0);
    const auto got = io::ordered_state_dict(*model), want = io::ordered_state_dict(*expected);
    ASSERT_EQ(got.size(), want.size());
    for (size_t i = 0; i < got.size(); ++i) EXPECT_TRUE(torch::equal(got[i].second, want[i].second)) << got[i].first;
    // The parameters are still the module's own tensors, trainable.
    for (const auto& p : model->parameters()) EXPECT_TRUE(p.requires_grad());
  });
}

TEST_F(GlooTest, AveragedBuffersAreTheRanksMeanAndParametersStay) {
  // Three ranks with their own BatchNorm statistics and parameters (set by hand, see above).
  const auto fill = [](torch::nn::Module& module, int rank) {
    torch::NoGradGuard no_grad;
    for (auto& p : module.parameters()) p.fill_(static_cast<double>(rank));
    for (auto& b : module.buffers()) {
      if (b.is_floating_point()) {
        b.copy_(torch::arange(b.numel(), b.options()).view(b.sizes()) + 0.25 * rank);
      } else {
        b.fill_(5);  // num_batches_tracked, the same on every rank
      }
    }
  };
  run_ranks(3, [&](Communicator& c) {
    torch::nn::Sequential model(torch::nn::Linear(3, 4), torch::nn::BatchNorm1d(4), torch::nn::BatchNorm1d(4));
    fill(*model, c.rank());
    average_buffers(c, *model, /*bucket_bytes=*/24);  // several buckets
    int64_t floating = 0;
    for (const auto& b : model->buffers()) {
      if (!b.is_floating_point()) {
        EXPECT_EQ(b.item<int64_t>(), 5);
        continue;
      }
      ++floating;
      // (0 + 0.25 + 0.5) / 3 above the per-element ramp, on every rank.
      EXPECT_TRUE(torch::allclose(b, torch::arange(b.numel(), b.options()).view(b.sizes()) + 0.25, 0.0, 1e-6));
    }
    EXPECT_EQ(floating, 4);  // running mean and variance of both norms
    for (const auto& p : model->parameters()) EXPECT_TRUE(torch::equal(p, torch::full_like(p, c.rank())));
  });
}

TEST_F(GlooTest, UnreachableStoreTimesOutWithADistributedError) {
  // Rank 1 of 2 with no rank 0 serving the store: a clear error within the timeout.
  const auto start = std::chrono::steady_clock::now();
  try {
    Communicator lonely(local_context(1, 2, free_port()), std::chrono::milliseconds(2s));
    FAIL() << "expected a DistributedError";
  } catch (const DistributedError& e) {
    EXPECT_NE(std::string(e.what()).find("rank 1 of 2"), std::string::npos) << e.what();
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start, 60s);
}

// Two real processes launched like torchrun: this binary again, filtered to the child test, with
// the torchrun variables in its environment.
TEST(DistributedChild, AveragesGradientsAsARankOfATorchrunLaunch) {
  if (test::env_or_empty(kChildVariable).empty()) GTEST_SKIP() << "child mode of DistributedProcesses only";
  const auto context = DistributedContext::from_environment();
  ASSERT_TRUE(context.enabled());
  Communicator communicator(context, kTimeout);
  auto p = torch::zeros({1000}, torch::requires_grad());
  p.mutable_grad() = torch::full({1000}, context.rank == 0 ? 1.0 : 5.0);
  GradientAllReducer reducer(communicator, {p});
  reducer.all_reduce();
  EXPECT_TRUE(torch::equal(p.grad(), torch::full({1000}, 3.0)));

  torch::manual_seed(context.rank);
  torch::nn::Linear model(3, 2);
  broadcast_parameters(communicator, *model);
  torch::manual_seed(0);
  torch::nn::Linear rank0(3, 2);
  EXPECT_TRUE(torch::equal(model->weight, rank0->weight));
  communicator.barrier();
}

TEST_F(GlooTest, TwoProcessesFromTheTorchrunEnvironment) {
  const int port = free_port();
  std::vector<std::unique_ptr<test::ChildProcess>> children;
  for (int rank = 0; rank < 2; ++rank) {
    auto variables = torchrun_variables(rank, 2, port);
    variables[kChildVariable] = "1";
    children.push_back(
        std::make_unique<test::ChildProcess>("DistributedChild.AveragesGradientsAsARankOfATorchrunLaunch", variables));
  }
  for (int rank = 0; rank < 2; ++rank) EXPECT_EQ(children[rank]->wait(60s), 0) << "rank " << rank;
}

TEST(EpochSampleOrder, IsAPermutationSplitAcrossRanksLikeDistributedSampler) {
  const auto whole = epoch_sample_order(10, 43, 1);
  ASSERT_EQ(whole.size(), 10u);
  EXPECT_EQ(std::set<int64_t>(whole.begin(), whole.end()).size(), 10u);
  EXPECT_EQ(epoch_sample_order(10, 43, 1), whole);    // reproducible
  EXPECT_NE(epoch_sample_order(10, 43, 2), whole);    // another epoch, another order
  EXPECT_NE(epoch_sample_order(10, 44, 1), whole);    // another seed, another order

  // 10 samples over 4 ranks: 3 each, padded by wrapping to 12 = the whole order plus its first two.
  std::vector<int64_t> interleaved(12);
  for (int rank = 0; rank < 4; ++rank) {
    const auto mine = epoch_sample_order(10, 43, 1, rank, 4);
    ASSERT_EQ(mine.size(), 3u);
    for (size_t k = 0; k < mine.size(); ++k) interleaved[k * 4 + rank] = mine[k];
  }
  for (size_t j = 0; j < 12; ++j) EXPECT_EQ(interleaved[j], whole[j % 10]) << j;

  EXPECT_THROW(epoch_sample_order(0, 1, 1), std::invalid_argument);
  EXPECT_THROW(epoch_sample_order(5, 1, 1, 2, 2), std::invalid_argument);
}

}  // namespace
}  // namespace endoddc::train
