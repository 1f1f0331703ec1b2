#include "deploy/frame_sources.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "data/transforms.h"

namespace mvpose::deploy {
namespace {

namespace fs = std::filesystem;

class VideoSource : public FrameSource {
 public:
  explicit VideoSource(const std::string& path) : FrameSource(path), capture_(path) {
    if (!fs::is_regular_file(path)) throw Error(path + ": no such video file");
    if (!capture_.isOpened())
      throw Error(path + ": OpenCV cannot open this video (is FFmpeg support built in?)");
    frames_ = static_cast<int64_t>(std::llround(capture_.get(cv::CAP_PROP_FRAME_COUNT)));
    fps_ = capture_.get(cv::CAP_PROP_FPS);
    if (frames_ <= 0) throw Error(path + ": the video states no frame count");
  }

  int64_t frames() const override { return frames_; }
  double fps() const override { return fps_; }

  bool read(int64_t index, cv::Mat* image, std::string* why) override {
    if (index < next_)
      throw Error(name() + ": frame " + std::to_string(index) + " asked for after frame " +
                  std::to_string(next_ - 1) + " (frames are read in order)");
    if (lost_at_ >= 0) {
      *why =
          fmt::format("{}: frame {} cannot be read: the video could not be read from frame {} on",
                      name(), index, lost_at_);
      return false;
    }
    // Grabbing (no conversion to BGR) up to the frame keeps the count exact, where seeking by
    // CAP_PROP_POS_FRAMES lands on the nearest key frame with some codecs.
    for (; next_ <= index; ++next_)
      if (!capture_.grab()) return lost(index, why);
    if (!capture_.retrieve(*image) || image->empty()) {
      *why = fmt::format("{}: frame {} cannot be decoded", name(), index);
      return false;
    }
    return true;
  }

 private:
  // A grab that fails leaves the capture at a frame nobody knows (a backend may have skipped the
  // bad packet or stopped): every later frame is refused rather than delivered under the wrong
  // number, which would pair it with other cameras' frames of another time.
  bool lost(int64_t index, std::string* why) {
    lost_at_ = next_;
    *why = fmt::format("{}: frame {} cannot be decoded", name(), index);
    return false;
  }

  cv::VideoCapture capture_;
  int64_t frames_ = 0;
  double fps_ = 0.0;
  int64_t next_ = 0;      // the frame the capture delivers next
  int64_t lost_at_ = -1;  // the frame a grab failed at (-1: none)
};

class FolderSource : public FrameSource {
 public:
  explicit FolderSource(const std::string& path) : FrameSource(path), files_(list_images(path)) {}

  int64_t frames() const override { return static_cast<int64_t>(files_.size()); }
  double fps() const override { return 0.0; }

  bool read(int64_t index, cv::Mat* image, std::string* why) override {
    try {
      *image = data::read_image(files_.at(static_cast<size_t>(index)));
      return true;
    } catch (const Error& error) {
      *why = error.what();
      return false;
    }
  }

 private:
  std::vector<std::string> files_;
};

bool is_image_file(const fs::path& path) {
  std::string extension = path.extension().string();
  for (auto& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* known : {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"})
    if (extension == known) return true;
  return false;
}

// Natural order: runs of digits compare as numbers, so frame2 comes before frame10 whether or not
// the names are zero-padded; equal numbers with different padding fall back to the text.
bool natural_less(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i]));
    const bool db = std::isdigit(static_cast<unsigned char>(b[j]));
    if (da && db) {
      size_t ei = i, ej = j;
      while (ei < a.size() && std::isdigit(static_cast<unsigned char>(a[ei]))) ++ei;
      while (ej < b.size() && std::isdigit(static_cast<unsigned char>(b[ej]))) ++ej;
      // Compare the digit runs without their leading zeros: first by length, then by text.
      size_t si = i, sj = j;
      while (si + 1 < ei && a[si] == '0') ++si;
      while (sj + 1 < ej && b[sj] == '0') ++sj;
      if (ei - si != ej - sj) return ei - si < ej - sj;
      const int order = a.compare(si, ei - si, b, sj, ej - sj);
      if (order != 0) return order < 0;
      i = ei;
      j = ej;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  if (a.size() - i != b.size() - j) return a.size() - i < b.size() - j;
  return a < b;
}

}  // namespace

std::unique_ptr<FrameSource> open_video(const std::string& path) {
  return std::make_unique<VideoSource>(path);
}

std::unique_ptr<FrameSource> open_image_folder(const std::string& path) {
  return std::make_unique<FolderSource>(path);
}

std::vector<std::string> list_images(const std::string& folder) {
  if (!fs::is_directory(folder)) throw Error(folder + ": no such folder of images");
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder))
    if (entry.is_regular_file() && is_image_file(entry.path()))
      names.push_back(entry.path().filename().string());
  if (names.empty())
    throw Error(folder + ": holds no image (png, jpg, jpeg, bmp, tif or tiff files)");
  std::sort(names.begin(), names.end(), natural_less);
  for (auto& name : names) name = (fs::path(folder) / name).string();
  return names;
}

std::vector<int64_t> FrameRange::indices(int64_t available) const {
  if (start < 0) throw Error("--start must be >= 0, got " + std::to_string(start));
  if (step < 1) throw Error("--step must be >= 1, got " + std::to_string(step));
  if (frames < 0)
    throw Error("--frames must be >= 0 (0: to the end), got " + std::to_string(frames));
  if (start >= available)
    throw Error(fmt::format("--start {} is past the end: the recording has {} frames (0 to {})",
                            start, available, available - 1));
  std::vector<int64_t> out;
  for (int64_t i = start; i < available && (frames == 0 || int64_t(out.size()) < frames); i += step)
    out.push_back(i);
  return out;
}

void check_synchronised(const std::vector<std::unique_ptr<FrameSource>>& sources) {
  bool agree = true;
  for (const auto& source : sources) {
    agree = agree && source->frames() == sources.front()->frames();
    const double a = source->fps(), b = sources.front()->fps();
    agree = agree && std::abs(a - b) <= 1e-3 * std::max(a, b);
  }
  if (agree) return;
  std::string listing;
  for (const auto& source : sources) {
    listing += fmt::format("\n  {}: {} frames", source->name(), source->frames());
    if (source->fps() > 0) listing += fmt::format(" at {:g} frames/s", source->fps());
  }
  throw Error(
      "the cameras' recordings differ in length or frame rate, so their frames cannot be "
      "paired (trim them to the same synchronised span):" +
      listing);
}

}  // namespace mvpose::deploy
