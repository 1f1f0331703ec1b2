#include "eval/bootstrap.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/random.h"

namespace mvpose::eval {
namespace {

// Linear interpolation between the order statistics of `sorted` at quantile q (numpy's default).
double quantile(const std::vector<double>& sorted, double q) {
  const double position = q * static_cast<double>(sorted.size() - 1);
  const auto below = static_cast<size_t>(std::floor(position));
  const size_t above = std::min(below + 1, sorted.size() - 1);
  const double fraction = position - static_cast<double>(below);
  return sorted[below] + fraction * (sorted[above] - sorted[below]);
}

}  // namespace

std::optional<BootstrapInterval> bootstrap_interval(const std::vector<ErrorStat>& sequences,
                                                    double level, int64_t resamples,
                                                    uint64_t seed) {
  if (!(level > 0.0 && level < 1.0))
    throw Error("bootstrap: the interval's level must be in (0, 1), got " + std::to_string(level));
  if (resamples < 10)
    throw Error("bootstrap: at least 10 resamples, got " + std::to_string(resamples));
  std::vector<double> sums, counts;  // per sequence: sum of its errors, their number
  for (const ErrorStat& s : sequences) {
    if (s.count <= 0 || !std::isfinite(s.mean)) continue;
    sums.push_back(s.mean * static_cast<double>(s.count));
    counts.push_back(static_cast<double>(s.count));
  }
  const auto n = static_cast<int64_t>(sums.size());
  if (n < 2) return std::nullopt;
  core::Random random(seed);
  std::vector<double> means(static_cast<size_t>(resamples));
  for (auto& mean : means) {
    double sum = 0.0, count = 0.0;
    for (int64_t i = 0; i < n; ++i) {
      const auto drawn = static_cast<size_t>(random.integer(0, n - 1));
      sum += sums[drawn];
      count += counts[drawn];
    }
    mean = sum / count;
  }
  std::sort(means.begin(), means.end());
  const double tail = (1.0 - level) / 2.0;
  return BootstrapInterval{quantile(means, tail), quantile(means, 1.0 - tail),
                           static_cast<size_t>(n)};
}

}  // namespace mvpose::eval
