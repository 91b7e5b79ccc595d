#pragma once
// A paper's claims, checked on an experiment's table: paired comparisons of per-sequence STL1
// over seeds x held-out sequences, with a bootstrap 95 % interval of the mean difference.
//
//   experiment:
//     claims:
//       ais_best:                          # a name
//         text: AIS has the best STL1      # the paper's words
//         better: [ais]                    # rows that should have the lower STL1 ...
//         than: [direct, interp_only]      # ... than each of these rows
//         sets: [algo, rand, prod]         # default: every set of the table
//
// For one pair (a, b) on one set, d[s][i] = STL1(a, seed s, sequence i) - STL1(b, seed s,
// sequence i); a row with one entry (a classical baseline) is paired with every seed. The
// interval resamples seeds and sequences independently (two-level bootstrap), so it reflects both
// the training noise and the sample of held-out data. Verdict: "reproduced" when the interval
// lies below 0, "not reproduced" when it lies above 0, "undecided" when it contains 0. A claim
// holds on a set when all its pairs are reproduced; it fails when one is not reproduced.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "aislib/config/reader.h"

namespace aislib::train {

struct Claim {
  std::string name;
  std::string text;
  std::vector<std::string> better;
  std::vector<std::string> than;
  std::vector<std::string> sets;  ///< empty: every set of the table
};

/// Reads experiment.claims (a mapping of named claims); issues go to the section.
std::vector<Claim> read_claims(config::Section claims);

struct PairComparison {
  std::string better, than, set;
  double mean_difference = 0;  ///< mean of d over seeds x sequences (negative: `better` is better)
  double low = 0, high = 0;    ///< bootstrap 95 % interval of the mean
  int64_t seeds = 0, sequences = 0;
  std::string verdict;         ///< reproduced | not reproduced | undecided
};

struct ClaimResult {
  Claim claim;
  std::vector<PairComparison> pairs;
  std::map<std::string, std::string> verdict;  ///< per set
};

/// Per-sequence STL1 of one row on one set: [seed][sequence].
using SeedSequenceScores = std::vector<std::vector<double>>;

/// The comparison of one pair. Throws std::invalid_argument when the rows have different numbers
/// of sequences. `seed` fixes the bootstrap's draws; `resamples` of them.
PairComparison compare_pair(const SeedSequenceScores& better, const SeedSequenceScores& than,
                            uint64_t seed = 0, int64_t resamples = 4000);

/// "reproduced" / "not reproduced" / "undecided" from an interval.
std::string verdict_of(double low, double high);

}  // namespace aislib::train
