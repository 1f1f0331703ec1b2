#pragma once

// data::Dataset: one class per format on disk (Human3.6M's plain labels, TotalCapture's raw
// files, ...), each turning an index into a RawSample. The options every format shares live here,
// so that train and eval commands declare one `data.*` section whatever the format.

#include <memory>
#include <string>
#include <vector>

#include "core/enum_names.h"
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

/// The formats on disk.
enum class DatasetFormat {
  /// mvpose's plain label format (data/README.md): Human3.6M converted, and what `mvpose synth`
  /// writes. "h36m" is its old name, still read.
  kPlain,
  /// TotalCapture's raw files.
  kTotalCapture,
};
constexpr core::EnumName<DatasetFormat> kDatasetFormatNames[] = {
    {DatasetFormat::kPlain, "plain"},
    {DatasetFormat::kPlain, "h36m"},
    {DatasetFormat::kTotalCapture, "totalcapture"}};
constexpr const auto& enum_names(DatasetFormat) { return kDatasetFormatNames; }

struct DatasetOptions {
  DatasetFormat format = DatasetFormat::kPlain;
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

  template <typename Binder>
  void bind(Binder& b) {
    b("format", format, "dataset format: plain (data/README.md; also read as h36m) | totalcapture");
    b("root", root, "dataset root folder (data/README.md)");
    b("subjects", subjects, "subjects; empty: all");
    b("actions", actions, "actions ('Directions' or 'Directions-1', 'acting1'); empty: all");
    b("cameras", cameras, "camera names in view order; empty: h36m all, totalcapture 1,3,5,7");
    b("stride", stride, "use every stride-th frame");
    b("undistorted_images", undistorted_images,
      "h36m: read imageSequence-undistorted (distortion treated as zero)");
    b("drop_damaged", drop_damaged,
      "h36m: drop S9 Greeting-2, SittingDown-2, Waiting-1 (damaged labels)");
    b("bbox_margin", bbox_margin,
      "totalcapture: box from projected joints grows by this fraction per side");
  }
  /// Throws mvpose::Error naming the key (relative to data.*) when a value is out of range.
  void check() const;
};

/// The dataset class for options.format.
std::unique_ptr<Dataset> make_dataset(const DatasetOptions& options);

/// Splits "Directions-1" into ("Directions", 1) and "acting1" into ("acting", 1); a name without a
/// trial number gives trial 0.
std::pair<std::string, int> split_action_trial(const std::string& action);

/// True when `action` (e.g. "Directions-1") is selected by `selection` (entries "Directions" or
/// "Directions-1"); an empty selection selects everything.
bool action_selected(const std::vector<std::string>& selection, const std::string& action);

}  // namespace mvpose::data
