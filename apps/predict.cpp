// `mvpose predict`: 3D joints from an export, a rig file and one image per camera.

#include "deploy/predict.h"

#include <spdlog/spdlog.h>

#include "command.h"
#include "commands.h"

namespace mvpose::apps {
namespace {

struct PredictArgs {
  deploy::PredictRequest request;
  std::vector<std::string> boxes;
};

}  // namespace

void setup_predict(CLI::App& app) {
  auto args = std::make_shared<PredictArgs>();
  auto& request = args->request;
  auto* command =
      app.add_subcommand("predict",
                         "3D joints (JSON, world units of the rig) from an exported model, a rig "
                         "calibration and one image per camera");
  command->add_option("--model,-m", request.model, "export (mvpose export) or checkpoint")
      ->required();
  command->add_option("--rig", request.rig, "rig calibration YAML")->required();
  command->add_option("--images", request.images, "one image per camera, in camera order")
      ->required();
  command
      ->add_option("--cameras", request.cameras,
                   "rig camera names of the images (default: all, in rig order)")
      ->delimiter(',');
  command->add_option("--bbox", args->boxes,
                      "person box per image as top,left,bottom,right (default: whole images)");
  command->add_option("--out,-o", request.json_out, "JSON to write (default: stdout)");
  command->add_option("--png", request.png_out, "PNG of the crops with the 2D detections");
  command->add_option("--threads", request.threads, "LibTorch threads (0: all cores)")
      ->capture_default_str();
  command->add_option("--device", request.device, "auto|cpu|cuda|cuda:N")->capture_default_str();
  command->callback([args] {
    args->request.boxes.clear();
    for (const auto& box : args->boxes) args->request.boxes.push_back(deploy::parse_box(box));
    deploy::run_predict(args->request);
    if (!args->request.json_out.empty()) spdlog::info("wrote {}", args->request.json_out);
    if (!args->request.png_out.empty()) spdlog::info("wrote {}", args->request.png_out);
  });
}

}  // namespace mvpose::apps
