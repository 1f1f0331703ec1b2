#pragma once

// Reading back the result files `mvpose eval --json` writes (results.h), so that tables of
// several methods evaluated apart are drawn by the same results_markdown as a single evaluation.

#include <string>
#include <vector>

#include "train/results.h"

namespace mvpose::train {

/// The results of a file written by write_results_json; throws mvpose::Error naming the file and
/// the missing or malformed entry.
std::vector<Results> read_results_json(const std::string& path);

/// "actions", "split_actions", "splits", "cameras", "joints"; throws mvpose::Error listing them
/// otherwise.
TableLayout table_layout_from(const std::string& name);
/// "mpjpe", "mpjpe_root_relative", "mpjpe_2d", "mpjpe_2d_visible", "mpjpe_2d_hidden".
TableMetric table_metric_from(const std::string& name);

}  // namespace mvpose::train
