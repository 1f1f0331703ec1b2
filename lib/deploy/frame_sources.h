#pragma once

// Synchronised recordings of a rig: one video file or one folder of images per camera, read frame
// by frame. Frame i of every camera is taken to be the same instant; the sources must hold the
// same number of frames (and videos the same rate), or the recording is refused with each
// source's count, since pairing frames of unsynchronised cameras gives wrong 3D silently.

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace mvpose::deploy {

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// Frames in the source: a video's count as its container states it, a folder's images.
  virtual int64_t frames() const = 0;
  /// Frames per second: a video's rate; 0 for a folder (it has none).
  virtual double fps() const = 0;
  /// Frame `index` (0-based) as 8-bit BGR into `image`; the indices of successive calls must
  /// increase. Returns false with the reason in `why` when that frame cannot be decoded (a
  /// corrupt or truncated image, a damaged stretch of video).
  virtual bool read(int64_t index, cv::Mat* image, std::string* why) = 0;
  /// The video file or folder.
  const std::string& name() const { return name_; }

 protected:
  explicit FrameSource(std::string name) : name_(std::move(name)) {}

 private:
  std::string name_;
};

/// A video OpenCV's VideoCapture decodes (FFmpeg: mp4, avi, mov, mkv, ...); throws mvpose::Error
/// naming the file when it cannot be opened or states no frame count.
std::unique_ptr<FrameSource> open_video(const std::string& path);

/// A folder of images (png, jpg, jpeg, bmp, tif, tiff; other files are ignored), in natural
/// order of their names (frame2 before frame10); throws mvpose::Error naming the folder when it
/// is missing or holds no image.
std::unique_ptr<FrameSource> open_image_folder(const std::string& path);

/// The image files of `folder` in natural order, as open_image_folder reads them.
std::vector<std::string> list_images(const std::string& folder);

/// Which frames to predict: start, start + step, ..., `frames` of them (0: to the end).
struct FrameRange {
  int64_t start = 0;
  int64_t frames = 0;
  int64_t step = 1;
  /// The indices within a recording of `available` frames; throws mvpose::Error when start is
  /// past the end, or start or step is out of range.
  std::vector<int64_t> indices(int64_t available) const;
};

/// Throws mvpose::Error listing every source's frame count (and rate) unless they agree: the same
/// count, and for videos the same rate to 0.1%.
void check_synchronised(const std::vector<std::unique_ptr<FrameSource>>& sources);

}  // namespace mvpose::deploy
