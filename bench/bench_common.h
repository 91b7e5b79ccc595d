#pragma once
// Shared by the bench programs: timing, the analytic FLOP count of the AIS-BiLSTM, the measured
// fp32 GEMM peak, peak RSS and the one-line machine-readable output format
//   BENCH <name> value=<v> unit=<u> [key=value ...]

#include <fmt/format.h>
#include <sys/resource.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <string>
#include <vector>

#include "aislib/models/precision.h"
#include "aislib/models/threaded_gemm.h"

namespace bench {

inline double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// Process CPU time (all threads), seconds.
inline double cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? 0.0 : (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]));
}

/// One figure: "BENCH name value=... unit=... extra".
inline void report(const std::string& name, double value, const std::string& unit,
                   const std::string& extra = "") {
  std::printf("BENCH %s value=%.6g unit=%s%s%s\n", name.c_str(), value, unit.c_str(),
              extra.empty() ? "" : " ", extra.c_str());
  std::fflush(stdout);
}

/// The 1-minute load average (the machine is shared: every figure is reported with it).
inline double load_average() {
  std::ifstream in("/proc/loadavg");
  double l = -1;
  in >> l;
  return l;
}

/// Peak resident set size of this process so far, MiB.
inline double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

/// Minor page faults of this process so far (fresh pages the allocator handed out or took back).
inline double minor_faults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_minflt);
}

/// Forward FLOPs of the AIS-BiLSTM (multiply-add = 2 FLOPs, GEMMs only): per direction and layer
/// the input projection 2·T·I_l·4H (I_0 = D+1, I_l = 2H) and the recurrence 2·T·H·4H; the head's
/// three MLPs 3·(2·T·2H·W + 2·T·W·D), with T = B·N frames.
struct Flops {
  double forward = 0;      ///< all GEMMs of the forward pass
  double first_input = 0;  ///< the first layer's input projection (its dX is never needed)
  /// Backward = 2 × forward (dX and dW of every GEMM) minus the first layer's dX.
  double train_step() const { return 3 * forward - first_input; }
};

inline Flops ais_bilstm_flops(double b, double n, double d, double h, double layers, double w) {
  const double t = b * n;
  Flops f;
  for (int l = 0; l < static_cast<int>(layers); ++l) {
    const double in = l == 0 ? d + 1 : 2 * h;
    const double proj = 2 * (2 * t * in * 4 * h);
    if (l == 0) f.first_input = proj;
    f.forward += proj + 2 * (2 * t * h * 4 * h);
  }
  f.forward += 3 * (2 * t * 2 * h * w + 2 * t * w * d);
  return f;
}

/// The fp32 GEMM peak of this machine with torch's current threads, in GFLOP/s: the best of
/// `reps` square products of size n, each taken both as one torch::mm (one BLAS call, so one
/// core here, where OpenBLAS is single-threaded) and as models::threaded_mm (rows split over
/// torch's threads, as the library's own GEMMs are). The larger of the two is the peak, so a step
/// that uses every core is not measured against one core's peak.
struct GemmPeak {
  double torch_mm = 0, threaded = 0;  ///< in bf16 both hold oneDNN's bf16 GEMM rate
  double best() const { return std::max(torch_mm, threaded); }
};
inline GemmPeak gemm_peak_gflops(int64_t n = 2048, int reps = 6,
                                 aislib::models::Precision precision =
                                     aislib::models::Precision::kFp32) {
  auto a = torch::randn({n, n}), b = torch::randn({n, n}), c = torch::empty({n, n});
  GemmPeak peak;
  if (precision == aislib::models::Precision::kBf16) {
    // The bf16 peak: oneDNN's bf16 x bf16 -> f32 GEMM on operands already in bf16 (as the fp32
    // peak is BLAS on operands already in fp32), on torch's threads.
    std::vector<uint16_t> ab(static_cast<size_t>(n * n)), bb(static_cast<size_t>(n * n));
    aislib::models::round_to_bf16(a.data_ptr<float>(), ab.data(), n * n);
    aislib::models::round_to_bf16(b.data_ptr<float>(), bb.data(), n * n);
    auto run = [&] {
      aislib::models::gemm_bf16(false, false, n, n, n, 1.0f, ab.data(), n, bb.data(), n, 0.0f,
                                c.data_ptr<float>(), n);
    };
    run();  // warm-up
    for (int i = 0; i < reps; ++i) {
      const double t0 = now_s();
      run();
      peak.torch_mm = std::max(peak.torch_mm, 2.0 * n * n * n / (now_s() - t0) / 1e9);
    }
    peak.threaded = peak.torch_mm;
    return peak;
  }
  torch::mm_out(c, a, b);  // warm-up
  aislib::models::threaded_mm(a, b);
  for (int i = 0; i < reps; ++i) {
    double t0 = now_s();
    torch::mm_out(c, a, b);
    peak.torch_mm = std::max(peak.torch_mm, 2.0 * n * n * n / (now_s() - t0) / 1e9);
    t0 = now_s();
    c = aislib::models::threaded_mm(a, b);
    peak.threaded = std::max(peak.threaded, 2.0 * n * n * n / (now_s() - t0) / 1e9);
  }
  return peak;
}

}  // namespace bench
