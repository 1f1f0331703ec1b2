// `mvpose viz predictions` (the paper's Figure 4) and `mvpose viz novel-views` (Figure 5).

#include <memory>
#include <string>
#include <utility>

#include "command.h"
#include "commands.h"
#include "deploy/figures.h"

namespace mvpose::apps {
namespace {

// A figure command: `name` under `viz`, its request (writing `out` by default) and the options
// every figure takes; the caller adds its own options and callback.
std::pair<CLI::App*, std::shared_ptr<deploy::FigureRequest>> add_figure_command(
    CLI::App& viz, const std::string& name, const std::string& description,
    const std::string& out) {
  auto request = std::make_shared<deploy::FigureRequest>();
  request->out = out;
  CLI::App* command = viz.add_subcommand(name, description);
  command->add_option("--checkpoint,-m", request->model, "checkpoint or export")->required();
  command->add_option("--config,-c", request->config,
                      "config for data.* and val.* (default: the run's own); samples from val.*");
  command->add_option("--seed", request->seed, "seed of the sample choice")->capture_default_str();
  command->add_option("--out,-o", request->out, "PNG to write")->capture_default_str();
  command->add_option("--threads", request->threads, "LibTorch threads (0: all cores)")
      ->capture_default_str();
  command->add_option("overrides", request->overrides, "config overrides, key.sub=value")
      ->type_name("KEY=VALUE");
  return {command, request};
}

}  // namespace

void setup_viz_model(CLI::App& viz) {
  auto [predictions, grid] = add_figure_command(
      viz, "predictions",
      "Input crop, ground truth and prediction per view for random test samples (the paper's "
      "Figure 4)",
      "predictions.png");
  predictions->add_option("--samples", grid->samples, "samples (rows)")->capture_default_str();
  predictions->callback([grid = grid] { deploy::write_prediction_grid(*grid); });

  auto [views, novel] = add_figure_command(
      viz, "novel-views",
      "Canonical fusion: decode one sample's p3D for cameras rolled about their axis and moved "
      "around the subject (the paper's Figure 5)",
      "novel_views.png");
  views->add_option("--index", novel->index, "sample of the split (default: random)");
  views->add_option("--view", novel->view, "the view to roll and move")->capture_default_str();
  views->callback([novel = novel] { deploy::write_novel_views(*novel); });
}

}  // namespace mvpose::apps
