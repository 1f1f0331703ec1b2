#pragma once

// Confidence intervals for the tables' means. Frames of one sequence are not independent (a
// subject performing an action for minutes gives thousands of nearly equal errors), so the unit
// resampled is the sequence, subject x action, as MetricBreakdown::per_sequence records it: a
// table mean is a mean over frames, and so is each resampled one, every drawn sequence weighted
// by its number of errors.

#include <cstdint>
#include <optional>
#include <vector>

#include "eval/results.h"

namespace mvpose::eval {

struct BootstrapInterval {
  double low = 0.0, high = 0.0;
  /// Sequences with at least one finite error: the ones resampled.
  size_t sequences = 0;
};

/// The percentile interval at `level` (0.95: the 2.5th and 97.5th percentiles, interpolated
/// linearly between order statistics) of the frame-weighted mean of `sequences` drawn with
/// replacement `resamples` times; deterministic in `seed`. std::nullopt with fewer than two
/// sequences that have finite errors (one sequence says nothing about the spread between them).
std::optional<BootstrapInterval> bootstrap_interval(const std::vector<ErrorStat>& sequences,
                                                    double level, int64_t resamples, uint64_t seed);

}  // namespace mvpose::eval
