#pragma once

// TotalCapture read from its raw files: `calibration.cal` (one for the studio) and the Vicon
// `gt_skel_gbl_pos.txt` of each sequence, with frames extracted from the videos by
// `mvpose prepare totalcapture`. Layout (data/README.md, "TotalCapture"):
//   <root>/calibration.cal
//   <root>/<subject>/<sequence>/gt_skel_gbl_pos.txt       e.g. s1/acting1/gt_skel_gbl_pos.txt
//   <root>/frames/<subject>/<sequence>/cam<k>/<frame>.jpg  frame = %06d, 0-based line of the GT
// Units: calibration in metres, GT in inches; both become millimetres here.

#include <string>
#include <vector>

#include "data/dataset.h"
#include "geometry/camera.h"

namespace mvpose::data {

/// Reads calibration.cal; cameras are named "1".."N" in file order. Errors name file and line.
geometry::Rig read_totalcapture_calibration(const std::string& path);

/// One Vicon sequence: the 21 header joint names and per frame [3, 21] positions in mm.
struct TotalCaptureSkeleton {
  std::vector<std::string> joint_names;
  std::vector<Eigen::Matrix3Xd> frames;
};
/// Reads gt_skel_gbl_pos.txt (inches -> mm). Errors name file and line.
TotalCaptureSkeleton read_totalcapture_skeleton(const std::string& path);

/// What extract_totalcapture_frames did.
struct FrameExtraction {
  size_t videos = 0;
  size_t frames = 0;
};

/// Extracts the frames of every video named TC_<subject>_<sequence>_cam<k>.(mp4|avi|mov) under
/// `videos_dir` (searched recursively) to <out_root>/frames/<subject>/<sequence>/cam<k>/%06d.jpg,
/// subject in lower case, keeping every stride-th frame under its original 0-based number.
/// Throws mvpose::Error naming a video OpenCV cannot open or decode.
FrameExtraction extract_totalcapture_frames(const std::string& videos_dir,
                                            const std::string& out_root, int stride = 1);

class TotalCaptureDataset : public Dataset {
 public:
  explicit TotalCaptureDataset(const DatasetOptions& options);

  size_t size() const override { return items_.size(); }
  RawSample get(size_t index) const override;
  const JointSet& joints() const override { return totalcapture16(); }
  int views() const override { return static_cast<int>(cameras_.size()); }

 private:
  struct Sequence {
    std::string subject, name, gt_path;
    std::vector<Eigen::Matrix3Xd> joints;  // per frame [3, 16] mm
    // Per selected camera, per frame: whether its image was extracted; empty for a camera whose
    // frame folder does not exist (its images are looked for when read, and a missing one is an
    // error naming it).
    std::vector<std::vector<bool>> extracted;
  };
  struct Item {
    size_t sequence;
    int frame;
  };
  /// Lists which frames of the sequence each selected camera's folder holds an image of.
  void list_extracted_frames(Sequence& sequence) const;
  /// Whether camera `c` sees the person in frame `f`, and that frame's image was extracted.
  bool view_valid(const Sequence& sequence, size_t c, int f, const Box& box) const;
  /// Adds the sequence's frames (every stride-th) that at least two selected cameras see in an
  /// extracted image; warns, naming the file, about frames a camera does not see or has no image
  /// of (missing views) and frames left out.
  void add_items_seen_by_two_cameras(const Sequence& sequence);

  DatasetOptions options_;
  std::vector<geometry::Camera> cameras_;  // selected, in view order
  std::vector<Sequence> sequences_;
  std::vector<Item> items_;
};

}  // namespace mvpose::data
