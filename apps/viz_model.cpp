// `mvpose viz predictions` (the paper's Figure 4) and `mvpose viz novel-views` (Figure 5).

#include "command.h"
#include "commands.h"
#include "deploy/figures.h"

namespace mvpose::apps {
namespace {

void add_figure_options(CLI::App* command, deploy::FigureRequest& request) {
  command->add_option("--checkpoint,-m", request.model, "checkpoint or export")->required();
  command->add_option("--config,-c", request.config,
                      "config for data.* and val.* (default: the run's own); samples from val.*");
  command->add_option("--seed", request.seed, "seed of the sample choice")->capture_default_str();
  command->add_option("--out,-o", request.out, "PNG to write")->capture_default_str();
  command->add_option("--threads", request.threads, "LibTorch threads (0: all cores)")
      ->capture_default_str();
  command->add_option("overrides", request.overrides, "config overrides, key.sub=value")
      ->type_name("KEY=VALUE");
}

}  // namespace

void setup_viz_model(CLI::App& viz) {
  auto grid = std::make_shared<deploy::FigureRequest>();
  grid->out = "predictions.png";
  auto* predictions =
      viz.add_subcommand("predictions",
                         "Input crop, ground truth and prediction per view for random test samples "
                         "(the paper's Figure 4)");
  add_figure_options(predictions, *grid);
  predictions->add_option("--samples", grid->samples, "samples (rows)")->capture_default_str();
  predictions->callback([grid] { deploy::write_prediction_grid(*grid); });

  auto novel = std::make_shared<deploy::FigureRequest>();
  novel->out = "novel_views.png";
  auto* views =
      viz.add_subcommand("novel-views",
                         "Canonical fusion: decode one sample's p3D for cameras rolled about their "
                         "axis and moved around the subject (the paper's Figure 5)");
  add_figure_options(views, *novel);
  views->add_option("--index", novel->index, "sample of the split (default: random)");
  views->add_option("--view", novel->view, "the view to roll and move")->capture_default_str();
  views->callback([novel] { deploy::write_novel_views(*novel); });
}

}  // namespace mvpose::apps
