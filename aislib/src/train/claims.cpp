#include "aislib/train/claims.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "aislib/schedules/rng.h"

namespace aislib::train {

std::vector<Claim> read_claims(config::Section claims) {
  std::vector<Claim> out;
  for (const auto& name : claims.keys()) {
    auto c = claims.section(name);
    Claim claim;
    claim.name = name;
    claim.text = c.string("text", name);
    claim.better = c.strings("better", {});
    claim.than = c.strings("than", {});
    claim.sets = c.strings("sets", {});
    if (claim.better.empty()) c.report("better", "a claim needs at least one row that should be better");
    if (claim.than.empty()) c.report("than", "a claim needs at least one row to compare with");
    c.finish();
    out.push_back(std::move(claim));
  }
  claims.finish();
  return out;
}

std::string verdict_of(double low, double high) {
  if (high < 0) return "reproduced";
  if (low > 0) return "not reproduced";
  return "undecided";
}

PairComparison compare_pair(const SeedSequenceScores& better, const SeedSequenceScores& than, uint64_t seed,
                            int64_t resamples) {
  if (better.empty() || than.empty()) throw std::invalid_argument("compare_pair: a row has no scores");
  const size_t seeds = std::max(better.size(), than.size());
  const size_t m = better.front().size();
  auto at = [](const SeedSequenceScores& rows, size_t s) -> const std::vector<double>& {
    return rows.size() == 1 ? rows.front() : rows.at(s);  // one entry: a baseline, for every seed
  };
  if ((better.size() != 1 && better.size() != seeds) || (than.size() != 1 && than.size() != seeds)) {
    throw std::invalid_argument("compare_pair: the rows have " + std::to_string(better.size()) + " and " +
                                std::to_string(than.size()) + " seeds");
  }
  std::vector<std::vector<double>> d(seeds, std::vector<double>(m));
  double total = 0;
  for (size_t s = 0; s < seeds; ++s) {
    const auto &a = at(better, s), &b = at(than, s);
    if (a.size() != m || b.size() != m) {
      throw std::invalid_argument("compare_pair: the rows have " + std::to_string(a.size()) + " and " +
                                  std::to_string(b.size()) + " sequences");
    }
    for (size_t i = 0; i < m; ++i) total += d[s][i] = a[i] - b[i];
  }
  PairComparison out;
  out.seeds = static_cast<int64_t>(seeds);
  out.sequences = static_cast<int64_t>(m);
  out.mean_difference = total / static_cast<double>(seeds * m);
  schedules::Rng rng(schedules::derive_seed(seed, 0xC1A1));
  std::vector<double> means;
  means.reserve(static_cast<size_t>(resamples));
  std::vector<size_t> pick_seed(seeds), pick_seq(m);
  for (int64_t r = 0; r < resamples; ++r) {
    for (auto& s : pick_seed) s = static_cast<size_t>(schedules::uniform_int(rng, 0, static_cast<int64_t>(seeds) - 1));
    for (auto& i : pick_seq) i = static_cast<size_t>(schedules::uniform_int(rng, 0, static_cast<int64_t>(m) - 1));
    double sum = 0;
    for (size_t s : pick_seed) {
      for (size_t i : pick_seq) sum += d[s][i];
    }
    means.push_back(sum / static_cast<double>(seeds * m));
  }
  std::sort(means.begin(), means.end());
  auto quantile = [&](double q) {
    const double pos = q * static_cast<double>(means.size() - 1);
    const size_t lo = static_cast<size_t>(std::floor(pos));
    const size_t hi = std::min(lo + 1, means.size() - 1);
    return means[lo] + (pos - static_cast<double>(lo)) * (means[hi] - means[lo]);
  };
  out.low = quantile(0.025);
  out.high = quantile(0.975);
  out.verdict = verdict_of(out.low, out.high);
  return out;
}

}  // namespace aislib::train
