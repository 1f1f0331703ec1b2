// `mvpose predict`: 3D joints from an export and a rig file, for one image per camera or for a
// recording (one video or image folder per camera) with tracking.

#include "deploy/predict.h"

#include <spdlog/spdlog.h>

#include "command.h"
#include "commands.h"
#include "core/error.h"
#include "deploy/sequence.h"

namespace mvpose::apps {
namespace {

struct PredictArgs {
  deploy::PredictRequest request;
  deploy::SequenceRequest sequence;
  std::vector<std::string> boxes;
};

}  // namespace

void setup_predict(CLI::App& app) {
  auto args = std::make_shared<PredictArgs>();
  auto& request = args->request;
  auto& sequence = args->sequence;
  auto* command = app.add_subcommand(
      "predict",
      "3D joints (world units of the rig) from an exported model and a rig calibration: of one "
      "image per camera (--images: JSON), or of a recording, one video (--videos) or image folder "
      "(--folders) per camera, the person found and tracked (--out-dir: CSV, JSON, overlays, "
      "BVH, TRC)");
  command->add_option("--model,-m", request.model, "export (mvpose export) or checkpoint")
      ->required();
  command->add_option("--rig", request.rig, "rig calibration YAML")->required();
  command
      ->add_option("--cameras", request.cameras,
                   "rig camera names of the inputs (default: all, in rig order)")
      ->delimiter(',');
  command->add_option("--threads", request.threads, "LibTorch threads (0: all cores)")
      ->capture_default_str();
  command->add_option("--device", request.device, "auto|cpu|cuda|cuda:N")->capture_default_str();

  const std::string frame = "One frame";
  command->add_option("--images", request.images, "one image per camera, in camera order")
      ->group(frame);
  command
      ->add_option("--bbox", args->boxes,
                   "person box per image as top,left,bottom,right (default: whole images)")
      ->group(frame);
  command->add_option("--out,-o", request.json_out, "JSON to write (default: stdout)")
      ->group(frame);
  command->add_option("--png", request.png_out, "PNG of the crops with the 2D detections")
      ->group(frame);

  const std::string recording = "A recording";
  command->add_option("--videos", sequence.videos, "one video per camera, in camera order")
      ->group(recording);
  command->add_option("--folders", sequence.folders, "one image folder per camera, in order")
      ->group(recording);
  command
      ->add_option("--out-dir", sequence.out_dir,
                   "folder for joints_3d.csv, detections_2d.csv, boxes.csv, sequence.json")
      ->group(recording);
  // A recording's option whose default the help shows.
  const auto recording_option = [&](const char* name, auto& field, const char* description) {
    command->add_option(name, field, description)->capture_default_str()->group(recording);
  };
  recording_option("--start", sequence.range.start, "first frame (0-based)");
  recording_option("--frames", sequence.range.frames, "frames to predict (0: to the end)");
  recording_option("--step", sequence.range.step, "predict every step-th frame");
  command
      ->add_option("--fps", sequence.fps,
                   "frame rate of image folders and of videos that state none")
      ->group(recording);
  command
      ->add_option("--boxes", sequence.boxes_csv,
                   "CSV frame,camera,top,left,bottom,right of the person per frame (default: "
                   "found and tracked)")
      ->group(recording);
  command->add_flag("--overlay", sequence.overlay, "write overlay_<camera>.avi per camera")
      ->group(recording);
  command->add_flag("--bvh", sequence.bvh, "write motion.bvh (the skeleton's rotations)")
      ->group(recording);
  command->add_flag("--trc", sequence.trc, "write motion.trc (OpenSim markers)")->group(recording);
  auto& tracking = sequence.tracking;
  recording_option("--box-margin", tracking.box_margin,
                   "tracking: margin around the reprojected joints, of their extent");
  recording_option("--lost-reprojection", tracking.lost_reprojection,
                   "tracking: lost above this mean reprojection error, a fraction of the crop");
  recording_option("--min-confidence", tracking.min_confidence,
                   "tracking: lost below this mean detection confidence (0: never)");
  recording_option("--foreground-overlap", tracking.foreground_overlap,
                   "tracking: lost when the crops hold less than this share of the foreground's "
                   "box in most views (0: never)");
  recording_option("--background-frames", tracking.background_frames,
                   "detection: frames whose median is each camera's background (0: none)");
  recording_option(
      "--refine-passes", tracking.refine_passes,
      "detection: passes around the pose found, at the training scale, until it holds");
  recording_option("--body-size", tracking.body_size_mm,
                   "detection: side of the cube around the pelvis to crop, millimetres");
  recording_option("--skeleton-length", tracking.skeleton_length_mm,
                   "detection and tracking: crops hold a skeleton of 0.85-1.2 times this sum of "
                   "bone lengths, millimetres (-1: a typical adult's, 0: any)");

  command->callback([args] {
    const auto& request = args->request;
    auto& sequence = args->sequence;
    const int inputs =
        !request.images.empty() + !sequence.videos.empty() + !sequence.folders.empty();
    if (inputs != 1)
      throw Error("give one of --images (one frame), --videos or --folders (a recording)");
    if (request.images.empty()) {
      if (!args->boxes.empty() || !request.json_out.empty() || !request.png_out.empty())
        throw Error(
            "--bbox, --out and --png are for one frame (--images); a recording takes "
            "--boxes and --out-dir");
      sequence.model = request.model;
      sequence.rig = request.rig;
      sequence.cameras = request.cameras;
      sequence.threads = request.threads;
      sequence.device = request.device;
      deploy::run_sequence(sequence);
      spdlog::info("wrote {}", sequence.out_dir);
      return;
    }
    args->request.boxes.clear();
    for (const auto& box : args->boxes) args->request.boxes.push_back(deploy::parse_box(box));
    deploy::run_predict(args->request);
    if (!request.json_out.empty()) spdlog::info("wrote {}", request.json_out);
    if (!request.png_out.empty()) spdlog::info("wrote {}", request.png_out);
  });
}

}  // namespace mvpose::apps
