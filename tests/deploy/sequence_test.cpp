// Sequence prediction: the tracker with a stand-in model that sees exactly what is in its crops
// (so every frame can be checked against the ground truth), the frame sources, the boxes CSV, and
// `mvpose predict` over videos and image folders end to end, bad inputs included.

#include "deploy/sequence.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "../panoptic_calibration.h"
#include "core/error.h"
#include "core/math.h"
#include "data/joints.h"
#include "data/rig_import.h"
#include "data/transforms.h"
#include "deploy_fixture.h"
#include "geometry/triangulation.h"
#include "synth/body.h"
#include "synth/bvh.h"
#include "synth/motion.h"

namespace mvpose::deploy {
namespace {

namespace fs = std::filesystem;
using namespace mvpose::testing;  // NOLINT: the fixtures and helpers of every deploy test

// ---- a stand-in model and a walking person ----

// Stands in for a model that finds every joint it can see: the true joints projected into each
// crop; a joint outside the crop is pinned to its border with a low confidence (where a
// soft-argmax would put it); then the DLT triangulates them as the model's last layer does.
CropPredictor oracle(const std::vector<Eigen::Matrix3Xd>* truth) {
  return [truth](const data::Sample& sample) {
    const Eigen::Matrix3Xd& world = truth->at(static_cast<size_t>(sample.id.frame));
    const int64_t views = static_cast<int64_t>(sample.cameras.size()), joints = world.cols();
    torch::Tensor points = torch::zeros({views, joints, 2}, torch::kDouble);
    torch::Tensor confidence = torch::zeros({views, joints}, torch::kDouble);
    for (int64_t v = 0; v < views; ++v) {
      if (!sample.valid[v].item<bool>()) continue;
      const geometry::Camera& crop = sample.cameras[static_cast<size_t>(v)];
      const Eigen::Matrix2Xd uv = crop.project(world, false);
      for (int64_t j = 0; j < joints; ++j) {
        // Behind the camera (NaN): nothing seen, a guess at the crop's centre.
        const double u = std::isfinite(uv(0, j)) ? uv(0, j) : crop.width / 2.0;
        const double w = std::isfinite(uv(1, j)) ? uv(1, j) : crop.height / 2.0;
        const bool inside = std::isfinite(uv(0, j)) && u >= 0 && u <= crop.width - 1 && w >= 0 &&
                            w <= crop.height - 1;
        points[v][j][0] = std::clamp(u, 0.0, crop.width - 1.0);
        points[v][j][1] = std::clamp(w, 0.0, crop.height - 1.0);
        confidence[v][j] = inside ? 1.0 : 0.05;
      }
    }
    const torch::Tensor proj =
        sample.proj.to(torch::kDouble).unsqueeze(0).expand({joints, views, 3, 4});
    const torch::Tensor p3 =
        geometry::dlt_sii(points.permute({1, 0, 2}), proj, confidence.t().contiguous());
    return CropPrediction{points.to(torch::kFloat), confidence.to(torch::kFloat),
                          p3.to(torch::kFloat)};
  };
}

// `out` with its 3D joints triangulated again from its 2D joints and confidences (after a
// stand-in changed them), as the model's last layer does.
CropPrediction triangulated(CropPrediction out, const data::Sample& sample) {
  const int64_t views = out.joints_2d.size(0), joints = out.joints_2d.size(1);
  out.joints_3d =
      geometry::dlt_sii(out.joints_2d.to(torch::kDouble).permute({1, 0, 2}),
                        sample.proj.to(torch::kDouble).unsqueeze(0).expand({joints, views, 3, 4}),
                        out.confidence.to(torch::kDouble).t().contiguous())
          .to(torch::kFloat);
  return out;
}

// A stand-in that is right only at the training data's scale, as a real model is best there:
// where the person's projected extent is less than `fill` of the crop side, its detections are
// off by 12% of the crop, to the right in even views and to the left in odd ones (no motion of
// the person explains that, so the reprojection error shows it).
CropPredictor scale_sensitive(const std::vector<Eigen::Matrix3Xd>* truth, double fill) {
  return [exact = oracle(truth), truth, fill](const data::Sample& sample) {
    CropPrediction out = exact(sample);
    const Eigen::Matrix3Xd& world = truth->at(static_cast<size_t>(sample.id.frame));
    for (size_t v = 0; v < sample.cameras.size(); ++v) {
      const geometry::Camera& crop = sample.cameras[v];
      const Eigen::Matrix2Xd uv = crop.project(world, false);
      const double extent = std::max(uv.row(0).maxCoeff() - uv.row(0).minCoeff(),
                                     uv.row(1).maxCoeff() - uv.row(1).minCoeff());
      if (!(extent < fill * crop.width)) continue;
      out.joints_2d[static_cast<int64_t>(v)].select(1, 0) += (v % 2 ? -0.12 : 0.12) * crop.width;
    }
    return triangulated(out, sample);
  };
}

// Four cameras 4.5 m around the origin, 320x240, looking at the middle of the volume.
geometry::Rig walking_rig() {
  geometry::Rig rig;
  for (int c = 0; c < 4; ++c) {
    const double angle = c * core::kPi / 2 + 0.3;
    rig.cameras.push_back(geometry::look_at_camera(
        "cam " + std::to_string(c), {4500 * std::cos(angle), 4500 * std::sin(angle), 1500},
        {0, 0, 900}, 0.0, 280.0, 320, 240));
  }
  rig.unit = "mm";
  return rig;
}

// A walk of `frames` frames at 25 frames/s, h36m17 joints [3, 17], world mm.
std::vector<Eigen::Matrix3Xd> walk(int frames) {
  synth::StageOptions stage;
  stage.half_extent = 600.0;
  synth::Random rng(5);
  const auto motion = synth::place_in_volume(
      synth::procedural_motion(synth::Action::kWalking, synth::mean_body_shape(), frames, 25.0, 0.0,
                               stage, rng),
      0.0, 80.0, stage, rng);
  std::vector<Eigen::Matrix3Xd> out;
  for (const auto& joints : motion) {
    Eigen::Matrix3Xd m(3, joints.size());
    for (size_t j = 0; j < joints.size(); ++j) m.col(static_cast<Eigen::Index>(j)) = joints[j];
    out.push_back(m);
  }
  return out;
}

// Frame `frame` of the rig's cameras (black images: the stand-in model does not look).
data::RawSample frame_of(const geometry::Rig& rig, int frame) {
  data::RawSample raw;
  raw.id.dataset = "test";
  raw.id.frame = frame;
  raw.joints_3d = Eigen::Matrix3Xd::Zero(3, 17);
  for (const auto& camera : rig.cameras) {
    data::RawView view;
    view.camera = camera;
    view.image = cv::Mat(camera.height, camera.width, CV_8UC3, cv::Scalar::all(0));
    view.box = {0, 0, camera.height - 1.0, camera.width - 1.0};
    raw.views.push_back(view);
    raw.id.cameras.push_back(camera.name);
  }
  return raw;
}

data::PipelineOptions small_crops() {
  data::PipelineOptions pipeline;
  pipeline.input_size = 64;
  return pipeline;
}

SequenceTracker tracker_for(const std::vector<Eigen::Matrix3Xd>* truth,
                            TrackingOptions options = {}) {
  return SequenceTracker(oracle(truth), small_crops(), options, data::h36m17(), 1.0);
}

double max_error_mm(const FrameResult& result, const Eigen::Matrix3Xd& truth) {
  const auto p = result.prediction.joints_3d.to(torch::kDouble);
  double worst = 0.0;
  for (Eigen::Index j = 0; j < truth.cols(); ++j)
    for (int axis = 0; axis < 3; ++axis)
      worst = std::max(worst, std::abs(p[j][axis].item<double>() - truth(axis, j)));
  return worst;
}

// ---- the tracker ----

TEST(SequenceTracker, DetectsTheFirstFrameThenTracksEveryOtherAtTheTrainingScale) {
  const geometry::Rig rig = walking_rig();
  const auto truth = walk(12);
  SequenceTracker tracker = tracker_for(&truth);
  for (int f = 0; f < 12; ++f) {
    const FrameResult result = tracker.track(frame_of(rig, f));
    SCOPED_TRACE("frame " + std::to_string(f));
    EXPECT_EQ(result.status, f == 0 ? FrameStatus::kDetected : FrameStatus::kTracked);
    // Detection: the whole images, the cube around the pelvis, one pass at the training scale
    // (after which the crops stay where they are).
    EXPECT_EQ(result.passes, f == 0 ? 3 : 1);
    EXPECT_LT(max_error_mm(result, truth[f]), 0.05);
    EXPECT_LT(result.mean_reprojection_px, 1e-3);
    // A frame keeps its crops' cameras, not their images (which would pile up over a recording).
    EXPECT_FALSE(result.prediction.sample.images.defined());
    EXPECT_EQ(result.prediction.sample.cameras.size(), rig.cameras.size());
    for (size_t v = 0; v < rig.cameras.size(); ++v) {
      const data::Box& box = result.boxes[v];
      ASSERT_FALSE(box.empty());
      // Every true joint of the frame is in its box ...
      const Eigen::Matrix2Xd uv = rig.cameras[v].project(truth[f], true);
      EXPECT_GE(uv.row(0).minCoeff(), box.left);
      EXPECT_LE(uv.row(0).maxCoeff(), box.right);
      EXPECT_GE(uv.row(1).minCoeff(), box.top);
      EXPECT_LE(uv.row(1).maxCoeff(), box.bottom);
      if (f == 0) continue;
      // ... and a tracked box is the previous frame's joints plus the margin (0.15 of their
      // larger extent on each side), as the training data's boxes are.
      const Eigen::Matrix2Xd previous = rig.cameras[v].project(truth[f - 1], true);
      const double extent = std::max(previous.row(0).maxCoeff() - previous.row(0).minCoeff(),
                                     previous.row(1).maxCoeff() - previous.row(1).minCoeff());
      EXPECT_NEAR(std::max(box.bottom - box.top, box.right - box.left), 1.3 * extent, 0.05);
    }
  }
}

TEST(SequenceTracker, FindsThePersonAgainInTheSameFrameWhenTheyJump) {
  const geometry::Rig rig = walking_rig();
  auto truth = walk(8);
  // From frame 4 on the person stands 1.6 m to the side: the tracked crops hold nobody.
  for (int f = 4; f < 8; ++f) truth[f].row(0).array() += 1600.0;
  SequenceTracker tracker = tracker_for(&truth);
  for (int f = 0; f < 8; ++f) {
    const FrameResult result = tracker.track(frame_of(rig, f));
    SCOPED_TRACE("frame " + std::to_string(f) + ": " + result.note);
    const FrameStatus expected = f == 0 || f == 4 ? FrameStatus::kDetected : FrameStatus::kTracked;
    EXPECT_EQ(result.status, expected);
    EXPECT_LT(max_error_mm(result, truth[f]), 0.05);
    if (f == 4) {
      EXPECT_EQ(result.passes, 4);  // the tracked pass, then the three of a detection
      EXPECT_NE(result.note.find("track lost (the reprojection error is"), std::string::npos);
    }
  }
}

TEST(SequenceTracker, ADetectionRefinesItsPoseAtTheTrainingScaleUntilItHolds) {
  const geometry::Rig rig = walking_rig();
  const auto truth = walk(1);
  // Right only when the person fills 3/4 of the crop: a tracked crop (the joints plus 0.15 on each
  // side, 1/1.3 = 0.77), not the whole images or the cube around the pelvis.
  for (const int refine_passes : {3, 0}) {
    TrackingOptions options;
    options.refine_passes = refine_passes;
    SequenceTracker tracker(scale_sensitive(&truth, 0.75), small_crops(), options, data::h36m17(),
                            1.0);
    const FrameResult result = tracker.track(frame_of(rig, 0));
    SCOPED_TRACE(std::to_string(refine_passes) + " refinement passes: " + result.note);
    if (refine_passes > 0) {
      EXPECT_EQ(result.status, FrameStatus::kDetected);
      EXPECT_EQ(result.passes, 3);  // whole images, the cube, one pass at the training scale
      EXPECT_LT(max_error_mm(result, truth[0]), 0.05);
    } else {
      EXPECT_EQ(result.status, FrameStatus::kLost);
      EXPECT_GT(max_error_mm(result, truth[0]), 10.0);
    }
  }
}

TEST(SequenceTracker, ADetectionCropsWhereTheForegroundIsFirst) {
  const geometry::Rig rig = walking_rig();
  const auto truth = walk(1);
  TrackingOptions options;
  options.refine_passes = 0;
  SequenceTracker tracker(scale_sensitive(&truth, 0.75), small_crops(), options, data::h36m17(),
                          1.0);
  // The foreground of each view: the person's extent there (the stand-in is right at it plus
  // the margin, the training scale).
  const SequenceTracker::Hints hints = [&] {
    std::vector<data::Box> boxes;
    for (const auto& camera : rig.cameras) boxes.push_back(data::box_around(camera, truth[0], 0.0));
    return boxes;
  };
  const FrameResult result = tracker.track(frame_of(rig, 0), hints);
  EXPECT_EQ(result.status, FrameStatus::kDetected) << result.note;
  EXPECT_EQ(result.passes, 1);
  EXPECT_LT(max_error_mm(result, truth[0]), 0.05);
  // Without it, the whole images and the cube around the pelvis miss (no refinement here).
  tracker.reset();
  EXPECT_EQ(tracker.track(frame_of(rig, 0)).status, FrameStatus::kLost);
}

// A stand-in that draws every person 10% smaller than they are, about the crop's centre: the
// pull of a model trained on crops its people fill.
CropPredictor shrinking(const std::vector<Eigen::Matrix3Xd>* truth) {
  return [exact = oracle(truth)](const data::Sample& sample) {
    CropPrediction out = exact(sample);
    const double centre = 0.5 * (sample.cameras.front().width - 1);
    out.joints_2d = centre + 0.9 * (out.joints_2d - centre);
    return triangulated(out, sample);
  };
}

TEST(SequenceTracker, TrackedCropsKeepTheScaleTheTrackStartedWith) {
  const geometry::Rig rig = walking_rig();
  const auto truth = walk(30);
  SequenceTracker tracker(shrinking(&truth), small_crops(), {}, data::h36m17(), 1.0);
  // The track starts from the true boxes of frame 0, as a user's boxes start it.
  data::RawSample first = frame_of(rig, 0);
  for (auto& view : first.views) view.box = data::box_around(view.camera, truth[0], 0.15);
  EXPECT_EQ(tracker.with_boxes(first).status, FrameStatus::kBoxes);
  for (int f = 1; f < 30; ++f) {
    const FrameResult result = tracker.track(frame_of(rig, f));
    ASSERT_EQ(result.status, FrameStatus::kTracked) << "frame " << f << ": " << result.note;
    // Each crop is the size of the true one within 15%; following the 10%-small skeletons it
    // would shrink by a tenth a frame (0.9^29 = 5% of it by the last).
    for (size_t v = 0; v < rig.cameras.size(); ++v) {
      const data::Box truth_box = data::box_around(rig.cameras[v], truth[f], 0.15);
      const data::Box& box = result.boxes[v];
      const double ratio =
          std::max(box.bottom - box.top, box.right - box.left) /
          std::max(truth_box.bottom - truth_box.top, truth_box.right - truth_box.left);
      EXPECT_NEAR(ratio, 1.0, 0.15) << "frame " << f << " view " << v;
    }
  }
}

TEST(SequenceTracker, LosesTheTrackOnLowConfidenceWhenAskedTo) {
  const geometry::Rig rig = walking_rig();
  auto truth = walk(3);
  truth[2].row(0).array() += 1600.0;
  TrackingOptions options;
  options.lost_reprojection = 10.0;  // never on the error
  options.min_confidence = 0.5;
  SequenceTracker tracker = tracker_for(&truth, options);
  tracker.track(frame_of(rig, 0));
  EXPECT_EQ(tracker.track(frame_of(rig, 1)).status, FrameStatus::kTracked);
  const FrameResult jumped = tracker.track(frame_of(rig, 2));
  EXPECT_EQ(jumped.status, FrameStatus::kDetected);
  EXPECT_NE(jumped.note.find("the mean confidence is"), std::string::npos) << jumped.note;
  EXPECT_LT(max_error_mm(jumped, truth[2]), 0.05);
}

TEST(SequenceTracker, TracksWithTheCamerasThatSeeThePerson) {
  geometry::Rig rig = walking_rig();
  // Camera 3 looks away from the volume: the person is never in its images.
  rig.cameras[3] = geometry::look_at_camera(
      "away", rig.cameras[3].centre(), 2 * rig.cameras[3].centre() - Eigen::Vector3d(0, 0, 900),
      0.0, 280.0, 320, 240);
  const auto truth = walk(5);
  SequenceTracker tracker = tracker_for(&truth);
  for (int f = 0; f < 5; ++f) {
    const FrameResult result = tracker.track(frame_of(rig, f));
    SCOPED_TRACE("frame " + std::to_string(f) + ": " + result.note);
    EXPECT_EQ(result.status, f == 0 ? FrameStatus::kDetected : FrameStatus::kTracked);
    EXPECT_TRUE(result.boxes[3].empty());
    EXPECT_TRUE(std::isnan(result.reprojection_px[3]));
    EXPECT_LT(max_error_mm(result, truth[f]), 0.05);
  }
}

TEST(SequenceTracker, ReportsALostFrameWhenNobodyIsThereAndDetectsTheNext) {
  const geometry::Rig rig = walking_rig();
  auto truth = walk(2);
  // Frame 0 is empty: the stand-in sees nothing and guesses crop centres with a low confidence.
  truth[0].array() = std::numeric_limits<double>::quiet_NaN();
  SequenceTracker tracker = tracker_for(&truth);
  const FrameResult empty = tracker.track(frame_of(rig, 0));
  EXPECT_EQ(empty.status, FrameStatus::kLost);
  EXPECT_NE(empty.note.find("the reprojection error is"), std::string::npos) << empty.note;
  const FrameResult next = tracker.track(frame_of(rig, 1));
  EXPECT_EQ(next.status, FrameStatus::kDetected);
  EXPECT_EQ(next.passes, 3);  // no track to try first
  EXPECT_LT(max_error_mm(next, truth[1]), 0.05);
}

// A stand-in for a scene of several people (people[p][frame]): in each crop it finds the one
// with the most joints inside, as a model finds whoever its crop holds.
CropPredictor crowd(const std::vector<std::vector<Eigen::Matrix3Xd>>* people) {
  return [people](const data::Sample& sample) {
    std::vector<CropPrediction> seen;
    for (const auto& person : *people) seen.push_back(oracle(&person)(sample));
    CropPrediction out{seen.front().joints_2d.clone(), seen.front().confidence.clone(), {}};
    for (size_t v = 0; v < sample.cameras.size(); ++v) {
      const geometry::Camera& crop = sample.cameras[v];
      size_t best = 0;
      int best_inside = -1;
      for (size_t p = 0; p < people->size(); ++p) {
        const Eigen::Matrix2Xd uv =
            crop.project((*people)[p].at(static_cast<size_t>(sample.id.frame)), false);
        int inside = 0;
        for (Eigen::Index j = 0; j < uv.cols(); ++j)
          inside += uv(0, j) >= 0 && uv(0, j) <= crop.width - 1 && uv(1, j) >= 0 &&
                    uv(1, j) <= crop.height - 1;
        if (inside > best_inside) {
          best = p;
          best_inside = inside;
        }
      }
      const auto view = static_cast<int64_t>(v);
      out.joints_2d[view].copy_(seen[best].joints_2d[view]);
      out.confidence[view].copy_(seen[best].confidence[view]);
    }
    return triangulated(out, sample);
  };
}

TEST(SequenceTracker, LosesATrackWhoseCropsLeaveTheForegroundAndFindsThePersonThere) {
  const geometry::Rig rig = walking_rig();
  const auto person = walk(5);
  // A mannequin 1.8 m from where the person starts, between two cameras' lines of sight: it
  // never moves, so the background holds it, and a model finds it as readily as the person.
  std::vector<Eigen::Matrix3Xd> mannequin(person.size(), person[0]);
  const double angle = 0.3 + core::kPi / 4;
  for (auto& pose : mannequin)
    pose.colwise() += Eigen::Vector3d(1800 * std::cos(angle), 1800 * std::sin(angle), 0);
  const std::vector<std::vector<Eigen::Matrix3Xd>> people = {person, mannequin};
  // Each frame's foreground: the person's extent in each view.
  size_t frame = 0;
  const SequenceTracker::Hints hints = [&] {
    std::vector<data::Box> boxes;
    for (const auto& camera : rig.cameras)
      boxes.push_back(data::box_around(camera, person[frame], 0.0));
    return boxes;
  };
  for (const double foreground_overlap : {0.5, 0.0}) {
    TrackingOptions options;
    options.foreground_overlap = foreground_overlap;
    SequenceTracker tracker(crowd(&people), small_crops(), options, data::h36m17(), 1.0);
    // The track starts on the mannequin, as a wrong box or detection would start it.
    frame = 0;
    data::RawSample first = frame_of(rig, 0);
    for (auto& view : first.views) view.box = data::box_around(view.camera, mannequin[0], 0.15);
    const FrameResult start = tracker.with_boxes(first);
    ASSERT_EQ(start.status, FrameStatus::kBoxes);
    ASSERT_LT(max_error_mm(start, mannequin[0]), 0.05);
    for (frame = 1; frame < person.size(); ++frame) {
      const FrameResult result = tracker.track(frame_of(rig, static_cast<int>(frame)), hints);
      SCOPED_TRACE("overlap " + std::to_string(foreground_overlap) + ", frame " +
                   std::to_string(frame) + ": " + result.note);
      if (foreground_overlap > 0) {
        // Lost at once, found where the foreground is, and followed there.
        EXPECT_EQ(result.status, frame == 1 ? FrameStatus::kDetected : FrameStatus::kTracked);
        if (frame == 1) {
          EXPECT_EQ(result.note.rfind("track lost (the crops hold less than 50% of the "
                                      "foreground's box in 4 of the 4 views",
                                      0),
                    0u);
        }
        EXPECT_LT(max_error_mm(result, person[frame]), 0.05);
      } else {
        // The model's consistency alone keeps the track on the mannequin.
        EXPECT_EQ(result.status, FrameStatus::kTracked);
        EXPECT_LT(max_error_mm(result, mannequin[frame]), 0.05);
      }
    }
  }
}

// A stand-in that fills its crops with a person, as a model trained on crops its people fill
// does: where the whole person is in a crop, the true joints; where part of them is not, the
// person drawn smaller about their own centre until they fit the crop as a training crop's
// person does (their extent 1/1.3 of its side).
CropPredictor filling(const std::vector<Eigen::Matrix3Xd>* truth) {
  return [exact = oracle(truth), truth](const data::Sample& sample) {
    CropPrediction out = exact(sample);
    const Eigen::Matrix3Xd& world = truth->at(static_cast<size_t>(sample.id.frame));
    for (size_t v = 0; v < sample.cameras.size(); ++v) {
      const geometry::Camera& crop = sample.cameras[v];
      const Eigen::Matrix2Xd uv = crop.project(world, false);
      const Eigen::Vector2d low = uv.rowwise().minCoeff(), high = uv.rowwise().maxCoeff();
      if (low.minCoeff() >= 0 && high.x() <= crop.width - 1 && high.y() <= crop.height - 1)
        continue;
      const Eigen::Vector2d centre = 0.5 * (low + high);
      const double scale = crop.width / 1.3 / (high - low).maxCoeff();
      const auto view = static_cast<int64_t>(v);
      for (Eigen::Index j = 0; j < uv.cols(); ++j) {
        const Eigen::Vector2d drawn = centre + scale * (uv.col(j) - centre);
        out.joints_2d[view][j][0] = drawn.x();
        out.joints_2d[view][j][1] = drawn.y();
        out.confidence[view][j] = 1.0;
      }
    }
    return triangulated(out, sample);
  };
}

TEST(SequenceTracker, ADetectionOfPartOfTheBodyGrowsToAWholePersonWithTheSkeletonPrior) {
  const geometry::Rig rig = walking_rig();
  const auto truth = walk(1);
  // The foreground holds the upper body only (the legs match the background, or stand still):
  // the joints from the spine up.
  const Eigen::Matrix3Xd upper = truth[0].rightCols(10);
  const SequenceTracker::Hints hints = [&] {
    std::vector<data::Box> boxes;
    for (const auto& camera : rig.cameras) boxes.push_back(data::box_around(camera, upper, 0.0));
    return boxes;
  };
  // The walker has the typical adult's bones (synth's mean subject): the prior's length.
  double bones = 0;
  for (const auto& [a, b] : data::h36m17().bones)
    bones += (truth[0].col(a) - truth[0].col(b)).norm();
  ASSERT_NEAR(bones, data::typical_skeleton_length_mm(data::h36m17()), 1.0);
  for (const double skeleton_length : {-1.0, 0.0}) {
    TrackingOptions options;
    options.skeleton_length_mm = skeleton_length;
    SequenceTracker tracker(filling(&truth), small_crops(), options, data::h36m17(), 1.0);
    const FrameResult result = tracker.track(frame_of(rig, 0), hints);
    SCOPED_TRACE("skeleton length " + std::to_string(skeleton_length) + ": " + result.note);
    if (skeleton_length < 0) {
      // Cropped for an adult around the small pose, the whole person is in view: found exactly.
      EXPECT_EQ(result.status, FrameStatus::kDetected);
      EXPECT_LT(max_error_mm(result, truth[0]), 0.05);
    } else {
      // Without it, the crops around the small pose hold part of the person again.
      EXPECT_GT(max_error_mm(result, truth[0]), 100.0);
    }
  }
}

TEST(BoxAround, HoldsThePointsPlusTheMarginClippedToTheImage) {
  const geometry::Camera camera = walking_rig().cameras[0];
  const Eigen::Matrix3Xd body = walk(1)[0];
  const Eigen::Matrix2Xd uv = camera.project(body, true);
  const data::Box box = data::box_around(camera, body, 0.1);
  const double w = uv.row(0).maxCoeff() - uv.row(0).minCoeff();
  const double h = uv.row(1).maxCoeff() - uv.row(1).minCoeff();
  const double m = 0.1 * std::max(w, h);
  EXPECT_NEAR(box.left, std::max(0.0, uv.row(0).minCoeff() - m), 1e-9);
  EXPECT_NEAR(box.right, std::min(319.0, uv.row(0).maxCoeff() + m), 1e-9);
  EXPECT_NEAR(box.top, std::max(0.0, uv.row(1).minCoeff() - m), 1e-9);
  EXPECT_NEAR(box.bottom, std::min(239.0, uv.row(1).maxCoeff() + m), 1e-9);
  // Behind the camera, or all beside the image: no box.
  const Eigen::Vector3d behind = 2 * camera.centre() - Eigen::Vector3d(0, 0, 900);
  EXPECT_TRUE(data::box_around(camera, behind, 0.1).empty());
  const Eigen::Vector3d beside =
      camera.centre() + 3000 * camera.R.transpose().col(0) + 100 * camera.R.transpose().col(2);
  EXPECT_TRUE(data::box_around(camera, beside, 0.1).empty());
}

// ---- frame sources and boxes ----

void write_video(const std::string& path, const std::vector<cv::Mat>& frames, double fps) {
  cv::VideoWriter writer(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps,
                         frames.front().size());
  ASSERT_TRUE(writer.isOpened()) << path;
  for (const auto& frame : frames) writer.write(frame);
}

// Frames of one flat grey level each, 10, 20, ...: the level says which frame was read.
std::vector<cv::Mat> numbered_frames(int count, cv::Size size = {64, 48}) {
  std::vector<cv::Mat> frames;
  for (int i = 0; i < count; ++i) frames.emplace_back(size, CV_8UC3, cv::Scalar::all(10 + 20 * i));
  return frames;
}

TEST(FrameSources, AVideoIsReadFrameByFrameWithSkipsLandingOnTheFrameAsked) {
  const std::string dir = fresh_dir("sequence_video_read");
  write_video(dir + "/a.avi", numbered_frames(9), 30.0);
  const auto video = open_video(dir + "/a.avi");
  EXPECT_EQ(video->frames(), 9);
  EXPECT_NEAR(video->fps(), 30.0, 1e-6);
  cv::Mat image;
  std::string why;
  for (const int64_t index : {1, 2, 5, 8}) {
    ASSERT_TRUE(video->read(index, &image, &why)) << why;
    EXPECT_NEAR(cv::mean(image)[0], 10 + 20 * index, 3.0) << "frame " << index;
  }
  EXPECT_FALSE(video->read(9, &image, &why));  // past the last frame
  EXPECT_NE(why.find("frame 9 cannot be decoded"), std::string::npos) << why;
  EXPECT_NE(error_of([&] { video->read(3, &image, &why); }).find("read in order"),
            std::string::npos);
  // Once a frame could not be grabbed, no later frame is delivered under a number it may not
  // have: the failure says where reading stopped.
  EXPECT_FALSE(video->read(11, &image, &why));
  EXPECT_NE(why.find("frame 11 cannot be read: the video could not be read from frame 9 on"),
            std::string::npos)
      << why;
}

// Overwrites the compressed image of frame `frame` of an MJPG AVI written by write_video: its
// `00dc` chunk in the `movi` list, found by walking the chunks, keeps its size and holds noise.
void corrupt_avi_frame(const std::string& path, int frame) {
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  size_t at = bytes.find("movi");
  ASSERT_NE(at, std::string::npos) << path;
  at += 4;
  for (int k = 0;; ++k) {
    ASSERT_LE(at + 8, bytes.size()) << path << ": frame " << frame << " not found";
    uint32_t size = 0;
    std::memcpy(&size, bytes.data() + at + 4, 4);  // RIFF sizes are little-endian
    ASSERT_LE(at + 8 + size, bytes.size()) << path << ": a chunk runs past the end";
    if (bytes.compare(at, 4, "00dc") == 0 && k == frame) {
      for (size_t i = at + 8; i < at + 8 + size; ++i) bytes[i] = static_cast<char>(0x5a);
      break;
    }
    if (bytes.compare(at, 4, "00dc") != 0) --k;  // another chunk (padding): not a frame
    at += 8 + size + (size & 1);
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

// A frame that cannot be decoded in the middle of a video: the frames before it are delivered as
// they are, it is reported, and no later frame is delivered under a number it may not have.
TEST(FrameSources, AVideoWithACorruptFrameIsReadUpToItAndNothingAfterIt) {
  const std::string dir = fresh_dir("sequence_video_corrupt");
  const std::string path = dir + "/a.avi";
  write_video(path, numbered_frames(9), 30.0);
  ASSERT_NO_FATAL_FAILURE(corrupt_avi_frame(path, 3));
  const auto video = open_video(path);
  ASSERT_EQ(video->frames(), 9);
  cv::Mat image;
  std::string why;
  for (const int64_t index : {0, 2}) {
    ASSERT_TRUE(video->read(index, &image, &why)) << why;
    EXPECT_NEAR(cv::mean(image)[0], 10 + 20 * index, 3.0) << "frame " << index;
  }
  EXPECT_FALSE(video->read(3, &image, &why));
  EXPECT_NE(why.find("frame 3 cannot be decoded"), std::string::npos) << why;
  // Later frames are refused where grabbing frame 3 failed (the capture's place in the video is
  // then unknown), or, with a backend that grabs without decoding and fails only to decode frame
  // 3, delivered under their own numbers.
  for (const int64_t later : {4, 8}) {
    if (video->read(later, &image, &why))
      EXPECT_NEAR(cv::mean(image)[0], 10 + 20 * later, 3.0) << "frame " << later;
    else
      EXPECT_NE(why.find("frame " + std::to_string(later) +
                         " cannot be read: the video could not be read from frame 3 on"),
                std::string::npos)
          << why;
  }
}

TEST(FrameSources, AFolderIsInTheNaturalOrderOfItsImageNames) {
  const std::string dir = fresh_dir("sequence_folder_order");
  for (const char* name : {"f10.png", "f2.png", "f1.jpg", "f02b.png", "notes.txt"})
    write_bytes(dir + "/" + name, "x");
  std::vector<std::string> names;
  for (const auto& path : list_images(dir)) names.push_back(fs::path(path).filename().string());
  EXPECT_EQ(names, (std::vector<std::string>{"f1.jpg", "f2.png", "f02b.png", "f10.png"}));
  EXPECT_NE(error_of([&] { list_images(dir + "/none"); }).find("no such folder"),
            std::string::npos);
  const std::string empty = fresh_dir("sequence_folder_empty");
  EXPECT_NE(error_of([&] { list_images(empty); }).find("holds no image"), std::string::npos);
}

TEST(FrameSources, RecordingsOfDifferentLengthsOrRatesAreRefusedWithEachCount) {
  const std::string dir = fresh_dir("sequence_unsynchronised");
  write_video(dir + "/a.avi", numbered_frames(6), 25.0);
  write_video(dir + "/b.avi", numbered_frames(5), 25.0);
  write_video(dir + "/c.avi", numbered_frames(6), 30.0);
  std::vector<std::unique_ptr<FrameSource>> same_length, shorter, faster;
  same_length.push_back(open_video(dir + "/a.avi"));
  same_length.push_back(open_video(dir + "/a.avi"));
  EXPECT_NO_THROW(check_synchronised(same_length));
  shorter.push_back(open_video(dir + "/a.avi"));
  shorter.push_back(open_video(dir + "/b.avi"));
  const std::string error = error_of([&] { check_synchronised(shorter); });
  EXPECT_NE(error.find("a.avi: 6 frames at 25 frames/s"), std::string::npos) << error;
  EXPECT_NE(error.find("b.avi: 5 frames"), std::string::npos) << error;
  faster.push_back(open_video(dir + "/a.avi"));
  faster.push_back(open_video(dir + "/c.avi"));
  EXPECT_NE(error_of([&] { check_synchronised(faster); }).find("c.avi: 6 frames at 30"),
            std::string::npos);
}

TEST(FrameSources, ARangeIsStartStepAndCount) {
  EXPECT_EQ((FrameRange{2, 3, 2}.indices(20)), (std::vector<int64_t>{2, 4, 6}));
  EXPECT_EQ((FrameRange{5, 0, 3}.indices(12)), (std::vector<int64_t>{5, 8, 11}));
  EXPECT_EQ((FrameRange{0, 50, 1}.indices(3)), (std::vector<int64_t>{0, 1, 2}));
  EXPECT_NE(error_of([] {
              FrameRange{3, 0, 1}.indices(3);
            }).find("past the end"),
            std::string::npos);
  EXPECT_NE(error_of([] { FrameRange{0, 0, 0}.indices(3); }).find("--step"), std::string::npos);
}

TEST(FrameBoxes, ACsvOfBoxesIsReadAndItsMistakesNamed) {
  const std::string dir = fresh_dir("sequence_boxes_csv");
  std::vector<geometry::Camera> cameras(2);
  cameras[0].name = "left";
  cameras[1].name = "right";
  for (auto& camera : cameras) {
    camera.width = 64;
    camera.height = 48;
  }
  write_bytes(dir + "/boxes.csv", "frame,camera,top,left,bottom,right\n3,right,1,2,30,40\n");
  const FrameBoxes boxes = read_boxes_csv(dir + "/boxes.csv", cameras);
  ASSERT_NE(boxes.find(3, 1), nullptr);
  EXPECT_EQ(boxes.find(3, 1)->bottom, 30.0);
  EXPECT_EQ(boxes.find(3, 0), nullptr);
  const auto error_for = [&](const std::string& rows) {
    write_bytes(dir + "/bad.csv", "frame,camera,top,left,bottom,right\n" + rows);
    return error_of([&] { read_boxes_csv(dir + "/bad.csv", cameras); });
  };
  EXPECT_NE(error_for("0,middle,1,2,3,4\n").find("bad.csv:2: camera 'middle'"), std::string::npos);
  EXPECT_NE(error_for("0,left,1,2,3,4\n0,left,1,2,3,4\n").find("bad.csv:3: a second box"),
            std::string::npos);
  EXPECT_NE(error_for("0,left,5,2,3,4\n").find("bad.csv:2: the box needs"), std::string::npos);
  EXPECT_NE(error_for("0,left,0,0,inf,40\n").find("bad.csv:2: the box's values must be finite"),
            std::string::npos);
  // Off the 64x48 image: below it, and right of it.
  EXPECT_NE(error_for("0,left,48,0,60,40\n").find("bad.csv:2: the box (48,0,60,40) lies outside"),
            std::string::npos);
  EXPECT_NE(error_for("1,right,0,70,10,90\n").find("outside the 64x48 image of camera 'right'"),
            std::string::npos);
}

// ---- mvpose predict on recordings ----

const std::string kCli = MVPOSE_CLI_PATH;

struct Recording {
  std::string dir, rig, model;
  std::vector<std::string> cameras, folders, videos;
};

// The tiny dataset's subject B walking, as one image folder and one video per camera, with its rig
// and an untrained tiny export (what these tests check is the plumbing, not the pose).
const Recording& tiny_recording() {
  static const Recording recording = [] {
    Recording r;
    // One folder per process: ctest runs each test in a process of its own, side by side.
    r.dir = fresh_dir("sequence_recording_" + std::to_string(::getpid()));
    static const std::string removed_at_exit = r.dir;
    std::atexit([] { fs::remove_all(removed_at_exit); });
    const core::Config config = tiny_training_config();
    write_untrained_checkpoint(config, r.dir + "/model.ckpt");
    export_model(r.dir + "/model.ckpt", r.dir + "/model.pt");
    r.model = r.dir + "/model.pt";
    r.rig = tiny_dataset_root() + "/labels/cameras/B.yaml";
    const std::string sequence = tiny_dataset_root() + "/processed/B/Walking-1/imageSequence";
    for (const auto& camera : geometry::read_rig_yaml(r.rig).cameras) {
      r.cameras.push_back(camera.name);
      r.folders.push_back(sequence + "/" + camera.name);
      std::vector<cv::Mat> frames;
      for (const auto& image : list_images(r.folders.back())) frames.push_back(cv::imread(image));
      r.videos.push_back(r.dir + "/" + camera.name + ".avi");
      write_video(r.videos.back(), frames, 50.0);
    }
    return r;
  }();
  return recording;
}

std::string joined(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& item : items) out += " '" + item + "'";
  return out;
}

// The recording's image folders copied into `dir`, for a test that damages some of its images.
std::vector<std::string> copied_folders(const Recording& r, const std::string& dir) {
  std::vector<std::string> folders;
  for (const auto& folder : r.folders) {
    folders.push_back(dir + "/" + fs::path(folder).filename().string());
    fs::copy(folder, folders.back());
  }
  return folders;
}

TEST(PredictSequence, VideosGiveEveryOutputWellFormed) {
  const Recording& r = tiny_recording();
  const std::string out = fresh_dir("sequence_cli_videos") + "/out";
  const auto result = run_command(kCli + " predict --threads 1 --device cpu --model " + r.model +
                                  " --rig " + r.rig + " --videos" + joined(r.videos) +
                                  " --out-dir " + out + " --overlay --bvh --trc");
  ASSERT_EQ(result.status, 0) << result.output;
  const int64_t frames = static_cast<int64_t>(list_images(r.folders[0]).size());
  EXPECT_NE(result.output.find(std::to_string(frames) + " frames in"), std::string::npos)
      << result.output;
  EXPECT_NE(result.output.find("frames/s"), std::string::npos);

  const auto rows = read_csv_rows(out + "/joints_3d.csv");
  ASSERT_EQ(static_cast<int64_t>(rows.size()), frames + 1);
  EXPECT_EQ(rows[0].size(), 5u + 3 * 17);
  EXPECT_EQ(rows[0][5], "RAnkle_x");
  for (int64_t f = 1; f <= frames; ++f) {
    EXPECT_EQ(rows[f][0], std::to_string(f - 1));
    EXPECT_NEAR(std::stod(rows[f][1]), (f - 1) / 50.0, 1e-9);  // the videos' 50 frames/s
    EXPECT_TRUE(rows[f][2] == "detected" || rows[f][2] == "tracked" || rows[f][2] == "lost");
  }

  const auto json = nlohmann::json::parse(read_bytes(out + "/sequence.json"));
  EXPECT_TRUE(json["unit"].is_null());  // the synthetic rig files state no unit
  EXPECT_NE(result.output.find("states no unit: taking its world unit to be millimetres"),
            std::string::npos);
  EXPECT_EQ(json["cameras"].size(), r.cameras.size());
  ASSERT_EQ(static_cast<int64_t>(json["frames"].size()), frames);
  const auto& first = json["frames"][0];
  EXPECT_EQ(first["views"].size(), r.cameras.size());
  EXPECT_EQ(first["joints_3d"].size(), 17u);
  EXPECT_EQ(first["views"][0]["confidence"].size(), 17u);
  EXPECT_GT(json["timing"]["frames_per_second"].get<double>(), 0.0);
  for (const char* stage : {"load", "decode", "crop", "network", "dlt", "write"})
    EXPECT_TRUE(json["timing"]["stages"].contains(stage)) << stage;

  const auto detections = read_csv_rows(out + "/detections_2d.csv");
  EXPECT_EQ(detections[0], (std::vector<std::string>{"frame", "camera", "joint", "u", "v",
                                                     "confidence", "reprojection_px"}));
  EXPECT_GT(detections.size(), 1u);
  // boxes.csv is what --boxes reads.
  EXPECT_NO_THROW(read_boxes_csv(out + "/boxes.csv", geometry::read_rig_yaml(r.rig).cameras));

  for (const auto& camera : r.cameras) {
    cv::VideoCapture overlay(out + "/overlay_" + camera + ".avi");
    ASSERT_TRUE(overlay.isOpened()) << camera;
    EXPECT_EQ(overlay.get(cv::CAP_PROP_FRAME_COUNT), frames);
  }
  EXPECT_EQ(static_cast<int64_t>(synth::read_bvh(out + "/motion.bvh").frames.size()), frames);
  EXPECT_EQ(static_cast<int64_t>(read_csv_rows(out + "/motion.trc").size()), 6 + frames);
  for (const auto& entry : fs::directory_iterator(out))
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << entry.path();
}

TEST(PredictSequence, FoldersTakeARangeAndSkipAnUnreadableFrame) {
  const Recording& r = tiny_recording();
  const std::string dir = fresh_dir("sequence_cli_folders");
  const std::vector<std::string> folders = copied_folders(r, dir);
  // Frame 2 of the second camera is a truncated JPEG.
  const std::string broken = list_images(folders[1])[2];
  write_bytes(broken, read_bytes(broken).substr(0, 200));
  const auto result =
      run_command(kCli + " predict --threads 1 --device cpu --model " + r.model + " --rig " +
                  r.rig + " --folders" + joined(folders) +
                  " --start 1 --step 1 --frames 3 --fps 10 --trc --out-dir " + dir + "/out");
  ASSERT_EQ(result.status, 0) << result.output;
  const auto rows = read_csv_rows(dir + "/out/joints_3d.csv");
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[1][0], "1");
  EXPECT_EQ(rows[2][0], "2");
  EXPECT_EQ(rows[2][2], "skipped");
  EXPECT_EQ(rows[2][5], "");  // no joints for a skipped frame
  EXPECT_EQ(rows[3][0], "3");
  EXPECT_NEAR(std::stod(rows[3][1]), 0.3, 1e-9);
  const auto json = nlohmann::json::parse(read_bytes(dir + "/out/sequence.json"));
  EXPECT_NE(json["frames"][1]["note"].get<std::string>().find(fs::path(broken).filename()),
            std::string::npos);
  EXPECT_NE(result.output.find("frame 2 skipped"), std::string::npos) << result.output;
}

TEST(PredictSequence, AMotionFileThatCannotBeMadeLeavesTheFolderAsItWas) {
  const Recording& r = tiny_recording();
  const std::string dir = fresh_dir("sequence_cli_no_motion");
  const std::vector<std::string> folders = copied_folders(r, dir);
  // Every image of the second camera is a truncated JPEG: every frame is skipped, so no frame
  // has its joints and a BVH cannot be made. The CSVs could, but are not written without it.
  for (const auto& image : list_images(folders[1]))
    write_bytes(image, read_bytes(image).substr(0, 200));
  const auto result = run_command(kCli + " predict --threads 1 --device cpu --model " + r.model +
                                  " --rig " + r.rig + " --folders" + joined(folders) +
                                  " --frames 2 --fps 10 --trc --bvh --out-dir " + dir + "/out");
  EXPECT_NE(result.status, 0) << result.output;
  EXPECT_NE(result.output.find("no frame has all its joints finite"), std::string::npos)
      << result.output;
  ASSERT_TRUE(fs::is_directory(dir + "/out"));
  EXPECT_TRUE(fs::is_empty(dir + "/out"));
}

TEST(PredictSequence, BadInputsAreRefusedBeforeAnythingIsWritten) {
  const Recording& r = tiny_recording();
  const std::string dir = fresh_dir("sequence_cli_bad");
  const std::string base = kCli + " predict --threads 1 --device cpu --model " + r.model +
                           " --rig " + r.rig + " --out-dir " + dir + "/out";
  std::vector<std::string> short_videos = r.videos;
  std::vector<cv::Mat> frames;
  cv::VideoCapture capture(r.videos[0]);
  for (cv::Mat frame; capture.read(frame);) frames.push_back(frame.clone());
  frames.pop_back();
  short_videos[0] = dir + "/short.avi";
  write_video(short_videos[0], frames, 50.0);

  struct Case {
    std::string arguments, message;
  };
  const std::vector<Case> cases = {
      {" --videos" + joined(short_videos), "differ in length or frame rate"},
      {" --videos" + joined(r.videos) + " --cameras nobody," + r.cameras[1] + "," + r.cameras[2],
       "nobody"},
      {" --videos" + joined({r.videos[0], r.videos[1]}), "2 input(s) for 3 camera(s)"},
      {" --folders" + joined(r.folders) + " --bvh", "--bvh and --trc need the frame rate"},
      {" --videos" + joined(r.videos) + " --start 1000", "past the end"},
      {" --videos" + joined(r.videos) + " --folders" + joined(r.folders), "give one of"},
      {" --videos" + joined(r.videos) + " --foreground-overlap 1.5",
       "--foreground-overlap must be in [0, 1]"},
  };
  for (const auto& c : cases) {
    const auto result = run_command(base + c.arguments);
    EXPECT_NE(result.status, 0) << c.arguments;
    EXPECT_NE(result.output.find(c.message), std::string::npos) << c.arguments << "\n"
                                                                << result.output;
    EXPECT_FALSE(fs::exists(dir + "/out")) << c.arguments;
  }
}

TEST(PredictSequence, GivenBoxesAreCroppedAsGiven) {
  const Recording& r = tiny_recording();
  const std::string dir = fresh_dir("sequence_cli_boxes");
  // Boxes for frames 0 and 1 only, the second camera left out of frame 1.
  std::ofstream(dir + "/boxes.csv") << "frame,camera,top,left,bottom,right\n"
                                    << "0," << r.cameras[0] << ",10,20,100,120\n"
                                    << "0," << r.cameras[1] << ",5,5,110,150\n"
                                    << "1," << r.cameras[0] << ",12,22,102,122\n"
                                    << "1," << r.cameras[2] << ",0,0,119,159\n";
  const auto result =
      run_command(kCli + " predict --threads 1 --device cpu --model " + r.model + " --rig " +
                  r.rig + " --videos" + joined(r.videos) + " --frames 3 --boxes " + dir +
                  "/boxes.csv --out-dir " + dir + "/out");
  ASSERT_EQ(result.status, 0) << result.output;
  const auto json = nlohmann::json::parse(read_bytes(dir + "/out/sequence.json"));
  EXPECT_EQ(json["frames"][0]["status"], "boxes");
  EXPECT_EQ(json["frames"][0]["boxes"][0], (nlohmann::json{10.0, 20.0, 100.0, 120.0}));
  EXPECT_TRUE(json["frames"][0]["boxes"][2].is_null());
  EXPECT_TRUE(json["frames"][1]["boxes"][1].is_null());
  // The view left out has no detections (its crop was black); the others have theirs.
  for (const auto& [joint, confidence] : json["frames"][1]["views"][1]["confidence"].items()) {
    EXPECT_TRUE(confidence.is_null()) << joint;
    EXPECT_TRUE(json["frames"][1]["views"][1]["joints_2d"][joint][0].is_null()) << joint;
    EXPECT_TRUE(json["frames"][1]["views"][0]["confidence"][joint].is_number()) << joint;
  }
  EXPECT_FALSE(json["frames"][1]["views"][1]["confidence"].empty());
  // Frame 2 has no box: it is tracked from frame 1 (the untrained model may lose the track, and
  // the note then says so).
  const auto& third = json["frames"][2];
  EXPECT_TRUE(third["status"] == "tracked" ||
              third["note"].get<std::string>().rfind("track lost", 0) == 0)
      << third.dump();
  // The boxes written back are the boxes given, then the tracked frame's.
  const auto given = read_csv_rows(dir + "/boxes.csv"),
             written = read_csv_rows(dir + "/out/boxes.csv");
  ASSERT_GT(written.size(), given.size());
  EXPECT_EQ(std::vector<std::vector<std::string>>(written.begin(), written.begin() + given.size()),
            given);
  EXPECT_EQ(written[given.size()][0], "2");
}

TEST(PredictSequence, RunsOnThePanopticStudiosImagesAndCalibration) {
  const std::string data = MVPOSE_SHARED_DIR "/data/real/panoptic-multiview-demo";
  if (!fs::exists(data)) GTEST_SKIP() << data << " is absent (the shared real-data fixtures)";
  const Recording& r = tiny_recording();
  const std::string dir = fresh_dir("sequence_cli_panoptic");
  // Three of the five cameras: the tiny model's fusion is built for three views.
  const std::vector<std::string> cameras = {"00_03", "00_12", "00_23"};
  geometry::write_rig_yaml(data::import_panoptic(data + "/camera_parameters.json", cameras),
                           dir + "/rig.yaml");
  std::vector<std::string> folders;
  for (const auto& camera : cameras) folders.push_back(data + "/" + camera);
  const auto result =
      run_command(kCli + " predict --threads 1 --device cpu --model " + r.model + " --rig " + dir +
                  "/rig.yaml --folders" + joined(folders) + " --fps 30 --out-dir " + dir + "/out");
  ASSERT_EQ(result.status, 0) << result.output;
  const auto json = nlohmann::json::parse(read_bytes(dir + "/out/sequence.json"));
  ASSERT_EQ(json["frames"].size(), 5u);
  ASSERT_EQ(json["unit"], "mm");
  ASSERT_EQ(json["cameras"], nlohmann::json(cameras));
  // The cameras as the Panoptic file states them, projected by OpenCV: independent of the
  // importer and of mvpose's cameras.
  const auto source = testing::read_panoptic_cameras(data + "/camera_parameters.json", cameras);
  for (const auto& frame : json["frames"]) {
    EXPECT_NE(frame["status"], "skipped");
    std::vector<std::string> joints;
    std::vector<cv::Point3d> world_cm;
    for (const auto& [joint, xyz] : frame["joints_3d"].items()) {
      ASSERT_TRUE(xyz[0].is_number() && xyz[1].is_number() && xyz[2].is_number()) << joint;
      joints.push_back(joint);
      world_cm.emplace_back(xyz[0].get<double>() / 10, xyz[1].get<double>() / 10,
                            xyz[2].get<double>() / 10);
    }
    ASSERT_EQ(frame["views"].size(), cameras.size());
    for (size_t c = 0; c < cameras.size(); ++c) {
      const auto& view = frame["views"][c];
      std::vector<cv::Point2d> reprojected;
      cv::projectPoints(world_cm, source[c].rvec, source[c].tvec, source[c].K, source[c].dist,
                        reprojected);
      double distance_sum = 0;
      for (size_t j = 0; j < joints.size(); ++j) {
        // In front of the camera and inside its 1920x1080 image.
        const cv::Vec3d camera_point =
            source[c].R * cv::Vec3d(world_cm[j].x, world_cm[j].y, world_cm[j].z) + source[c].tvec;
        EXPECT_GT(camera_point[2], 0) << cameras[c] << " " << joints[j];
        EXPECT_TRUE(reprojected[j].x >= 0 && reprojected[j].x < 1920 && reprojected[j].y >= 0 &&
                    reprojected[j].y < 1080)
            << cameras[c] << " " << joints[j] << " at " << reprojected[j];
        // The detection: a finite pixel of the image, mapped back from its crop.
        const auto& uv = view["joints_2d"][joints[j]];
        ASSERT_TRUE(uv[0].is_number() && uv[1].is_number()) << joints[j];
        EXPECT_TRUE(uv[0].get<double>() >= 0 && uv[0].get<double>() < 1920 &&
                    uv[1].get<double>() >= 0 && uv[1].get<double>() < 1080)
            << cameras[c] << " " << joints[j] << " detected at " << uv;
        distance_sum += std::hypot(reprojected[j].x - uv[0].get<double>(),
                                   reprojected[j].y - uv[1].get<double>());
      }
      // The reprojection error the outputs state is the one the file's own cameras give.
      EXPECT_NEAR(frame["views_reprojection_px"][c].get<double>(), distance_sum / joints.size(),
                  1e-2)
          << cameras[c];
    }
  }
}

}  // namespace
}  // namespace mvpose::deploy
