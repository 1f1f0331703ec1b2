#include "deploy/evaluation.h"

#include <spdlog/spdlog.h>

#include <set>
#include <sstream>

#include "core/device.h"
#include "core/error.h"
#include "core/io.h"
#include "core/options.h"
#include "data/dataset.h"
#include "data/loader.h"
#include "deploy/model_file.h"
#include "eval/evaluator.h"
#include "train/batchnorm_statistics.h"
#include "train/trainer.h"

namespace mvpose::deploy {
namespace {

// The cameras a model can be evaluated on. Fusion (and canonical fusion that concatenates views)
// is built for its number of views: another count is refused. Fusion on the same count of other
// cameras runs, with a warning: its weights are tied to the training cameras' positions.
void check_cameras(const LoadedModel& model, const std::vector<std::string>& cameras, int views) {
  const models::FusionOptions& fusion = model.model->options().fusion;
  if (fusion.tied_to_views() && views != fusion.views)
    throw Error(model.path + ": model.fusion=" + core::enum_name(fusion.kind) + " is built for " +
                std::to_string(fusion.views) + " views (its training rig); the evaluation split " +
                "has " + std::to_string(views) + ". Evaluate it on " +
                std::to_string(fusion.views) + " cameras" +
                (fusion.kind == models::FusionKind::kCanonical ? ", or train with "
                                                                 "model.ftl.combine=mean"
                                                               : ""));
  if (fusion.kind == models::FusionKind::kFusion && !cameras.empty() &&
      cameras != model.training_cameras)
    spdlog::warn(
        "fusion was trained on cameras [{}]; on other cameras its view-specific "
        "weights see a rig they were not built for",
        fmt::join(model.training_cameras, ","));
}

// The model's BatchNorm statistics averaged over request.bn_batches batches of the training split
// of `config`, drawn as the trainer draws its first epoch.
void reestimate_batchnorm_on_training_split(LoadedModel* model, const core::Config& config,
                                            const EvalRequest& request, torch::Device device) {
  const auto train_set = std::shared_ptr<const data::Dataset>(
      data::make_dataset(core::read_options<data::DatasetOptions>(config, "data")));
  data::PipelineOptions pipeline = model->pipeline;
  pipeline.augment = core::read_options<train::TrainerOptions>(config, "train").augment;
  data::Loader loader(train_set, data::Pipeline(pipeline), train::training_loader_options(config));
  const train::BatchNormEstimate estimate =
      train::reestimate_batchnorm(model->model, loader, 0, request.bn_batches, device);
  spdlog::info("BatchNorm statistics of {} layers re-estimated over {} training batches",
               estimate.layers, estimate.batches);
}

}  // namespace

std::string results_tables(const std::vector<eval::Results>& results) {
  using eval::MarkdownOptions;
  using eval::TableLayout;
  using eval::TableMetric;
  std::ostringstream out;
  auto table = [&](const std::string& title, TableLayout layout, TableMetric metric) {
    MarkdownOptions options;
    options.layout = layout;
    options.metric = metric;
    out << "**" << title << "**\n\n" << eval::results_markdown(results, options) << "\n";
  };
  table("3D-MPJPE (mm, world frame, no alignment) per action", TableLayout::kActions,
        TableMetric::kMpjpe);
  bool split = false;
  for (const auto& r : results) split = split || r.mpjpe.per_split.size() > 1;
  if (split)
    table("3D-MPJPE (mm) per action of seen and unseen subjects", TableLayout::kSplitActions,
          TableMetric::kMpjpe);
  table("Root-relative 3D-MPJPE (mm, pelvis-aligned) per action", TableLayout::kActions,
        TableMetric::kMpjpeRootRelative);
  table("P-MPJPE (mm, after a similarity transform) per action", TableLayout::kActions,
        TableMetric::kMpjpeProcrustes);
  table("N-MPJPE (mm, root-relative, after scaling) per action", TableLayout::kActions,
        TableMetric::kMpjpeScaled);
  table("PCK3D at 150 mm (%, root-relative) per action", TableLayout::kActions,
        TableMetric::kPck3d);
  table("AUC of PCK3D over 0-150 mm (%, root-relative) per action", TableLayout::kActions,
        TableMetric::kAuc3d);
  table("3D-MPJPE (mm) per joint", TableLayout::kJoints, TableMetric::kMpjpe);
  table("2D-MPJPE (crop pixels) per camera", TableLayout::kCameras, TableMetric::kMpjpe2d);
  bool visibility = false;
  for (const auto& r : results) visibility = visibility || r.mpjpe_2d_hidden.overall.count > 0;
  if (visibility) {
    table("2D-MPJPE (crop pixels) per camera, joints seen in the view", TableLayout::kCameras,
          TableMetric::kMpjpe2dVisible);
    table(
        "2D-MPJPE (crop pixels) per camera, joints hidden in the view (by a nearer surface or "
        "outside the image)",
        TableLayout::kCameras, TableMetric::kMpjpe2dHidden);
  }
  return out.str();
}

core::Config evaluation_config(const LoadedModel& model, const std::string& config_file,
                               const std::vector<std::string>& overrides) {
  return config_file.empty()
             ? core::Config::from_yaml_text(train::run_schema(), model.config.to_yaml(false),
                                            model.path + " (saved config)", overrides)
             : core::Config::resolve(train::run_schema(), config_file, overrides);
}

EvalReport evaluate_model(const EvalRequest& request) {
  core::set_threads(request.threads);
  const torch::Device device = core::resolve_device(request.device);
  LoadedModel model = load_model(request.model);
  std::vector<std::string> overrides = request.overrides;
  if (!request.cameras.empty()) {
    std::string list = "[";
    for (size_t i = 0; i < request.cameras.size(); ++i) list += (i ? "," : "") + request.cameras[i];
    overrides.push_back("val.cameras=" + list + "]");
  }
  const core::Config config = evaluation_config(model, request.config, overrides);
  if (core::read_options<train::ValidationOptions>(config, "val").subjects.empty())
    throw Error(
        "eval: no evaluation split; set val.subjects (in --config or as "
        "val.subjects=[S9,S11])");
  const auto dataset = std::shared_ptr<const data::Dataset>(
      data::make_dataset(train::validation_dataset_options(config)));
  check_cameras(model, request.cameras, dataset->views());

  data::LoaderOptions loader_options = core::read_options<data::LoaderOptions>(config, "data");
  loader_options.shuffle = false;
  loader_options.pin_memory = device.is_cuda();
  data::PipelineOptions pipeline = model.pipeline;
  pipeline.augment = false;
  data::Loader loader(dataset, data::Pipeline(pipeline), loader_options);
  model.model->to(device);
  if (request.bn_batches > 0)
    reestimate_batchnorm_on_training_split(&model, config, request, device);
  model.model->fold_batchnorm();  // inference only from here: the same outputs, faster
  if (device.is_cpu()) model.model->use_channels_last();
  eval::EvaluatorOptions evaluator;
  evaluator.device = device;
  evaluator.root = dataset->joints().root;
  evaluator.joint_names = dataset->joints().joints;
  evaluator.max_batches = core::read_options<train::ValidationOptions>(config, "val").max_batches;
  evaluator.progress = request.progress;
  const eval::ResultsAccumulator accumulated = eval::Evaluator(evaluator).run(model.model, loader);
  if (loader.skipped() > 0)
    spdlog::warn("eval: skipped {} bad sample(s); first: {}", loader.skipped(),
                 loader.first_skip_message());

  const auto trained_subjects = model.config.get_string_list("data.subjects");
  const std::set<std::string> seen(trained_subjects.begin(), trained_subjects.end());
  EvalReport report;
  report.results = accumulated.summarize(
      request.name.empty() ? models::paper_name(model.model->options().fusion.kind) : request.name,
      seen);
  report.markdown = results_tables({report.results});
  if (!request.json_out.empty()) eval::write_results_json(request.json_out, {report.results});
  if (!request.markdown_out.empty())
    core::write_string_atomic(request.markdown_out, report.markdown);
  spdlog::info("{} samples: 3D-MPJPE {:.2f} mm, root-relative {:.2f} mm, 2D-MPJPE {:.2f} px",
               report.results.samples, report.results.mpjpe.overall.mean,
               report.results.mpjpe_root_relative.overall.mean,
               report.results.mpjpe_2d.overall.mean);
  spdlog::info("P-MPJPE {:.2f} mm, N-MPJPE {:.2f} mm, PCK3D@150mm {:.1f}%, AUC {:.1f}%",
               report.results.mpjpe_procrustes.overall.mean,
               report.results.mpjpe_scaled.overall.mean, report.results.pck3d.overall.mean,
               report.results.auc3d.overall.mean);
  if (report.results.mpjpe_2d_hidden.overall.count > 0)
    spdlog::info("2D-MPJPE over the joints seen in a view {:.2f} px, over those hidden {:.2f} px",
                 report.results.mpjpe_2d_visible.overall.mean,
                 report.results.mpjpe_2d_hidden.overall.mean);
  return report;
}

}  // namespace mvpose::deploy
