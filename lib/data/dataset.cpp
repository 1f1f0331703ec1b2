#include "data/dataset.h"

#include <algorithm>
#include <cctype>

#include "core/error.h"
#include "data/plain_format.h"
#include "data/totalcapture_dataset.h"

namespace mvpose::data {

void DatasetOptions::check() const {
  if (root.empty()) throw Error("root is empty: set it to the dataset folder");
  if (stride < 1) throw Error("stride must be >= 1, got " + std::to_string(stride));
  if (!(bbox_margin >= 0.0))
    throw Error("bbox_margin must be >= 0, got " + std::to_string(bbox_margin));
  require_distinct(subjects, "subjects");
  require_distinct(cameras, "cameras");
}

std::unique_ptr<Dataset> make_dataset(const DatasetOptions& options) {
  options.check();
  if (options.format == DatasetFormat::kPlain) return std::make_unique<PlainDataset>(options);
  return std::make_unique<TotalCaptureDataset>(options);
}

std::pair<std::string, int> split_action_trial(const std::string& action) {
  size_t end = action.size();
  while (end > 0 && std::isdigit(static_cast<unsigned char>(action[end - 1]))) --end;
  if (end == action.size() || end == 0) return {action, 0};
  const int trial = std::stoi(action.substr(end));
  std::string name = action.substr(0, end);
  if (!name.empty() && name.back() == '-') name.pop_back();
  return {name, trial};
}

bool action_selected(const std::vector<std::string>& selection, const std::string& action) {
  if (selection.empty()) return true;
  const std::string base = split_action_trial(action).first;
  return std::any_of(selection.begin(), selection.end(),
                     [&](const std::string& s) { return s == action || s == base; });
}

}  // namespace mvpose::data
