#include "eval/results.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <limits>

#include "../test_support.h"
#include "core/error.h"
#include "eval/results_reader.h"

namespace mvpose::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

data::SampleId info(const std::string& subject, const std::string& action, int frame) {
  return {"totalcapture", subject, action, 1, frame, {"cam1", "cam3"}};
}

// The errors of a sample without visibility labels.
SampleErrors errors(std::optional<double> mpjpe, std::optional<double> root_relative,
                    std::vector<std::optional<double>> mpjpe_2d) {
  SampleErrors e;
  e.mpjpe = mpjpe;
  e.mpjpe_root_relative = root_relative;
  e.mpjpe_2d = std::move(mpjpe_2d);
  return e;
}

// Five samples; the hand-computed means are in the tests.
//   S1 Walking 10, S1 Walking 20, S1 Acting 30, S4 Walking 40, S4 Acting NaN (a failed prediction)
ResultsAccumulator example() {
  ResultsAccumulator accumulator;
  accumulator.add(info("S1", "Walking", 0), errors(10.0, 1.0, {2.0, 4.0}));
  accumulator.add(info("S1", "Walking", 1), errors(20.0, 2.0, {6.0, std::nullopt}));
  accumulator.add(info("S1", "Acting", 2), errors(30.0, 3.0, {8.0, 10.0}));
  accumulator.add(info("S4", "Walking", 3), errors(40.0, 4.0, {}));
  accumulator.add(info("S4", "Acting", 4), errors(kNaN, std::nullopt, {kNaN, 12.0}));
  return accumulator;
}

TEST(Results, GroupsPerActionSubjectAndSplit) {
  const auto r = example().summarize("baseline", {"S1", "S2", "S3"});
  EXPECT_EQ(r.samples, 5);
  EXPECT_DOUBLE_EQ(r.mpjpe.overall.mean, 25.0);  // (10 + 20 + 30 + 40) / 4
  EXPECT_EQ(r.mpjpe.overall.count, 4);
  EXPECT_EQ(r.mpjpe.overall.non_finite, 1);
  EXPECT_DOUBLE_EQ(r.mpjpe.per_action.at("Walking").mean, 70.0 / 3.0);
  EXPECT_DOUBLE_EQ(r.mpjpe.per_action.at("Acting").mean, 30.0);
  EXPECT_EQ(r.mpjpe.per_action.at("Acting").non_finite, 1);
  EXPECT_DOUBLE_EQ(r.mpjpe.per_subject.at("S1").mean, 20.0);
  EXPECT_EQ(r.mpjpe.per_sequence.size(), 4u);
  EXPECT_DOUBLE_EQ(r.mpjpe.per_sequence.at("S1/Walking").mean, 15.0);
  EXPECT_EQ(r.mpjpe.per_sequence.at("S1/Walking").count, 2);
  EXPECT_DOUBLE_EQ(r.mpjpe.per_sequence.at("S4/Walking").mean, 40.0);
  EXPECT_EQ(r.mpjpe.per_sequence.at("S4/Acting").count, 0);
  EXPECT_EQ(r.mpjpe.per_sequence.at("S4/Acting").non_finite, 1);
  EXPECT_DOUBLE_EQ(r.mpjpe.per_split.at("seen").mean, 20.0);
  EXPECT_DOUBLE_EQ(r.mpjpe.per_split.at("unseen").mean, 40.0);
  EXPECT_DOUBLE_EQ(r.mpjpe.per_split_action.at("seen").at("Walking").mean, 15.0);
  EXPECT_EQ(r.mpjpe.per_split_action.at("unseen").at("Acting").count, 0);
  // No finite error: an undefined mean, not a perfect 0 mm.
  EXPECT_TRUE(std::isnan(r.mpjpe.per_split_action.at("unseen").at("Acting").mean));
  EXPECT_TRUE(std::isnan(r.mpjpe.per_sequence.at("S4/Acting").mean));
  EXPECT_DOUBLE_EQ(r.mpjpe_root_relative.overall.mean, 2.5);
  EXPECT_EQ(r.mpjpe_root_relative.overall.count, 4);
}

TEST(Results, TwoDimensionalErrorsPerCameraOverValidViews) {
  const auto r = example().summarize("baseline");
  EXPECT_TRUE(r.mpjpe_2d.per_split.empty());
  EXPECT_DOUBLE_EQ(r.mpjpe_2d.overall.mean, 42.0 / 6.0);  // 2 4 6 8 10 12
  EXPECT_EQ(r.mpjpe_2d.overall.non_finite, 1);
  EXPECT_DOUBLE_EQ(r.mpjpe_2d.per_camera.at("cam1").mean, 16.0 / 3.0);
  EXPECT_EQ(r.mpjpe_2d.per_camera.at("cam1").non_finite, 1);
  EXPECT_DOUBLE_EQ(r.mpjpe_2d.per_camera.at("cam3").mean, 26.0 / 3.0);
}

TEST(Results, BatchFromTensorsMatchesSampleBySample) {
  const PoseErrors mpjpe{torch::tensor({10.0, 20.0, 0.0}), torch::tensor({true, true, false})};
  const PoseErrors relative{torch::tensor({1.0, kNaN, 3.0}), torch::tensor({true, true, true})};
  const PoseErrors image{torch::tensor({2.0, 4.0, 6.0, 0.0, 8.0, 10.0}).reshape({3, 2}),
                         torch::tensor({true, true, true, false, true, true}).reshape({3, 2})};
  ResultsAccumulator batch;
  batch.add_batch({info("S1", "Walking", 0), info("S1", "Walking", 1), info("S2", "Acting", 2)},
                  mpjpe, relative, image);
  const auto r = batch.summarize("m");
  EXPECT_DOUBLE_EQ(r.mpjpe.overall.mean, 15.0);
  EXPECT_EQ(r.mpjpe.overall.count, 2);
  EXPECT_EQ(r.mpjpe_root_relative.overall.non_finite, 1);
  EXPECT_DOUBLE_EQ(r.mpjpe_2d.per_camera.at("cam3").mean, 7.0);
  EXPECT_EQ(r.mpjpe_2d.overall.count, 5);
  EXPECT_THROW(batch.add_batch({info("S1", "Walking", 0)}, mpjpe, relative, image), Error);
}

TEST(Results, JsonIsReadByPython) {
  if (!testing::python_available()) GTEST_SKIP() << testing::kPython << " not found";
  const auto path = testing::empty_temp_dir("mvpose_eval_test", "results_json") + "/results.json";
  auto named = example().summarize("canonical \"fusion\"", {"S1"});
  write_results_json(path, {named, example().summarize("baseline")});
  const auto result = testing::run_command(
      std::string(testing::kPython) + " -c \"import json; r=json.load(open('" + path +
      "'))['results']; m=r[0]['metrics']; print(r[0]['name'], m['mpjpe']['per_split']['unseen']"
      "['mean'], m['mpjpe']['overall']['non_finite'], m['mpjpe_2d']['per_camera']['cam3']['count'],"
      " m['mpjpe']['per_split_action']['unseen']['Acting']['mean'], len(r[1]['metrics']"
      "['mpjpe']['per_split']))\"");
  EXPECT_EQ(result.status, 0) << result.output;
  EXPECT_EQ(result.output, "canonical \"fusion\" 40 1 3 None 0\n");
}

TEST(Results, MarkdownMergesMethodsLikeTheActionTable) {
  const auto a = example().summarize("Baseline");
  ResultsAccumulator other;
  other.add(info("S1", "Walking", 0), errors(12.25, 1.0, {}));
  const auto b = other.summarize("Fusion");
  MarkdownOptions options;
  options.columns = {"Walking", "Acting"};
  EXPECT_EQ(results_markdown({a, b}, options),
            "| Method | Walking | Acting | Mean |\n"
            "|---|---:|---:|---:|\n"
            "| Baseline | 23.3 | 30.0* | 25.0* |\n"
            "| Fusion | 12.2 | - | 12.2 |\n"
            "\n\\* some predictions in this group were non-finite; they are left out of the mean "
            "and counted in `non_finite` in the JSON results.\n");
}

TEST(Results, MarkdownSplitTableAndTranspose) {
  ResultsAccumulator accumulator;
  accumulator.add(info("S1", "Walking", 0), errors(10.0, 1.0, {}));
  accumulator.add(info("S4", "Walking", 1), errors(30.0, 1.0, {}));
  const auto r = accumulator.summarize("Ours", {"S1"});
  MarkdownOptions options;
  options.layout = TableLayout::kSplitActions;
  options.decimals = 0;
  EXPECT_EQ(results_markdown({r}, options),
            "| Method | seen Walking | unseen Walking | Mean |\n"
            "|---|---:|---:|---:|\n"
            "| Ours | 10 | 30 | 20 |\n");
  options.layout = TableLayout::kSplits;
  options.transpose = true;
  EXPECT_EQ(results_markdown({r}, options),
            "|  | Ours |\n"
            "|---|---:|\n"
            "| seen | 10 |\n"
            "| unseen | 30 |\n"
            "| Mean | 20 |\n");
  EXPECT_THROW(results_markdown({accumulator.summarize("no split")}, options), Error);
}

TEST(Results, MarkdownCameraTableOf2dErrors) {
  MarkdownOptions options;
  options.layout = TableLayout::kCameras;
  options.metric = TableMetric::kMpjpe2d;
  EXPECT_EQ(results_markdown({example().summarize("Baseline")}, options),
            "| Method | cam1 | cam3 | Mean |\n"
            "|---|---:|---:|---:|\n"
            "| Baseline | 5.3* | 8.7 | 7.0* |\n"
            "\n\\* some predictions in this group were non-finite; they are left out of the mean "
            "and counted in `non_finite` in the JSON results.\n");
}

TEST(Results, TwoDimensionalErrorsOverSeenAndHiddenJoints) {
  // Per view: the mean over its seen joints and over its hidden ones (nullopt: none of them).
  ResultsAccumulator accumulator;
  SampleErrors a = errors(10.0, 1.0, {3.0, 5.0});
  a.mpjpe_2d_visible = {2.0, 4.0};
  a.mpjpe_2d_hidden = {6.0, std::nullopt};
  SampleErrors b = errors(20.0, 2.0, {7.0, 9.0});
  b.mpjpe_2d_visible = {std::nullopt, 8.0};
  b.mpjpe_2d_hidden = {7.0, 12.0};
  accumulator.add(info("S1", "Walking", 0), a);
  accumulator.add(info("S4", "Walking", 1), b);
  const auto r = accumulator.summarize("m", {"S1"});
  EXPECT_DOUBLE_EQ(r.mpjpe_2d_visible.overall.mean, 14.0 / 3.0);
  EXPECT_EQ(r.mpjpe_2d_visible.overall.count, 3);
  EXPECT_DOUBLE_EQ(r.mpjpe_2d_hidden.overall.mean, 25.0 / 3.0);
  EXPECT_DOUBLE_EQ(r.mpjpe_2d_hidden.per_camera.at("cam1").mean, 6.5);
  EXPECT_DOUBLE_EQ(r.mpjpe_2d_hidden.per_split.at("unseen").mean, 9.5);
  // A dataset without visibility labels leaves both empty.
  EXPECT_EQ(example().summarize("m").mpjpe_2d_hidden.overall.count, 0);

  // The same from [B, V] tensors.
  ResultsAccumulator batch;
  const PoseErrors mpjpe{torch::tensor({10.0, 20.0}), torch::tensor({true, true})};
  const PoseErrors image{torch::tensor({3.0, 5.0, 7.0, 9.0}).reshape({2, 2}),
                         torch::ones({2, 2}, torch::kBool)};
  const PoseErrors seen{torch::tensor({2.0, 4.0, 0.0, 8.0}).reshape({2, 2}),
                        torch::tensor({true, true, false, true}).reshape({2, 2})};
  const PoseErrors hidden{torch::tensor({6.0, 0.0, 7.0, 12.0}).reshape({2, 2}),
                          torch::tensor({true, false, true, true}).reshape({2, 2})};
  batch.add_batch({info("S1", "Walking", 0), info("S4", "Walking", 1)}, mpjpe, mpjpe, image, seen,
                  hidden);
  // Per joint, over the measured views: view 1 of the sample is invalid.
  batch.add_joint_errors({info("S1", "Walking", 0)},
                         torch::tensor({1.0, 2.0, 3.0, 4.0}).reshape({1, 2, 2}),
                         torch::tensor({true, true, false, true}).reshape({1, 2, 2}),
                         torch::tensor({1, 0, 1, 1}, torch::kChar).reshape({1, 2, 2}), {"Head"});
  const auto from_batch = batch.summarize("m", {"S1"});
  EXPECT_DOUBLE_EQ(from_batch.mpjpe_2d.per_joint.at("Head").mean, 1.0);
  EXPECT_EQ(from_batch.mpjpe_2d.per_joint.at("Head").count, 1);
  EXPECT_DOUBLE_EQ(from_batch.mpjpe_2d.per_joint.at("joint 1").mean, 3.0);
  EXPECT_DOUBLE_EQ(from_batch.mpjpe_2d_visible.per_joint.at("joint 1").mean, 4.0);
  EXPECT_DOUBLE_EQ(from_batch.mpjpe_2d_hidden.per_joint.at("joint 1").mean, 2.0);
  EXPECT_EQ(from_batch.mpjpe_2d_hidden.per_joint.count("Head"), 0u);
  EXPECT_DOUBLE_EQ(from_batch.mpjpe_2d_visible.overall.mean, 14.0 / 3.0);
  EXPECT_DOUBLE_EQ(from_batch.mpjpe_2d_hidden.overall.mean, 25.0 / 3.0);
}

// A batch's P-MPJPE, N-MPJPE, PCK3D, AUC and per-joint 3D errors reach the summary, its JSON and
// the tables read back from it.
TEST(Results, TheFieldsMetricsAndPerJoint3dErrorsGoThroughJson) {
  ResultsAccumulator accumulator;
  BatchErrors errors;
  const auto both = torch::ones({2}, torch::kBool);
  auto values = [&](double a, double b) {
    return PoseErrors{torch::tensor({a, b}, torch::kDouble), both};
  };
  errors.mpjpe = values(10, 20);
  errors.mpjpe_root_relative = values(8, 9);
  errors.mpjpe_2d = {torch::tensor({{1.0}, {3.0}}, torch::kDouble),
                     torch::ones({2, 1}, torch::kBool)};
  errors.mpjpe_procrustes = values(5, 7);
  errors.mpjpe_scaled = values(6, 8);
  errors.pck3d = values(90, 100);
  errors.auc3d = values(50, 60);
  errors.joint_errors_2d = torch::tensor({{{1.0, 1.0}}, {{3.0, 3.0}}}, torch::kDouble);
  errors.joint_errors_3d = torch::tensor({{1.0, 3.0}, {5.0, 7.0}}, torch::kDouble);
  accumulator.add_batch({info("S1", "Walking", 0), info("S1", "Walking", 1)}, errors,
                        torch::ones({2, 1}, torch::kBool), {}, {"Pelvis", "Head"});
  const Results results = accumulator.summarize("canonical fusion");
  EXPECT_DOUBLE_EQ(results.mpjpe_procrustes.overall.mean, 6.0);
  EXPECT_DOUBLE_EQ(results.mpjpe_scaled.overall.mean, 7.0);
  EXPECT_DOUBLE_EQ(results.pck3d.overall.mean, 95.0);
  EXPECT_DOUBLE_EQ(results.auc3d.per_action.at("Walking").mean, 55.0);
  EXPECT_DOUBLE_EQ(results.mpjpe.per_joint.at("Pelvis").mean, 3.0);
  EXPECT_DOUBLE_EQ(results.mpjpe.per_joint.at("Head").mean, 5.0);
  EXPECT_DOUBLE_EQ(results.mpjpe_2d.per_joint.at("Head").mean, 2.0);

  const std::string path =
      testing::empty_temp_dir("mvpose_eval_test", "field_metrics") + "/results.json";
  write_results_json(path, {results});
  const auto read = read_results_json(path);
  ASSERT_EQ(read.size(), 1u);
  EXPECT_DOUBLE_EQ(read[0].mpjpe_procrustes.overall.mean, 6.0);
  EXPECT_DOUBLE_EQ(read[0].pck3d.overall.mean, 95.0);
  EXPECT_DOUBLE_EQ(read[0].mpjpe.per_joint.at("Head").mean, 5.0);
  for (const auto metric : {TableMetric::kMpjpeProcrustes, TableMetric::kMpjpeScaled,
                            TableMetric::kPck3d, TableMetric::kAuc3d}) {
    MarkdownOptions options;
    options.metric = metric;
    EXPECT_EQ(results_markdown(read, options), results_markdown({results}, options));
  }
  MarkdownOptions joints;
  joints.layout = TableLayout::kJoints;
  joints.metric = TableMetric::kMpjpe;
  EXPECT_NE(results_markdown(read, joints).find("Head"), std::string::npos);
  EXPECT_EQ(core::parse_enum<TableMetric>("pck3d_150", "--metric"), TableMetric::kPck3d);
}

TEST(Results, JsonReadBackDrawsTheSameTables) {
  const std::string path =
      testing::empty_temp_dir("mvpose_eval_test", "results_roundtrip") + "/results.json";
  const auto seen_split = example().summarize("canonical fusion", {"S1"});
  ResultsAccumulator other = example();
  other.add(info("S4", "Walking", 5), errors(55.0, 5.0, {1.0, 2.0}));
  const auto second = other.summarize("baseline", {"S1"});
  write_results_json(path, {seen_split, second});
  const std::vector<Results> read = read_results_json(path);
  ASSERT_EQ(read.size(), 2u);
  EXPECT_EQ(read[0].name, "canonical fusion");
  EXPECT_EQ(read[1].samples, 6);
  EXPECT_DOUBLE_EQ(read[1].mpjpe.per_sequence.at("S4/Walking").mean, 47.5);  // (40 + 55) / 2
  EXPECT_EQ(read[1].mpjpe.per_sequence.at("S4/Walking").count, 2);
  for (const auto layout : {TableLayout::kActions, TableLayout::kSplitActions, TableLayout::kSplits,
                            TableLayout::kCameras})
    for (const auto metric :
         {TableMetric::kMpjpe, TableMetric::kMpjpeRootRelative, TableMetric::kMpjpe2d}) {
      MarkdownOptions options;
      options.layout = layout;
      options.metric = metric;
      options.decimals = 3;
      EXPECT_EQ(results_markdown(read, options), results_markdown({seen_split, second}, options));
    }
  EXPECT_EQ(core::parse_enum<TableLayout>("split_actions", "--layout"), TableLayout::kSplitActions);
  EXPECT_EQ(core::parse_enum<TableMetric>("mpjpe_2d_hidden", "--metric"),
            TableMetric::kMpjpe2dHidden);
  EXPECT_THROW(core::parse_enum<TableMetric>("pck", "--metric"), Error);

  testing::write_bytes(path, "{\"results\": [{\"name\": \"x\", \"samples\": 1}]}");
  try {
    read_results_json(path);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": not an `mvpose eval --json` file: "
                                                "results[0]: missing 'metrics'"),
              std::string::npos)
        << e.what();
  }
  try {
    read_results_json(path + ".missing");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), path + ".missing: no such file");
  }
}

}  // namespace
}  // namespace mvpose::eval
