#pragma once
// How many intra-op threads torch (and aislib's own parallel loops) use.

namespace aislib::core {

/// The thread count that "0 = all cores" means: $OMP_NUM_THREADS when it is set to a positive
/// number, else every core this process may run on. (torch's own default is not used: on some
/// virtual machines it sees one core of two.)
int default_threads();

/// Sets torch's intra-op threads: `requested` when > 0, else default_threads(). Returns the count.
int use_threads(int requested);

}  // namespace aislib::core
