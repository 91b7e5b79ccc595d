#include "aislib/core/threads.h"

#include <ATen/Parallel.h>
#include <dlfcn.h>
#include <sched.h>

#include <cstdlib>
#include <thread>

namespace aislib::core {

int default_threads() {
  if (const char* env = std::getenv("OMP_NUM_THREADS")) {
    const int n = std::atoi(env);
    if (n > 0) return n;
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0) return CPU_COUNT(&set);
  const unsigned hw = std::thread::hardware_concurrency();
  return hw > 0 ? static_cast<int>(hw) : 1;
}

int use_threads(int requested) {
  const int n = requested > 0 ? requested : default_threads();
  at::set_num_threads(n);
  // aislib splits its GEMMs over torch's threads itself; OpenBLAS's own threads would only
  // oversubscribe the cores (as if OPENBLAS_NUM_THREADS=1). Looked up at run time: another
  // BLAS may be behind libblas.so.3.
  using SetThreads = void (*)(int);
  if (auto* set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) {
    set(1);
  }
  return n;
}

}  // namespace aislib::core
