#pragma once

// Reading back the result files `mvpose eval --json` writes (results.h), so that tables of
// several methods evaluated apart are drawn by the same results_markdown as a single evaluation.

#include <string>
#include <vector>

#include "eval/results.h"

namespace mvpose::eval {

/// The results of a file written by write_results_json; throws mvpose::Error naming the file and
/// the missing or malformed entry.
std::vector<Results> read_results_json(const std::string& path);

}  // namespace mvpose::eval
