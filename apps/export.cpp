// `mvpose export`: a training checkpoint as one deployable file (also readable by torch.load).

#include <spdlog/spdlog.h>

#include "command.h"
#include "commands.h"
#include "deploy/model_file.h"

namespace mvpose::apps {
void setup_export(CLI::App& app) {
  auto checkpoint = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto* command = app.add_subcommand(
      "export",
      "Write a checkpoint as a self-contained model file (weights, config, joint "
      "names, input size, normalisation) that torch.load also reads");
  command->add_option("--checkpoint,-m", *checkpoint, "checkpoint (.ckpt) of a run")->required();
  command->add_option("--out,-o", *out, "model file to write (e.g. model.pt)")->required();
  command->callback([checkpoint, out] {
    deploy::export_model(*checkpoint, *out);
    spdlog::info("wrote {}", *out);
  });
}

}  // namespace mvpose::apps
