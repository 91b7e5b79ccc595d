#pragma once
// Data-parallel training across processes with torch.distributed's c10d and the Gloo backend.
//
// Every rank builds the same model, reads a disjoint contiguous shard of each global batch
// (train.batch_size is the GLOBAL batch, whatever the number of processes), and after backward
// the gradients are summed over ranks. Each rank scales its loss by (its counted frames) /
// (counted frames of the global batch), so the summed gradient is exactly the gradient of the
// single-process loss: the mean over every counted frame of the global batch. Only rank 0 writes
// checkpoints, metrics and the progress line. See docs/scaling.md.
//
//   ais train --config X.yaml --nproc 2                 # 2 processes on this machine
//   ais train --config X.yaml --rank R --world-size W --master-addr HOST --master-port P
//   RANK=R WORLD_SIZE=W MASTER_ADDR=HOST MASTER_PORT=P ais train --config X.yaml   (as torchrun)

#include <torch/types.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace aislib::train {

struct DistributedOptions {
  int rank = 0;
  int world_size = 1;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  /// Rendezvous and collective timeout.
  double timeout_seconds = 300;
  /// The interface Gloo binds to on this host: empty = the host that master_addr resolves to
  /// when it is a loopback address, otherwise this machine's hostname.
  std::string interface_host;
};

/// RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT (torchrun's names) over `base`; a missing variable
/// keeps base's value. Throws std::invalid_argument on a malformed value.
DistributedOptions distributed_options_from_env(DistributedOptions base = {});

/// A Gloo process group (c10d::TCPStore rendezvous at master_addr:master_port; rank 0 hosts the
/// store). Collectives block until every rank has called them, in the same order.
class ProcessGroup {
 public:
  explicit ProcessGroup(const DistributedOptions& options);
  ~ProcessGroup();
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  int rank() const { return options_.rank; }
  int world_size() const { return options_.world_size; }
  /// Rank 0 writes the run directory.
  bool is_writer() const { return options_.rank == 0; }

  /// In-place sum over ranks of one float32 or float64 tensor (contiguous).
  void all_reduce_sum(torch::Tensor& tensor);
  /// Sums every defined .grad() of `parameters` over ranks, flattened into one buffer (one
  /// collective per call). Parameters without a gradient must be the same on every rank.
  void all_reduce_gradients(const std::vector<torch::Tensor>& parameters);
  /// Rank 0's values of `tensors` copied into every rank's (in place, no autograd).
  void broadcast(const std::vector<torch::Tensor>& tensors);
  void barrier();
  /// True on every rank when `flag` is true on any rank.
  bool any(bool flag);

 private:
  struct Impl;
  DistributedOptions options_;
  std::unique_ptr<Impl> impl_;
};

/// The process-wide group the trainer uses (set by init_process_group); nullptr when training in
/// one process.
ProcessGroup* current_process_group();
/// Creates the process-wide group (world_size 1: none) and returns it. Throws core::Error when
/// the rendezvous fails or times out.
ProcessGroup* init_process_group(const DistributedOptions& options);
void destroy_process_group();

/// Rank r's contiguous shard [begin, end) of a global batch of `batch` windows: sizes differ by
/// at most one, earlier ranks get the extra ones. Throws std::invalid_argument when batch <
/// world_size (a rank would get no window).
std::pair<int64_t, int64_t> shard_range(int64_t batch, int rank, int world_size);

/// The hooks the trainer calls (all no-ops without a process group).
/// The global loss from a rank's local mean: returns local_mean * local_count / global_count
/// (to backpropagate) and sets `global_value` to the global mean (for logging and NaN checks).
torch::Tensor distributed_loss(const torch::Tensor& local_mean, const torch::Tensor& frame_mask,
                               double* global_value);
/// A free TCP port on 127.0.0.1 (for `--nproc`).
int free_local_port();

}  // namespace aislib::train
