// `mvpose eval`: MPJPE tables of a checkpoint or export on an evaluation split.

#include <iostream>

#include "command.h"
#include "commands.h"
#include "deploy/evaluation.h"

namespace mvpose::apps {
void setup_eval(CLI::App& app) {
  auto request = std::make_shared<deploy::EvalRequest>();
  auto* command = app.add_subcommand(
      "eval",
      "3D-MPJPE (absolute, root-relative) per action/subject/split and 2D-MPJPE per "
      "camera of a checkpoint or export, as JSON and markdown tables");
  command->add_option("--checkpoint,-m", request->model, "checkpoint (.ckpt) or export")
      ->required();
  command->add_option("--config,-c", request->config,
                      "config for data.* and val.* (default: the run's own)");
  command
      ->add_option("--cameras", request->cameras,
                   "evaluate on these cameras (e.g. 2,4,6,8) instead of the training ones")
      ->delimiter(',');
  command->add_option("--name", request->name, "row title (default: the fusion kind)");
  command->add_option("--json", request->json_out, "write the results as JSON");
  command->add_option("--markdown", request->markdown_out, "write the tables as markdown");
  command
      ->add_option("--bn-batches", request->bn_batches,
                   "re-estimate BatchNorm's statistics over this many training batches first "
                   "(0: the model's own)")
      ->capture_default_str();
  command->add_option("--threads", request->threads, "LibTorch threads (0: all cores)")
      ->capture_default_str();
  command->add_option("--device", request->device, "auto|cpu|cuda|cuda:N")->capture_default_str();
  command->add_option("overrides", request->overrides, "config overrides, key.sub=value")
      ->type_name("KEY=VALUE");
  command->callback([request] { std::cout << deploy::evaluate_model(*request).markdown; });
}

}  // namespace mvpose::apps
