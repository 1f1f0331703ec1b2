#include "data/dataset.h"

#include <algorithm>
#include <cctype>

#include "core/error.h"
#include "data/h36m_dataset.h"
#include "data/totalcapture_dataset.h"

namespace mvpose::data {

void DatasetOptions::check(const std::string& prefix) const {
  if (format != "h36m" && format != "totalcapture")
    throw Error(prefix + ".format: unknown format '" + format + "' (h36m|totalcapture)");
  if (root.empty()) throw Error(prefix + ".root is empty: set it to the dataset folder");
  if (stride < 1) throw Error(prefix + ".stride must be >= 1, got " + std::to_string(stride));
  if (!(bbox_margin >= 0.0))
    throw Error(prefix + ".bbox_margin must be >= 0, got " + std::to_string(bbox_margin));
  require_distinct(subjects, prefix + ".subjects");
  require_distinct(cameras, prefix + ".cameras");
}

void declare_dataset_options(core::Schema& schema, const std::string& prefix) {
  const DatasetOptions d;
  schema.add_string(prefix + ".format", d.format, "dataset format", {"h36m", "totalcapture"})
      .add_string(prefix + ".root", d.root, "dataset root folder (data/README.md)")
      .add_string_list(prefix + ".subjects", d.subjects, "subjects; empty: all")
      .add_string_list(prefix + ".actions", d.actions,
                       "actions ('Directions' or 'Directions-1', 'acting1'); empty: all")
      .add_string_list(prefix + ".cameras", d.cameras,
                       "camera names in view order; empty: h36m all, totalcapture 1,3,5,7")
      .add_int(prefix + ".stride", d.stride, "use every stride-th frame")
      .add_bool(prefix + ".undistorted_images", d.undistorted_images,
                "h36m: read imageSequence-undistorted (distortion treated as zero)")
      .add_bool(prefix + ".drop_damaged", d.drop_damaged,
                "h36m: drop S9 Greeting-2, SittingDown-2, Waiting-1 (damaged labels)")
      .add_float(prefix + ".bbox_margin", d.bbox_margin,
                 "totalcapture: box from projected joints grows by this fraction per side");
}

DatasetOptions dataset_options_from(const core::Config& config, const std::string& prefix) {
  DatasetOptions d;
  d.format = config.get_string(prefix + ".format");
  d.root = config.get_string(prefix + ".root");
  d.subjects = config.get_string_list(prefix + ".subjects");
  d.actions = config.get_string_list(prefix + ".actions");
  d.cameras = config.get_string_list(prefix + ".cameras");
  d.stride = static_cast<int>(config.get_int(prefix + ".stride"));
  d.undistorted_images = config.get_bool(prefix + ".undistorted_images");
  d.drop_damaged = config.get_bool(prefix + ".drop_damaged");
  d.bbox_margin = config.get_float(prefix + ".bbox_margin");
  d.check(prefix);
  return d;
}

std::unique_ptr<Dataset> make_dataset(const DatasetOptions& options) {
  options.check();
  if (options.format == "h36m") return std::make_unique<H36mDataset>(options);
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
