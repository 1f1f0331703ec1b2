// `mvpose viz sample`: a dataset sample after the pipeline (crops, projected joints, bones) as a
// PNG, from a config'd dataset and index, or from a rig file, one image per camera and a 3D point.

#include <spdlog/spdlog.h>

#include <sstream>

#include "command.h"
#include "commands.h"
#include "core/error.h"
#include "core/options.h"
#include "data/dataset.h"
#include "data/pipeline.h"
#include "data/visualize.h"
#include "geometry/camera.h"

namespace mvpose::apps {
namespace {

struct VizSampleArgs {
  ConfigArgs config;
  int64_t index = 0;
  bool augment = false;
  uint64_t seed = 0;
  std::string out = "sample.png";
  std::string rig;
  std::vector<std::string> images;
  std::vector<double> point;
  double extent = 2000.0;
};

core::Schema viz_sample_schema() {
  core::Schema schema;
  core::declare_options<data::DatasetOptions>(schema, "data");
  core::declare_options<data::PipelineOptions>(schema, "data");
  return schema;
}

void run_viz_sample(const VizSampleArgs& args) {
  const auto resolved = resolve_config(viz_sample_schema(), args.config);
  if (!resolved) return;
  const core::Config& config = *resolved;
  data::PipelineOptions pipeline_options =
      core::read_options<data::PipelineOptions>(config, "data");
  pipeline_options.augment = args.augment;
  const data::Pipeline pipeline(pipeline_options);
  if (!args.rig.empty()) {
    const geometry::Rig rig = geometry::read_rig_yaml(args.rig);
    if (!args.point.empty() && args.point.size() != 3)
      throw Error("--point needs three numbers x,y,z (world units of the rig)");
    const Eigen::Vector3d point =
        args.point.empty() ? geometry::rig_look_at_point(rig)
                           : Eigen::Vector3d(args.point[0], args.point[1], args.point[2]);
    spdlog::info("cropping around ({:.1f}, {:.1f}, {:.1f}), cube of side {}", point.x(), point.y(),
                 point.z(), args.extent);
    const auto sample = pipeline.process(
        data::raw_sample_around_point(rig, args.images, point, args.extent), args.seed);
    data::write_sample_png(sample, nullptr, pipeline_options, args.out);
  } else {
    const auto dataset =
        data::make_dataset(core::read_options<data::DatasetOptions>(config, "data"));
    if (args.index < 0 || static_cast<size_t>(args.index) >= dataset->size())
      throw Error("--index " + std::to_string(args.index) + " is outside the dataset's " +
                  std::to_string(dataset->size()) + " samples");
    const auto sample = pipeline.process(dataset->get(static_cast<size_t>(args.index)), args.seed);
    spdlog::info("sample {}: {}", args.index, sample.id.to_string());
    data::write_sample_png(sample, &dataset->joints(), pipeline_options, args.out);
  }
  spdlog::info("wrote {}", args.out);
}

}  // namespace

void setup_viz_sample(CLI::App& viz) {
  auto args = std::make_shared<VizSampleArgs>();
  auto* command = viz.add_subcommand(
      "sample", "Draw one sample's crops with projected joints (dataset from data.*, or --rig)");
  add_config_options(command, args->config);
  command->add_option("--index", args->index, "sample index in the dataset")->capture_default_str();
  command->add_flag("--augment", args->augment, "apply the training augmentation");
  command->add_option("--seed", args->seed, "augmentation seed")->capture_default_str();
  command->add_option("--out,-o", args->out, "PNG to write")->capture_default_str();
  command->add_option("--rig", args->rig, "rig YAML instead of a dataset (with --images)");
  command->add_option("--images", args->images, "one image per rig camera, in rig order")
      ->delimiter(',');
  command->add_option("--point", args->point, "x,y,z to crop around (default: where the rig looks)")
      ->delimiter(',');
  command->add_option("--extent", args->extent, "side of the cube around the point (world units)")
      ->capture_default_str();
  command->callback([args] { run_viz_sample(*args); });
}

}  // namespace mvpose::apps
