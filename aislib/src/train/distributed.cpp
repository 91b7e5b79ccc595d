// c10d's Gloo process group is compiled into Debian's libtorch_cpu; its header is guarded by the
// build's USE_C10D_GLOO, which our own targets must define to see the class.
#define USE_C10D_GLOO 1
#include "aislib/train/distributed.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <torch/torch.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <stdexcept>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include "aislib/core/error.h"
#include "aislib/core/logging.h"

namespace aislib::train {
namespace {

std::unique_ptr<ProcessGroup> g_group;

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == 0) return fallback;
  try {
    size_t used = 0;
    const int x = std::stoi(v, &used);
    if (used != std::string(v).size()) throw std::invalid_argument(v);
    return x;
  } catch (const std::exception&) {
    throw std::invalid_argument(std::string("environment variable ") + name +
                                ": expected an integer, got '" + v + "'");
  }
}

bool is_loopback(const std::string& host) {
  return host == "localhost" || host.rfind("127.", 0) == 0 || host == "::1";
}

}  // namespace

struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> pg;
};

DistributedOptions distributed_options_from_env(DistributedOptions base) {
  base.rank = env_int("RANK", base.rank);
  base.world_size = env_int("WORLD_SIZE", base.world_size);
  base.master_port = env_int("MASTER_PORT", base.master_port);
  if (const char* a = std::getenv("MASTER_ADDR"); a != nullptr && *a != 0) base.master_addr = a;
  return base;
}

ProcessGroup::ProcessGroup(const DistributedOptions& options) : options_(options) {
  if (options.world_size < 1 || options.rank < 0 || options.rank >= options.world_size) {
    throw std::invalid_argument("distributed: rank " + std::to_string(options.rank) +
                                " is not in [0, world size " + std::to_string(options.world_size) +
                                ")");
  }
  if (options.master_port < 1 || options.master_port > 65535) {
    throw std::invalid_argument("distributed: master port " + std::to_string(options.master_port) +
                                " is not in [1, 65535]");
  }
  const auto timeout =
      std::chrono::milliseconds(static_cast<int64_t>(options.timeout_seconds * 1000));
  impl_ = std::make_unique<Impl>();
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<std::uint16_t>(options.master_port);
    so.isServer = options.rank == 0;
    so.numWorkers = static_cast<std::size_t>(options.world_size);
    so.waitWorkers = true;
    so.timeout = timeout;
    impl_->store = c10::make_intrusive<c10d::TCPStore>(options.master_addr, so);
    auto po = c10d::ProcessGroupGloo::Options::create(timeout);
    if (!options.interface_host.empty()) {
      po->devices.push_back(
          c10d::ProcessGroupGloo::createDeviceForHostname(options.interface_host));
    } else if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"); ifname && *ifname) {
      po->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
    } else if (is_loopback(options.master_addr)) {
      po->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    } else {
      po->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    }
    impl_->pg = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, options.rank,
                                                            options.world_size, po);
  } catch (const std::exception& e) {
    throw core::Error(core::ErrorClass::kGeneric,
                      "distributed: rank " + std::to_string(options.rank) + " of " +
                          std::to_string(options.world_size) + " cannot join " +
                          options.master_addr + ":" + std::to_string(options.master_port) + ": " +
                          e.what());
  }
}

ProcessGroup::~ProcessGroup() = default;

void ProcessGroup::all_reduce_sum(torch::Tensor& tensor) {
  if (options_.world_size == 1) return;
  std::vector<at::Tensor> t = {tensor};
  impl_->pg->allreduce(t)->wait();
}

void ProcessGroup::all_reduce_gradients(const std::vector<torch::Tensor>& parameters) {
  if (options_.world_size == 1) return;
  std::vector<torch::Tensor> grads;
  for (const auto& p : parameters) {
    if (p.grad().defined()) grads.push_back(p.grad());
  }
  if (grads.empty()) return;
  // One flat buffer: one collective instead of one per tensor.
  auto flat = torch::cat(
      [&] {
        std::vector<torch::Tensor> v;
        for (const auto& g : grads) v.push_back(g.reshape({-1}));
        return v;
      }(),
      0);
  all_reduce_sum(flat);
  int64_t offset = 0;
  torch::NoGradGuard no_grad;
  for (auto& g : grads) {
    g.copy_(flat.narrow(0, offset, g.numel()).view_as(g));
    offset += g.numel();
  }
}

void ProcessGroup::broadcast(const std::vector<torch::Tensor>& tensors) {
  if (options_.world_size == 1 || tensors.empty()) return;
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> flat_parts;
  for (const auto& t : tensors) flat_parts.push_back(t.detach().reshape({-1}).to(torch::kFloat));
  std::vector<at::Tensor> flat = {torch::cat(flat_parts, 0)};
  c10d::BroadcastOptions bo;
  bo.rootRank = 0;
  impl_->pg->broadcast(flat, bo)->wait();
  int64_t offset = 0;
  for (const auto& t : tensors) {
    auto target = t.detach();
    target.copy_(flat[0].narrow(0, offset, t.numel()).view(t.sizes()));
    offset += t.numel();
  }
}

void ProcessGroup::barrier() {
  if (options_.world_size == 1) return;
  impl_->pg->barrier()->wait();
}

bool ProcessGroup::any(bool flag) {
  if (options_.world_size == 1) return flag;
  auto t = torch::tensor({flag ? 1.0f : 0.0f});
  all_reduce_sum(t);
  return t.item<float>() > 0;
}

ProcessGroup* current_process_group() { return g_group.get(); }

ProcessGroup* init_process_group(const DistributedOptions& options) {
  g_group.reset();
  if (options.world_size <= 1) return nullptr;
  g_group = std::make_unique<ProcessGroup>(options);
  core::log_info("distributed: rank {} of {} joined {}:{} (gloo)", options.rank, options.world_size,
                 options.master_addr, options.master_port);
  return g_group.get();
}

void destroy_process_group() { g_group.reset(); }

std::pair<int64_t, int64_t> shard_range(int64_t batch, int rank, int world_size) {
  if (world_size < 1 || rank < 0 || rank >= world_size) {
    throw std::invalid_argument("shard_range: rank " + std::to_string(rank) + " is not in [0, " +
                                std::to_string(world_size) + ")");
  }
  if (batch < world_size) {
    throw std::invalid_argument("the global batch (" + std::to_string(batch) +
                                " windows) is smaller than the number of processes (" +
                                std::to_string(world_size) + ")");
  }
  const int64_t base = batch / world_size, extra = batch % world_size;
  const int64_t begin = rank * base + std::min<int64_t>(rank, extra);
  return {begin, begin + base + (rank < extra ? 1 : 0)};
}

torch::Tensor distributed_loss(const torch::Tensor& local_mean, const torch::Tensor& frame_mask,
                               double* global_value) {
  ProcessGroup* g = current_process_group();
  if (g == nullptr || g->world_size() == 1) {
    if (global_value) *global_value = local_mean.item<double>();
    return local_mean;
  }
  // [local units, local units * local mean] summed over ranks: [C, total loss]. The units are
  // counted (a bool mask) or weighted (train::loss_units' 1 / n_b).
  const double count = frame_mask.to(torch::kDouble).sum().item<double>();
  auto buf = torch::tensor({count, count * local_mean.item<double>()}, torch::kDouble);
  g->all_reduce_sum(buf);
  const double global_count = buf[0].item<double>();
  if (global_value) *global_value = global_count > 0 ? buf[1].item<double>() / global_count : 0.0;
  return global_count > 0 ? local_mean * (count / global_count) : local_mean * 0.0;
}

int free_local_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw core::IoError("cannot open a socket to find a free port");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  int port = -1;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
    port = ntohs(addr.sin_port);
  }
  ::close(fd);
  if (port <= 0) throw core::IoError("cannot find a free TCP port on 127.0.0.1");
  return port;
}

}  // namespace aislib::train
