#include "deploy/evaluation.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <filesystem>

#include "core/error.h"
#include "data/dataset.h"
#include "data/pipeline.h"
#include "deploy/model_file.h"
#include "deploy_fixture.h"
#include "eval/evaluator.h"
#include "geometry/camera_tensors.h"
#include "train/batchnorm_statistics.h"
#include "train/trainer.h"

namespace mvpose::deploy {
namespace {

namespace fs = std::filesystem;
using namespace mvpose::testing;  // NOLINT: the fixtures and helpers of every deploy test

// Mean joint distance by plain loops, for comparison with the library's tensor code.
double mean_distance(const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b) {
  double sum = 0.0;
  for (int j = 0; j < a.cols(); ++j) sum += (a.col(j) - b.col(j)).norm();
  return sum / a.cols();
}

Eigen::Matrix3Xd joints_of(const torch::Tensor& joints) {  // [J, 3]
  return geometry::to_eigen(joints).transpose();
}

// Mean of `values` (0 for none).
double mean_of(const std::vector<double>& values) {
  double sum = 0.0;
  for (const double v : values) sum += v;
  return values.empty() ? 0.0 : sum / values.size();
}

TEST(Evaluation, TablesHoldTheErrorsOfEachSampleByAction) {
  const std::string dir = fresh_dir("eval_known");
  const core::Config config = tiny_training_config();
  write_untrained_checkpoint(config, dir + "/model.ckpt");

  EvalRequest request;
  request.model = dir + "/model.ckpt";
  request.threads = 1;
  request.device = "cpu";
  request.progress = false;
  request.json_out = dir + "/results.json";
  request.markdown_out = dir + "/results.md";
  const EvalReport report = evaluate_model(request);

  // Independently: every validation sample through the pipeline and the model, errors by loops.
  LoadedModel model = load_model(request.model);
  const auto dataset = data::make_dataset(train::validation_dataset_options(config));
  const data::Pipeline pipeline(model.pipeline);
  std::map<std::string, std::vector<double>> absolute, relative;
  // Per view: the mean 2D error over its joints seen in the view, and over those hidden in it.
  std::vector<double> per_view_visible, per_view_hidden;
  // Per joint name: its errors in the views that see it and in those that hide it.
  std::map<std::string, std::vector<double>> joint_seen, joint_hidden;
  const std::vector<std::string>& names = dataset->joints().joints;
  torch::NoGradGuard no_grad;
  const int root = dataset->joints().root;
  for (size_t i = 0; i < dataset->size(); ++i) {
    const data::RawSample raw = dataset->get(i);
    const data::Batch batch = data::collate({pipeline.process(raw, 0)});
    const auto out = model.model->forward(batch.images, batch.proj, batch.valid);
    const Eigen::Matrix3Xd predicted = joints_of(out.joints_3d[0]);
    absolute[raw.id.action].push_back(mean_distance(predicted, raw.joints_3d));
    Eigen::Matrix3Xd p = predicted, t = raw.joints_3d;
    p.colwise() -= predicted.col(root).eval();
    t.colwise() -= raw.joints_3d.col(root).eval();
    relative[raw.id.action].push_back(mean_distance(p, t));
    for (size_t v = 0; v < raw.views.size(); ++v) {
      ASSERT_EQ(raw.views[v].joints_visible.size(), static_cast<size_t>(raw.joints_3d.cols()));
      if (!batch.valid[0][v].item<bool>()) continue;
      const Eigen::MatrixXd predicted_2d = geometry::to_eigen(out.joints_2d[0][v]);
      const Eigen::MatrixXd truth_2d = geometry::to_eigen(batch.joints_2d[0][v]);
      std::vector<double> seen, hidden;
      for (int j = 0; j < raw.joints_3d.cols(); ++j) {
        const double error = (predicted_2d.row(j) - truth_2d.row(j)).norm();
        (raw.views[v].joints_visible[j] ? seen : hidden).push_back(error);
        (raw.views[v].joints_visible[j] ? joint_seen : joint_hidden)[names[j]].push_back(error);
      }
      if (!seen.empty()) per_view_visible.push_back(mean_of(seen));
      if (!hidden.empty()) per_view_hidden.push_back(mean_of(hidden));
    }
  }
  ASSERT_EQ(report.results.samples, static_cast<int64_t>(dataset->size()));
  ASSERT_EQ(report.results.mpjpe.per_action.size(), absolute.size());
  for (const auto& [action, errors] : absolute) {
    double mean = 0.0, mean_relative = 0.0;
    for (size_t k = 0; k < errors.size(); ++k) {
      mean += errors[k] / errors.size();
      mean_relative += relative[action][k] / errors.size();
    }
    EXPECT_NEAR(report.results.mpjpe.per_action.at(action).mean, mean, 1e-2 + 1e-5 * mean);
    EXPECT_NEAR(report.results.mpjpe_root_relative.per_action.at(action).mean, mean_relative,
                1e-2 + 1e-5 * mean_relative);
    EXPECT_NE(report.markdown.find(action), std::string::npos);
  }
  // The tiny synthetic set hides some joints (occluders, self-occlusion).
  ASSERT_FALSE(per_view_hidden.empty());
  EXPECT_EQ(report.results.mpjpe_2d_visible.overall.count,
            static_cast<int64_t>(per_view_visible.size()));
  EXPECT_EQ(report.results.mpjpe_2d_hidden.overall.count,
            static_cast<int64_t>(per_view_hidden.size()));
  EXPECT_NEAR(report.results.mpjpe_2d_visible.overall.mean, mean_of(per_view_visible), 1e-3);
  EXPECT_NEAR(report.results.mpjpe_2d_hidden.overall.mean, mean_of(per_view_hidden), 1e-3);
  EXPECT_NE(report.markdown.find("joints hidden in the view"), std::string::npos);
  for (const auto& [name, errors] : joint_hidden) {
    EXPECT_EQ(report.results.mpjpe_2d_hidden.per_joint.at(name).count,
              static_cast<int64_t>(errors.size()));
    EXPECT_NEAR(report.results.mpjpe_2d_hidden.per_joint.at(name).mean, mean_of(errors), 1e-3);
  }
  for (const auto& [name, errors] : joint_seen)
    EXPECT_NEAR(report.results.mpjpe_2d_visible.per_joint.at(name).mean, mean_of(errors), 1e-3);
  // The validation subject was not trained on: it is the unseen split, alone.
  EXPECT_EQ(report.results.mpjpe.per_split.count("unseen"), 1u);
  EXPECT_TRUE(fs::exists(dir + "/results.json"));
  EXPECT_TRUE(fs::exists(dir + "/results.md"));
  fs::remove_all(dir);
}

TEST(Evaluation, BatchNormStatisticsReestimatedOnTheTrainingSplitLeaveTheFileAlone) {
  const std::string dir = fresh_dir("eval_bn");
  const core::Config config = tiny_training_config();
  write_untrained_checkpoint(config, dir + "/model.ckpt");
  const std::string bytes = read_bytes(dir + "/model.ckpt");
  EvalRequest request;
  request.model = dir + "/model.ckpt";
  request.threads = 1;
  request.device = "cpu";
  request.progress = false;
  const double own = evaluate_model(request).results.mpjpe.overall.mean;
  request.bn_batches = 2;
  const double reestimated = evaluate_model(request).results.mpjpe.overall.mean;
  EXPECT_EQ(read_bytes(dir + "/model.ckpt"), bytes);

  // Independently: the statistics over the first two batches of the training split as the
  // trainer draws them (shuffled with train.seed, augmented), then the validation split.
  LoadedModel model = load_model(request.model);
  const auto train_set = std::shared_ptr<const data::Dataset>(
      data::make_dataset(core::read_options<data::DatasetOptions>(config, "data")));
  data::LoaderOptions options = core::read_options<data::LoaderOptions>(config, "data");
  options.seed = core::read_options<train::TrainerOptions>(config, "train").seed;
  options.shuffle = true;
  options.drop_last = true;
  data::PipelineOptions pipeline = model.pipeline;
  pipeline.augment = true;
  data::Loader train_loader(train_set, data::Pipeline(pipeline), options);
  EXPECT_EQ(train::reestimate_batchnorm(model.model, train_loader, 0, 2, torch::kCPU).batches, 2);
  const auto val_set = std::shared_ptr<const data::Dataset>(
      data::make_dataset(train::validation_dataset_options(config)));
  options.shuffle = false;
  options.drop_last = false;
  pipeline.augment = false;
  data::Loader val_loader(val_set, data::Pipeline(pipeline), options);
  eval::EvaluatorOptions evaluator;
  evaluator.root = val_set->joints().root;
  const double expected =
      eval::Evaluator(evaluator).run(model.model, val_loader).summarize("m").mpjpe.overall.mean;
  EXPECT_NEAR(reestimated, expected, 1e-3 + 1e-5 * expected);
  // An untrained network's statistics (zero means, unit variances) are far from its batches'.
  EXPECT_GT(std::abs(reestimated - own), 1e-2) << own;
  fs::remove_all(dir);
}

std::string error_of(const EvalRequest& request) {
  try {
    evaluate_model(request);
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Evaluation, FusionRefusesACameraCountOtherThanItsTrainingRig) {
  const std::string dir = fresh_dir("eval_cameras");
  const auto dataset =
      data::make_dataset(train::validation_dataset_options(tiny_training_config()));
  const auto cameras = dataset->get(0).id.cameras;
  ASSERT_EQ(cameras.size(), 3u);
  const std::vector<std::string> two = {cameras[0], cameras[2]};
  EvalRequest request;
  request.threads = 1;
  request.device = "cpu";
  request.progress = false;

  write_untrained_checkpoint(tiny_training_config({"model.fusion=fusion"}), dir + "/fusion.ckpt");
  request.model = dir + "/fusion.ckpt";
  request.cameras = two;
  EXPECT_NE(error_of(request).find("fusion is built for 3 views"), std::string::npos)
      << error_of(request);
  // The same count of cameras (here: the training ones in another order) runs.
  request.cameras = {cameras[2], cameras[0], cameras[1]};
  EXPECT_EQ(error_of(request), "(no error)");

  // Baseline and canonical fusion that averages views run on two cameras.
  for (const std::string kind : {"model.fusion=baseline", "model.ftl.combine=mean"}) {
    write_untrained_checkpoint(tiny_training_config({kind}), dir + "/other.ckpt");
    request.model = dir + "/other.ckpt";
    request.cameras = two;
    EXPECT_EQ(error_of(request), "(no error)") << kind;
  }
  request.config.clear();
  request.cameras = {"no_such_camera", cameras[0], cameras[1]};
  EXPECT_NE(error_of(request).find("no_such_camera"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvpose::deploy
