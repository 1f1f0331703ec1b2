#pragma once

// data::Dataset: one class per format on disk (Human3.6M's plain labels, TotalCapture's raw
// files, ...), each turning an index into a RawSample. The options every format shares live here,
// so that train and eval commands declare one `data.*` section whatever the format.

#include <memory>
#include <string>
#include <vector>

#include "core/config.h"
#include "data/joints.h"
#include "data/sample.h"

namespace mvpose::data {

class Dataset {
 public:
  virtual ~Dataset() = default;
  virtual size_t size() const = 0;
  /// The index-th sample (0 <= index < size()); throws mvpose::Error for bad labels.
  virtual RawSample get(size_t index) const = 0;
  /// The joint set of joints_3d.
  virtual const JointSet& joints() const = 0;
  /// Number of views of every sample.
  virtual int views() const = 0;
};

struct DatasetOptions {
  /// "h36m" (the plain label format, data/README.md) or "totalcapture" (raw files).
  std::string format = "h36m";
  /// Dataset root folder.
  std::string root;
  /// Subjects to use; empty: all subjects of the dataset.
  std::vector<std::string> subjects;
  /// Actions to use: "Directions" (all trials) or "Directions-1" (one trial); empty: all.
  std::vector<std::string> actions;
  /// Camera names in view order; empty: the format's default (h36m: all, totalcapture: 1,3,5,7).
  std::vector<std::string> cameras;
  /// Every stride-th frame is used.
  int stride = 1;
  /// h36m: read processed/.../imageSequence-undistorted (distortion treated as zero).
  bool undistorted_images = false;
  /// h36m: drop S9 Greeting-2, SittingDown-2 and Waiting-1, whose labels are damaged.
  bool drop_damaged = true;
  /// totalcapture: the box from projected joints grows by this fraction of its size on each side.
  double bbox_margin = 0.15;

  /// Throws mvpose::Error naming the key when a value is out of range.
  void check(const std::string& prefix = "data") const;
};

void declare_dataset_options(core::Schema& schema, const std::string& prefix = "data");
DatasetOptions dataset_options_from(const core::Config& config, const std::string& prefix = "data");

/// The dataset class for options.format.
std::unique_ptr<Dataset> make_dataset(const DatasetOptions& options);

/// Splits "Directions-1" into ("Directions", 1) and "acting1" into ("acting", 1); a name without a
/// trial number gives trial 0.
std::pair<std::string, int> split_action_trial(const std::string& action);

/// True when `action` (e.g. "Directions-1") is selected by `selection` (entries "Directions" or
/// "Directions-1"); an empty selection selects everything.
bool action_selected(const std::vector<std::string>& selection, const std::string& action);

}  // namespace mvpose::data
