#pragma once
// How many intra-op threads torch (and aislib's own parallel loops) use.

#include <cstddef>
#include <functional>

namespace aislib::core {

/// The thread count that "0 = all cores" means: $OMP_NUM_THREADS when it is set to a positive
/// number, else every core this process may run on. (torch's own default is not used: on some
/// virtual machines it sees one core of two.)
int default_threads();

/// Sets torch's intra-op threads: `requested` when > 0, else default_threads(). Returns the count.
int use_threads(int requested);

/// Runs fn(i) for every i in [0, count) on `num_threads` plain threads (<= 0: default_threads()),
/// each taking the next index; for coarse work such as reading one file per index. Every index
/// runs even if one throws; the first exception is rethrown after all threads have joined.
void parallel_for(size_t count, int num_threads, const std::function<void(size_t)>& fn);

}  // namespace aislib::core
