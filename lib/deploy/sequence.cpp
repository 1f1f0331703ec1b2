#include "deploy/sequence.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <torch/cuda.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/clock.h"
#include "core/device.h"
#include "core/error.h"
#include "core/io.h"
#include "core/json.h"
#include "core/logging.h"
#include "data/rig_import.h"
#include "data/transforms.h"
#include "data/visualize.h"
#include "deploy/foreground.h"
#include "deploy/motion_files.h"
#include "geometry/camera_tensors.h"

namespace mvpose::deploy {
namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The resolution each frame's foreground is found at (the longer side, pixels): every frame asks
// for it, and a box a 160th of the image off is as good a crop or test as an exact one.
constexpr int kForegroundSide = 160;

data::Box whole_image(const geometry::Camera& camera) {
  return {0.0, 0.0, camera.height - 1.0, camera.width - 1.0};
}

// pose: [J, 3] tensor -> [3, J]; non-finite joints stay NaN.
Eigen::Matrix3Xd to_matrix(const torch::Tensor& pose) {
  return geometry::to_eigen(pose).transpose();
}

// The mean of the finite columns; NaN when there are none.
Eigen::Vector3d finite_centroid(const Eigen::Matrix3Xd& points) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int count = 0;
  for (Eigen::Index j = 0; j < points.cols(); ++j)
    if (points.col(j).allFinite()) {
      sum += points.col(j);
      ++count;
    }
  return count ? Eigen::Vector3d(sum / count) : Eigen::Vector3d::Constant(kNaN);
}

double mean_of_finite(const std::vector<double>& values) {
  double sum = 0.0;
  int count = 0;
  for (const double value : values)
    if (std::isfinite(value)) {
      sum += value;
      ++count;
    }
  return count ? sum / count : kNaN;
}

// The result's 3D joints [3, J], those the DLT could not place at the centroid of the others, so
// that boxes and labels made from them stay finite.
Eigen::Matrix3Xd finite_pose(const FrameResult& result) {
  Eigen::Matrix3Xd pose = to_matrix(result.prediction.joints_3d);
  const Eigen::Vector3d centre = finite_centroid(pose);
  for (Eigen::Index j = 0; j < pose.cols(); ++j)
    if (!pose.col(j).allFinite()) pose.col(j) = centre;
  return pose;
}

double area(const data::Box& box) { return (box.bottom - box.top) * (box.right - box.left); }

// The area two boxes share (0 when either is empty).
double shared_area(const data::Box& a, const data::Box& b) {
  if (a.empty() || b.empty()) return 0.0;
  const double h = std::min(a.bottom, b.bottom) - std::max(a.top, b.top);
  const double w = std::min(a.right, b.right) - std::max(a.left, b.left);
  return h > 0 && w > 0 ? h * w : 0.0;
}

// Intersection over union of two boxes (0 when either is empty, 1 when both are).
double overlap(const data::Box& a, const data::Box& b) {
  if (a.empty() || b.empty()) return a.empty() && b.empty() ? 1.0 : 0.0;
  const double shared = shared_area(a, b);
  return shared / (area(a) + area(b) - shared);
}

int count_nonempty(const std::vector<data::Box>& boxes) {
  return static_cast<int>(
      std::count_if(boxes.begin(), boxes.end(), [](const data::Box& b) { return !b.empty(); }));
}

data::PipelineOptions without_augmentation(data::PipelineOptions options) {
  options.augment = false;
  return options;
}

int count_valid(const data::RawSample& raw) {
  return static_cast<int>(std::count_if(raw.views.begin(), raw.views.end(),
                                        [](const data::RawView& view) { return view.valid; }));
}

// `raw` with every view boxed around `points` [3, N] (data::box_around); a view whose box is
// empty is marked invalid. The labels become `pose` so that the pipeline points the crop camera of
// an invalid view at the person.
data::RawSample boxed_around(const data::RawSample& raw, const Eigen::Matrix3Xd& points,
                             double margin, const Eigen::Matrix3Xd& pose) {
  data::RawSample out = raw;
  out.joints_3d = pose;
  for (auto& view : out.views) {
    view.box = data::box_around(view.camera, points, margin);
    view.valid = !view.box.empty();
  }
  return out;
}

// The lap clock of the stages of sequence prediction: each lap adds the time since the previous
// one to the stage named.
class StageClock {
 public:
  explicit StageClock(bool cuda) : cuda_(cuda), last_(core::now_seconds()) {}
  void synchronise_cuda(bool cuda) { cuda_ = cuda; }
  void lap(const std::string& stage) {
    // CUDA runs asynchronously: without a synchronisation the time of a stage lands in the next.
    if (cuda_) torch::cuda::synchronize();
    const double now = core::now_seconds();
    times_.add(stage, now - last_);
    last_ = now;
  }
  const StageTimes& times() const { return times_; }

 private:
  bool cuda_;
  double last_;
  StageTimes times_;
};

// A file name for a camera name: letters, digits, '.', '-' and '_' kept, anything else '_'.
std::string file_safe(const std::string& name) {
  std::string out;
  for (const char c : name)
    out +=
        std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_' ? c : '_';
  return out.empty() ? std::string("camera") : out;
}

// One overlay video per camera, written under temporary names while the sequence runs and renamed
// into place by finish(); removed if the run fails before.
class OverlayVideos {
 public:
  OverlayVideos(const std::string& out_dir, const std::vector<geometry::Camera>& cameras,
                double fps, const data::JointSet* skeleton)
      : skeleton_(skeleton) {
    std::map<std::string, int> taken;
    for (const auto& camera : cameras) {
      std::string stem = "overlay_" + file_safe(camera.name);
      // Two names that sanitise alike ("a b", "a_b") must not share a file.
      if (taken[stem]++) stem += "_" + std::to_string(taken[stem]);
      final_.push_back(out_dir + "/" + stem + ".avi");
      // The temporary name keeps the extension: OpenCV chooses the container by it.
      temporary_.push_back(out_dir + "/" + stem + ".tmp." + std::to_string(::getpid()) + ".avi");
      writers_.emplace_back(temporary_.back(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                            fps > 0 ? fps : 10.0, cv::Size(camera.width, camera.height));
      if (!writers_.back().isOpened())
        throw Error(temporary_.back() + ": OpenCV cannot write an MJPG video here");
    }
  }
  ~OverlayVideos() {
    if (finished_) return;
    for (auto& writer : writers_) writer.release();
    for (const auto& path : temporary_) fs::remove(path);
  }
  OverlayVideos(const OverlayVideos&) = delete;
  OverlayVideos& operator=(const OverlayVideos&) = delete;

  void write(std::vector<cv::Mat>& images, const FrameResult& result,
             const std::vector<geometry::Camera>& cameras) {
    for (size_t v = 0; v < writers_.size(); ++v) {
      cv::Mat image = images[v].empty() ? cv::Mat(cameras[v].height, cameras[v].width, CV_8UC3,
                                                  cv::Scalar::all(0))
                                        : images[v];
      draw(image, result, v, cameras[v]);
      writers_[v].write(image);
    }
  }

  void finish() {
    for (auto& writer : writers_) writer.release();
    for (size_t v = 0; v < final_.size(); ++v) core::rename_durably(temporary_[v], final_[v]);
    finished_ = true;
  }

 private:
  // The box (grey), the 3D joints reprojected (orange bones) and the view's detections (green).
  void draw(cv::Mat& image, const FrameResult& result, size_t v,
            const geometry::Camera& camera) const {
    const int thickness = std::max(1, image.cols / 400);
    std::string text = fmt::format("frame {} {}", result.frame, core::enum_name(result.status));
    if (result.status != FrameStatus::kSkipped) {
      const data::Box& box = result.boxes[v];
      if (!box.empty())
        cv::rectangle(image, cv::Point2d(box.left, box.top), cv::Point2d(box.right, box.bottom),
                      cv::Scalar(160, 160, 160), thickness);
      const torch::Tensor reprojected =
          geometry::to_tensor(camera.project(to_matrix(result.prediction.joints_3d), true)).t();
      data::draw_skeleton(image, reprojected, skeleton_, cv::Scalar(0, 140, 255),
                          cv::Scalar(0, 140, 255));
      if (!box.empty())
        data::draw_skeleton(image, result.prediction.joints_2d_image[v], nullptr,
                            cv::Scalar(0, 255, 0), cv::Scalar(0, 255, 0));
      if (std::isfinite(result.reprojection_px[v]))
        text += fmt::format("  {:.1f} px", result.reprojection_px[v]);
    }
    const double scale = std::max(0.4, image.cols / 1600.0);
    cv::putText(image, text, cv::Point(8, static_cast<int>(24 * scale + 4)),
                cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255, 255, 255), thickness);
  }

  const data::JointSet* skeleton_;
  std::vector<std::string> final_, temporary_;
  std::vector<cv::VideoWriter> writers_;
  bool finished_ = false;
};

// A number for CSV: the shortest text that reads back as the same double; empty when not finite.
std::string csv_number(double value) {
  return std::isfinite(value) ? fmt::format("{}", value) : "";
}

// The frame's 3D joints [3, J]: NaN for a skipped frame.
Eigen::Matrix3Xd frame_pose(const FrameResult& frame, size_t joints) {
  return frame.status == FrameStatus::kSkipped ? Eigen::Matrix3Xd::Constant(3, joints, kNaN)
                                               : to_matrix(frame.prediction.joints_3d);
}

// Seconds into the recording; NaN when its rate is unknown.
double frame_time(const SequenceResult& result, int64_t frame) {
  return result.fps > 0 ? frame / result.fps : kNaN;
}

void write_joints_csv(const SequenceResult& result, const std::string& path) {
  core::write_file_atomic(path, [&](std::ostream& out) {
    out << "frame,time_s,status,passes,reprojection_px";
    for (const auto& joint : result.joints)
      for (const char* axis : {"_x", "_y", "_z"}) out << "," << core::csv_field(joint + axis);
    out << "\n";
    for (const auto& frame : result.frames) {
      out << frame.frame << "," << csv_number(frame_time(result, frame.frame)) << ","
          << core::enum_name(frame.status) << "," << frame.passes << ","
          << csv_number(frame.mean_reprojection_px);
      const Eigen::Matrix3Xd pose = frame_pose(frame, result.joints.size());
      for (Eigen::Index j = 0; j < pose.cols(); ++j)
        for (int axis = 0; axis < 3; ++axis) out << "," << csv_number(pose(axis, j));
      out << "\n";
    }
  });
}

// One row per (frame, camera, joint): the detection in original pixels, its confidence and the
// distance to the 3D joint's reprojection.
void write_detections_csv(const SequenceResult& result,
                          const std::vector<geometry::Camera>& cameras, const std::string& path) {
  core::write_file_atomic(path, [&](std::ostream& out) {
    out << "frame,camera,joint,u,v,confidence,reprojection_px\n";
    for (const auto& frame : result.frames) {
      if (frame.status == FrameStatus::kSkipped) continue;
      const auto detections = frame.prediction.joints_2d_image.to(torch::kDouble).contiguous();
      const auto confidence = frame.prediction.confidence.to(torch::kDouble).contiguous();
      const auto d = detections.accessor<double, 3>();
      const auto c = confidence.accessor<double, 2>();
      const Eigen::Matrix3Xd pose = frame_pose(frame, result.joints.size());
      for (size_t v = 0; v < cameras.size(); ++v) {
        if (frame.boxes[v].empty()) continue;  // the person is not in this view
        const Eigen::Matrix2Xd reprojected = cameras[v].project(pose, true);
        for (size_t j = 0; j < result.joints.size(); ++j) {
          const Eigen::Vector2d uv(d[v][j][0], d[v][j][1]);
          out << frame.frame << "," << core::csv_field(result.cameras[v]) << ","
              << core::csv_field(result.joints[j]) << "," << csv_number(uv.x()) << ","
              << csv_number(uv.y()) << "," << csv_number(c[v][j]) << ","
              << csv_number((reprojected.col(j) - uv).norm()) << "\n";
        }
      }
    }
  });
}

// The boxes each frame's final pass cropped, in the format --boxes reads.
void write_boxes_csv(const SequenceResult& result, const std::string& path) {
  core::write_file_atomic(path, [&](std::ostream& out) {
    out << "frame,camera,top,left,bottom,right\n";
    for (const auto& frame : result.frames)
      for (size_t v = 0; v < frame.boxes.size(); ++v) {
        const data::Box& box = frame.boxes[v];
        if (box.empty()) continue;
        out << frame.frame << "," << core::csv_field(result.cameras[v]) << ","
            << csv_number(box.top) << "," << csv_number(box.left) << "," << csv_number(box.bottom)
            << "," << csv_number(box.right) << "\n";
      }
  });
}

MotionSequence motion_of(const SequenceResult& result, const data::JointSet* skeleton) {
  MotionSequence motion;
  // Without a known skeleton (TRC only) the markers are the joints, unconnected.
  motion.skeleton = skeleton ? *skeleton : data::JointSet{"", result.joints, {}, 0};
  motion.fps = result.fps / result.step;
  motion.unit = result.unit;
  for (const auto& frame : result.frames) {
    const Eigen::Matrix3Xd pose = frame_pose(frame, result.joints.size());
    std::vector<Eigen::Vector3d> joints;
    for (Eigen::Index j = 0; j < pose.cols(); ++j) joints.emplace_back(pose.col(j));
    motion.frames.push_back(std::move(joints));
  }
  return motion;
}

// The rig's cameras of the inputs, in input order.
std::vector<geometry::Camera> input_cameras(const SequenceRequest& request,
                                            const geometry::Rig& rig, size_t inputs) {
  std::vector<geometry::Camera> cameras;
  if (request.cameras.empty()) {
    cameras = rig.cameras;
  } else {
    require_distinct(request.cameras, "--cameras");
    for (const auto& name : request.cameras) cameras.push_back(rig.cameras[rig.index_of(name)]);
  }
  if (inputs != cameras.size())
    throw Error(fmt::format(
        "{} input(s) for {} camera(s) of {} (give one video or folder per camera, in order, or "
        "choose cameras with --cameras)",
        inputs, cameras.size(), request.rig));
  return cameras;
}

}  // namespace

void TrackingOptions::check() const {
  if (!(box_margin >= 0.0 && box_margin <= 2.0))
    throw Error("--box-margin must be in [0, 2], got " + std::to_string(box_margin));
  if (!(lost_reprojection > 0.0))
    throw Error("--lost-reprojection must be > 0, got " + std::to_string(lost_reprojection));
  if (!(min_confidence >= 0.0 && min_confidence <= 1.0))
    throw Error("--min-confidence must be in [0, 1], got " + std::to_string(min_confidence));
  if (refine_passes < 0 || refine_passes > 20)
    throw Error("--refine-passes must be in [0, 20], got " + std::to_string(refine_passes));
  if (!(foreground_overlap >= 0.0 && foreground_overlap <= 1.0))
    throw Error("--foreground-overlap must be in [0, 1], got " +
                std::to_string(foreground_overlap));
  if (background_frames < 0 || background_frames > 1000)
    throw Error("--background-frames must be in [0, 1000], got " +
                std::to_string(background_frames));
  if (!(skeleton_length_mm == -1.0 || skeleton_length_mm >= 0.0))
    throw Error(
        "--skeleton-length must be -1 (the model's joints' typical adult), 0 (none) or a "
        "length in millimetres, got " +
        std::to_string(skeleton_length_mm));
  if (!(body_size_mm > 0.0))
    throw Error("--body-size must be > 0 millimetres, got " + std::to_string(body_size_mm));
}

void StageTimes::add(const std::string& stage, double s) {
  for (auto& [name, total] : seconds)
    if (name == stage) {
      total += s;
      return;
    }
  seconds.emplace_back(stage, s);
}

double StageTimes::of(const std::string& stage) const {
  for (const auto& [name, s] : seconds)
    if (name == stage) return s;
  return 0.0;
}

double StageTimes::total() const {
  double sum = 0.0;
  for (const auto& stage : seconds) sum += stage.second;
  return sum;
}

SequenceTracker::SequenceTracker(CropPredictor predictor, data::PipelineOptions pipeline,
                                 TrackingOptions options, data::JointSet skeleton,
                                 double millimetres_per_unit)
    : predictor_(std::move(predictor)),
      pipeline_(without_augmentation(std::move(pipeline))),
      options_(options),
      skeleton_(std::move(skeleton)),
      millimetres_per_unit_(millimetres_per_unit) {
  options_.check();
  typical_length_ = (options_.skeleton_length_mm < 0.0 ? data::typical_skeleton_length_mm(skeleton_)
                                                       : options_.skeleton_length_mm) /
                    millimetres_per_unit_;
}

FrameResult SequenceTracker::pass(const data::RawSample& raw, FrameStatus status,
                                  int passes) const {
  FrameResult result;
  result.frame = raw.id.frame;
  result.status = status;
  result.passes = passes;
  result.prediction = predict(predictor_, pipeline_, raw);
  // The crops are not part of a frame's result (nothing written from a recording draws them),
  // and kept for every frame they would grow without bound: 3 MB a frame at 4 x 256 px.
  result.prediction.sample.images = torch::Tensor();
  result.prediction.joints = skeleton_.joints;
  result.reprojection_px = reprojection_errors(result.prediction, raw);
  for (size_t v = 0; v < raw.views.size(); ++v) {
    result.boxes.push_back(raw.views[v].valid ? raw.views[v].box : data::Box{});
    // A view left out has a black crop: its detections mean nothing, and are NaN (null in
    // sequence.json, absent from detections_2d.csv and the overlays).
    if (!raw.views[v].valid) {
      const auto view = static_cast<int64_t>(v);
      result.reprojection_px[v] = kNaN;
      result.prediction.joints_2d_crop[view].fill_(kNaN);
      result.prediction.joints_2d_image[view].fill_(kNaN);
      result.prediction.confidence[view].fill_(kNaN);
    }
  }
  result.mean_reprojection_px = mean_of_finite(result.reprojection_px);
  return result;
}

std::string SequenceTracker::lost_reason(const FrameResult& result,
                                         const std::vector<data::Box>& foreground) const {
  if (!finite_centroid(to_matrix(result.prediction.joints_3d)).allFinite())
    return "no joint could be triangulated";
  // The error as a fraction of each crop's side: the same test at any image resolution.
  const auto view_confidence = result.prediction.confidence.mean(1).to(torch::kDouble);
  const auto mean_confidence = view_confidence.accessor<double, 1>();
  std::vector<double> fractions;
  double confidence = 0.0;
  int views = 0;
  for (size_t v = 0; v < result.boxes.size(); ++v) {
    const data::Box& box = result.boxes[v];
    if (box.empty()) continue;
    const double side =
        std::max(box.bottom - box.top, box.right - box.left) * pipeline_.options().crop_scale;
    fractions.push_back(result.reprojection_px[v] / side);
    confidence += mean_confidence[static_cast<int64_t>(v)];
    ++views;
  }
  const double fraction = mean_of_finite(fractions);
  if (!(fraction <= options_.lost_reprojection))
    return fmt::format("the reprojection error is {:.1f}% of the crop (limit {:.1f}%)",
                       100.0 * fraction, 100.0 * options_.lost_reprojection);
  if (views > 0 && confidence / views < options_.min_confidence)
    return fmt::format("the mean confidence is {:.3f} (limit {:.3f})", confidence / views,
                       options_.min_confidence);
  if (options_.foreground_overlap > 0.0 && count_nonempty(foreground) >= 2) {
    int seen = 0, left = 0;
    for (size_t v = 0; v < foreground.size() && v < result.boxes.size(); ++v) {
      if (foreground[v].empty()) continue;
      ++seen;
      // A crop left out of the view (empty) holds none of it.
      if (shared_area(result.boxes[v], foreground[v]) <
          options_.foreground_overlap * area(foreground[v]))
        ++left;
    }
    if (2 * left > seen)
      return fmt::format(
          "the crops hold less than {:.0f}% of the foreground's box in {} of the {} views that "
          "have one",
          100.0 * options_.foreground_overlap, left, seen);
  }
  return "";
}

FrameResult SequenceTracker::track(const data::RawSample& raw, const Hints& hints) {
  // The hints: asked for at once when poses are checked against them, else only to detect.
  const bool check_foreground = options_.foreground_overlap > 0.0;
  std::vector<data::Box> foreground;
  if (hints && check_foreground) foreground = hints();
  std::string lost;
  int passes = 0;
  if (last_pose_) {
    const Eigen::Matrix3Xd pose = tracked_pose();
    const data::RawSample tracked = boxed_around(raw, pose, options_.box_margin, pose);
    if (count_valid(tracked) >= 2) {
      FrameResult result = pass(tracked, FrameStatus::kTracked, 1);
      lost = lost_reason(result, foreground);
      if (lost.empty()) {
        remember(result, false);
        return result;
      }
      passes = 1;
    } else {
      lost = "the tracked person is in fewer than two views";
    }
  }
  if (hints && !check_foreground) foreground = hints();
  FrameResult result = detect(raw, passes, foreground);
  if (!lost.empty())
    result.note = "track lost (" + lost + ")" + (result.note.empty() ? "" : "; " + result.note);
  return result;
}

FrameResult SequenceTracker::detect(const data::RawSample& raw, int passes_before,
                                    const std::vector<data::Box>& foreground) {
  reset();
  int passes = passes_before;
  // Where the foreground says the person is: crops at about the training data's scale at once.
  if (count_nonempty(foreground) >= 2) {
    data::RawSample hinted = raw;
    for (size_t v = 0; v < hinted.views.size(); ++v) {
      hinted.views[v].box =
          data::grown_box(foreground[v], options_.box_margin, hinted.views[v].camera);
      hinted.views[v].valid = !hinted.views[v].box.empty();
    }
    FrameResult found = refined(raw, pass(hinted, FrameStatus::kDetected, passes + 1), foreground);
    if (found.status == FrameStatus::kDetected) return found;
    passes = found.passes;
  }
  data::RawSample whole = raw;
  for (auto& view : whole.views) {
    view.box = whole_image(view.camera);
    view.valid = true;
  }
  FrameResult first = pass(whole, FrameStatus::kLost, passes + 1);
  const Eigen::Matrix3Xd found = to_matrix(first.prediction.joints_3d);
  const Eigen::Vector3d centre = root_of(found);
  if (!centre.allFinite()) {
    first.note = "no person found in the whole images";
    return first;
  }
  // A cube of the body's size around the root, so the second pass sees the person at about the
  // scale the model was trained at, whatever the first pass made of the limbs.
  const double half = 0.5 * options_.body_size_mm / millimetres_per_unit_;
  Eigen::Matrix3Xd cube(3, 9);
  cube.col(8) = centre;
  for (int corner = 0; corner < 8; ++corner)
    cube.col(corner) = centre + half * Eigen::Vector3d(corner & 1 ? 1 : -1, corner & 2 ? 1 : -1,
                                                       corner & 4 ? 1 : -1);
  Eigen::Matrix3Xd labels = found;
  for (Eigen::Index j = 0; j < labels.cols(); ++j)
    if (!labels.col(j).allFinite()) labels.col(j) = centre;
  const data::RawSample around = boxed_around(raw, cube, 0.0, labels);
  if (count_valid(around) < 2) {
    first.note = "the person found in the whole images is in fewer than two views";
    return first;
  }
  return refined(raw, pass(around, FrameStatus::kDetected, passes + 2), foreground);
}

FrameResult SequenceTracker::refined(const data::RawSample& raw, FrameResult found,
                                     const std::vector<data::Box>& foreground) {
  std::string lost = lost_reason(found, foreground);
  // A pose from crops at the wrong place or scale is still nearer than those crops were: crop
  // around it as tracking does, at the training data's scale, until the crops stop moving. A
  // model trained on crops centred on a person draws a consistent person in any crop, so
  // consistency alone does not show the pose is right; the pose that the crop around it gives
  // back is.
  for (int refine = 0; refine < options_.refine_passes; ++refine) {
    Eigen::Matrix3Xd pose = finite_pose(found);
    pose = scaled_to(pose, plausible_length(skeleton_length(pose)));
    const data::RawSample boxed = boxed_around(raw, pose, options_.box_margin, pose);
    if (count_valid(boxed) < 2) break;
    bool settled = lost.empty();
    for (size_t v = 0; v < boxed.views.size() && settled; ++v)
      settled = overlap(boxed.views[v].box, found.boxes[v]) >= 0.9;
    if (settled) break;
    found = pass(boxed, FrameStatus::kDetected, found.passes + 1);
    lost = lost_reason(found, foreground);
  }
  if (!lost.empty()) {
    found.status = FrameStatus::kLost;
    found.note = lost;
    return found;
  }
  remember(found, true);
  return found;
}

void SequenceTracker::remember(const FrameResult& result, bool start) {
  last_pose_ = finite_pose(result);
  if (start || !(reference_length_ > 0.0))
    reference_length_ = plausible_length(skeleton_length(*last_pose_));
}

double SequenceTracker::skeleton_length(const Eigen::Matrix3Xd& pose) const {
  double length = 0.0;
  for (const auto& [a, b] : skeleton_.bones) length += (pose.col(a) - pose.col(b)).norm();
  return length;
}

Eigen::Vector3d SequenceTracker::root_of(const Eigen::Matrix3Xd& pose) const {
  const int root = skeleton_.root;
  return root >= 0 && pose.col(root).allFinite() ? Eigen::Vector3d(pose.col(root))
                                                 : finite_centroid(pose);
}

double SequenceTracker::plausible_length(double length) const {
  // From a small adult to a large one (Human3.6M's subjects span about +-10%).
  constexpr double kShortest = 0.85, kLongest = 1.2;
  if (!(typical_length_ > 0.0) || !(length > 0.0)) return length;
  return std::clamp(length, kShortest * typical_length_, kLongest * typical_length_);
}

Eigen::Matrix3Xd SequenceTracker::scaled_to(const Eigen::Matrix3Xd& pose, double length) const {
  const double current = skeleton_length(pose);
  if (!(length > 0.0) || !(current > 0.0)) return pose;
  const Eigen::Vector3d root = root_of(pose);
  return ((pose.colwise() - root) * (length / current)).colwise() + root;
}

Eigen::Matrix3Xd SequenceTracker::tracked_pose() const {
  return scaled_to(*last_pose_, reference_length_);
}

FrameResult SequenceTracker::with_boxes(const data::RawSample& raw) {
  FrameResult result = pass(raw, FrameStatus::kBoxes, 1);
  if (finite_centroid(to_matrix(result.prediction.joints_3d)).allFinite()) {
    remember(result, true);
  } else {
    result.note = "no joint could be triangulated";
    reset();
  }
  return result;
}

const data::Box* FrameBoxes::find(int64_t frame, size_t camera) const {
  const auto it = boxes.find({frame, camera});
  return it != boxes.end() ? &it->second : nullptr;
}

FrameBoxes read_boxes_csv(const std::string& path, const std::vector<geometry::Camera>& cameras) {
  const auto table =
      core::CsvTable::read(path, {"frame", "camera", "top", "left", "bottom", "right"});
  FrameBoxes out;
  std::map<std::pair<int64_t, size_t>, size_t> line_of;
  for (size_t row = 0; row < table.rows(); ++row) {
    const std::string camera = table.text(row, "camera");
    const auto found = std::find_if(cameras.begin(), cameras.end(),
                                    [&](const geometry::Camera& c) { return c.name == camera; });
    if (found == cameras.end())
      throw Error(table.where(row) + ": camera '" + camera + "' is not one of the inputs' cameras");
    const int64_t frame = table.integer(row, "frame");
    if (frame < 0) throw Error(table.where(row) + ": frame must be >= 0");
    const data::Box box{table.number(row, "top"), table.number(row, "left"),
                        table.number(row, "bottom"), table.number(row, "right")};
    if (!(std::isfinite(box.top) && std::isfinite(box.left) && std::isfinite(box.bottom) &&
          std::isfinite(box.right)))
      throw Error(table.where(row) + ": the box's values must be finite");
    if (box.empty())
      throw Error(table.where(row) + ": the box needs bottom > top and right > left");
    if (!overlaps_image(box, *found))
      throw Error(fmt::format(
          "{}: the box ({},{},{},{}) lies outside the {}x{} image of camera '{}'", table.where(row),
          box.top, box.left, box.bottom, box.right, found->width, found->height, camera));
    const auto key = std::make_pair(frame, static_cast<size_t>(found - cameras.begin()));
    if (!line_of.emplace(key, table.line(row)).second)
      throw Error(table.where(row) + ": a second box for frame " + std::to_string(frame) +
                  " of camera '" + camera + "' (the first is on line " +
                  std::to_string(line_of[key]) + ")");
    out.boxes.emplace(key, box);
  }
  return out;
}

double SequenceResult::load_seconds() const { return stages.of("load"); }

double frames_per_second(const SequenceResult& result) {
  return result.frames.size() / (result.seconds - result.load_seconds());
}

std::string sequence_json(const SequenceResult& result) {
  core::JsonWriter json;
  json.begin_object();
  write_unit(json, result.unit);
  json.key("fps").value(result.fps > 0 ? result.fps : kNaN).key("step").value(result.step);
  json.key("joints").begin_array();
  for (const auto& joint : result.joints) json.value(joint);
  json.end_array().key("cameras").begin_array();
  for (const auto& camera : result.cameras) json.value(camera);
  json.end_array().key("frames").begin_array();
  for (const auto& frame : result.frames) {
    json.begin_object()
        .key("frame")
        .value(frame.frame)
        .key("time_s")
        .value(frame_time(result, frame.frame))
        .key("status")
        .value(core::enum_name(frame.status))
        .key("note")
        .value(frame.note)
        .key("passes")
        .value(frame.passes);
    if (frame.status != FrameStatus::kSkipped) {
      json.key("reprojection_px").value(frame.mean_reprojection_px);
      json.key("views_reprojection_px").begin_array();
      for (const double error : frame.reprojection_px) json.value(error);
      json.end_array().key("boxes").begin_array();
      for (const auto& box : frame.boxes) {
        if (box.empty()) {
          json.null();
          continue;
        }
        json.begin_array().value(box.top).value(box.left).value(box.bottom).value(box.right);
        json.end_array();
      }
      json.end_array();
      write_prediction_fields(json, frame.prediction);
    }
    json.end_object();
  }
  json.end_array().key("timing").begin_object();
  json.key("frames").value(static_cast<int64_t>(result.frames.size()));
  json.key("seconds").value(result.seconds);
  json.key("load_seconds").value(result.load_seconds());
  json.key("frames_per_second").value(frames_per_second(result));
  json.key("stages").begin_object();
  for (const auto& [stage, seconds] : result.stages.seconds) json.key(stage).value(seconds);
  json.end_object().end_object().end_object();
  return json.str() + "\n";
}

SequenceResult run_sequence(const SequenceRequest& request) {
  if (request.videos.empty() == request.folders.empty())
    throw Error("give one video per camera (--videos) or one image folder per camera (--folders)");
  if (request.out_dir.empty()) throw Error("--out-dir is needed for a sequence");
  if (!(request.fps >= 0.0)) throw Error("--fps must be >= 0");
  request.tracking.check();
  const double started = core::now_seconds();
  StageClock clock(false);
  core::set_threads(request.threads);
  const torch::Device device = core::resolve_device(request.device);
  const geometry::Rig rig = geometry::read_rig_yaml(request.rig);
  const double millimetres_per_unit = millimetres_per_rig_unit(rig, request.rig);
  const bool videos = !request.videos.empty();
  const auto& inputs = videos ? request.videos : request.folders;
  const std::vector<geometry::Camera> cameras = input_cameras(request, rig, inputs.size());
  std::vector<std::unique_ptr<FrameSource>> sources;
  for (const auto& input : inputs)
    sources.push_back(videos ? open_video(input) : open_image_folder(input));
  check_synchronised(sources);
  const std::vector<int64_t> frames = request.range.indices(sources.front()->frames());

  SequenceResult result;
  for (const auto& camera : cameras) result.cameras.push_back(camera.name);
  result.unit = rig.unit;
  // A video's own frame rate, or --fps for image folders and videos that state none.
  const double video_fps = videos ? sources.front()->fps() : 0.0;
  result.fps = video_fps > 0.0 ? video_fps : request.fps;
  if (!(result.fps > 0.0) && (request.bvh || request.trc))
    throw Error(videos ? "--bvh and --trc need the frame rate: " + inputs.front() +
                             " states none, give --fps"
                       : "--bvh and --trc need the frame rate: give --fps for image folders");
  result.step = request.range.step;
  const FrameBoxes boxes =
      request.boxes_csv.empty() ? FrameBoxes{} : read_boxes_csv(request.boxes_csv, cameras);

  LoadedModel model = load_model(request.model);
  result.joints = model.joints;
  const data::JointSet* skeleton = joint_set_named(model.joints);
  if (request.bvh && !skeleton)
    throw Error(request.model +
                ": its joints are no skeleton mvpose knows (h36m17, "
                "totalcapture16), so --bvh has no hierarchy to write");
  core::make_directories(request.out_dir);

  clock.synchronise_cuda(device.is_cuda());
  CropPredictor network = model_predictor(
      model, device, millimetres_per_unit,
      [&clock](const char* part) { clock.lap(std::string(part) == "dlt" ? "dlt" : "network"); });
  clock.lap("load");
  CropPredictor timed = [&clock, &network](const data::Sample& sample) {
    clock.lap("crop");
    return network(sample);
  };
  SequenceTracker tracker(timed, model.pipeline, request.tracking,
                          skeleton ? *skeleton : data::JointSet{"", model.joints, {}, -1},
                          millimetres_per_unit);
  std::vector<cv::Mat> images(cameras.size());
  std::unique_ptr<OverlayVideos> overlays;
  if (request.overlay)
    overlays = std::make_unique<OverlayVideos>(request.out_dir, cameras, result.fps / result.step,
                                               skeleton);

  // Each camera's background, from frames spread over the range (read by sources of their own:
  // the main ones read in order), made when a detection first asks for the foreground.
  std::vector<cv::Mat> backgrounds;
  const auto make_backgrounds = [&] {
    const size_t samples = std::min<size_t>(request.tracking.background_frames, frames.size());
    for (size_t v = 0; v < inputs.size(); ++v) {
      const auto source = videos ? open_video(inputs[v]) : open_image_folder(inputs[v]);
      std::vector<cv::Mat> sampled;
      for (size_t i = 0; i < samples; ++i) {
        cv::Mat image;
        std::string why;
        if (source->read(frames[i * frames.size() / samples], &image, &why) &&
            image.size() == cv::Size(cameras[v].width, cameras[v].height))
          sampled.push_back(image);
      }
      backgrounds.push_back(sampled.empty() ? cv::Mat() : median_background(sampled));
    }
  };
  ForegroundOptions every_frame;
  every_frame.max_side = kForegroundSide;
  const auto foreground = [&] {
    std::vector<data::Box> boxes(images.size());
    if (request.tracking.background_frames == 0) return boxes;
    clock.lap("crop");
    if (backgrounds.empty()) {
      make_backgrounds();
      clock.lap("background");
    }
    for (size_t v = 0; v < backgrounds.size(); ++v)
      if (!backgrounds[v].empty() && !images[v].empty()) {
        boxes[v] = foreground_box(images[v], backgrounds[v], every_frame);
        spdlog::debug("view {}: foreground box ({:.0f}, {:.0f}, {:.0f}, {:.0f})", v, boxes[v].top,
                      boxes[v].left, boxes[v].bottom, boxes[v].right);
      }
    clock.lap("foreground");
    return boxes;
  };

  const int64_t joints = model.model->options().joints;
  std::unique_ptr<core::Progress> progress;
  if (request.progress) progress = std::make_unique<core::Progress>("predict", frames.size());
  std::map<std::string, int64_t> counts;
  const double looping = core::now_seconds();
  for (const int64_t index : frames) {
    FrameResult frame;
    frame.frame = index;
    data::RawSample raw;
    raw.id.dataset = "predict";
    raw.id.frame = static_cast<int>(index);
    raw.id.cameras = result.cameras;
    raw.joints_3d = Eigen::Matrix3Xd::Zero(3, joints);
    for (size_t v = 0; v < cameras.size(); ++v) {
      std::string why;
      if (!sources[v]->read(index, &images[v], &why)) {
        if (frame.note.empty()) frame.note = why;
        images[v] = cv::Mat();
        continue;
      }
      if (images[v].cols != cameras[v].width || images[v].rows != cameras[v].height)
        throw Error(fmt::format("{}: frame {} is {}x{} pixels, but camera '{}' of {} is {}x{}",
                                sources[v]->name(), index, images[v].cols, images[v].rows,
                                cameras[v].name, request.rig, cameras[v].width, cameras[v].height));
      data::RawView view;
      view.camera = cameras[v];
      view.image = images[v];
      view.box = whole_image(cameras[v]);
      if (!request.boxes_csv.empty()) {
        const data::Box* given = boxes.find(index, v);
        view.valid = given != nullptr;
        if (given) view.box = *given;
      }
      raw.views.push_back(std::move(view));
    }
    clock.lap("decode");
    if (!frame.note.empty()) {
      frame.status = FrameStatus::kSkipped;  // an unreadable image: documented as a skip
      spdlog::warn("frame {} skipped: {}", index, frame.note);
    } else if (count_valid(raw) > 0 && !request.boxes_csv.empty()) {
      frame = tracker.with_boxes(raw);
    } else {
      // No box given for this frame: tracked from the frame before, as without --boxes.
      for (auto& view : raw.views) view.valid = true;
      frame = tracker.track(raw, foreground);
    }
    clock.lap("crop");
    if (overlays) overlays->write(images, frame, cameras);
    ++counts[core::enum_name(frame.status)];
    result.frames.push_back(std::move(frame));
    clock.lap("write");
    if (progress)
      progress->advance(1, fmt::format("{:.1f} frames/s",
                                       result.frames.size() / (core::now_seconds() - looping)));
  }
  if (progress) progress->finish();

  // The motion files are made before anything is written: one that cannot be (a BVH needs a
  // frame with every joint triangulated) leaves the folder as it was.
  const std::string dir = request.out_dir + "/";
  const std::string trc =
      request.trc ? trc_text(motion_of(result, skeleton), dir + "motion.trc") : std::string();
  const std::string bvh =
      request.bvh ? bvh_text(motion_of(result, skeleton), dir + "motion.bvh") : std::string();
  write_joints_csv(result, dir + "joints_3d.csv");
  write_detections_csv(result, cameras, dir + "detections_2d.csv");
  write_boxes_csv(result, dir + "boxes.csv");
  if (request.trc) core::write_string_atomic(dir + "motion.trc", trc);
  if (request.bvh) core::write_string_atomic(dir + "motion.bvh", bvh);
  if (overlays) overlays->finish();
  clock.lap("write");
  result.stages = clock.times();
  result.seconds = core::now_seconds() - started;
  core::write_string_atomic(dir + "sequence.json", sequence_json(result));

  std::string summary, shares;
  for (const auto& [status, count] : counts) summary += fmt::format(" {} {},", count, status);
  const double frame_seconds = result.seconds - result.load_seconds();
  for (const auto& [stage, seconds] : result.stages.seconds)
    if (stage != "load")
      shares += fmt::format(" {} {:.0f}%,", stage, 100.0 * seconds / frame_seconds);
  summary.pop_back();
  shares.pop_back();
  spdlog::info(
      "{} frames in {:.1f} s after {:.1f} s loading the model: {:.2f} frames/s;{}; time:{}",
      result.frames.size(), frame_seconds, result.load_seconds(), frames_per_second(result),
      summary, shares);
  return result;
}

}  // namespace mvpose::deploy
