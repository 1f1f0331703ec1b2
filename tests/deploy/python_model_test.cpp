// scripts/mvpose_model.py rebuilds an export in plain PyTorch: for every kind of network the
// config can describe, its forward must give mvpose's heatmaps, 2D joints, confidences, p_3D
// codes and 3D joints on the same inputs. The weights are random (BatchNorm statistics and
// affine parameters too, so that eval-mode BatchNorm is exercised); the inputs are random
// images seen by look-at cameras, with one view missing.

#include <gtest/gtest.h>
#include <torch/serialize.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "../models/test_cameras.h"
#include "deploy/model_file.h"
#include "deploy_fixture.h"

namespace mvpose::deploy {
namespace {

using namespace mvpose::testing;  // NOLINT: the fixtures and helpers of every deploy test

struct Variant {
  const char* name;
  std::vector<std::string> overrides;
};
// gtest prints a failing parameter with this instead of its bytes.
void PrintTo(const Variant& variant, std::ostream* out) { *out << variant.name; }

// Each switch of the network appears in at least one variant.
const std::vector<Variant>& variants() {
  static const std::vector<Variant> all = {
      {"baseline_relu_svd_kernel3",
       {"model.fusion=baseline", "model.soft_argmax.normalisation=relu", "model.triangulation=svd",
        "model.decoder.kernel=3"}},
      {"fusion_confidence_beta",
       {"model.fusion=fusion", "model.heatmap_confidence=true", "model.soft_argmax.beta=5"}},
      {"canonical_rotation_concat", {"model.fusion=canonical"}},
      {"canonical_pinv_flattened_mean_bottleneck",
       {"model.fusion=canonical", "model.ftl.transform=pseudo_inverse",
        "model.ftl.layout=flattened", "model.ftl.combine=mean", "model.backbone.depth=50",
        "model.backbone.width=8", "model.dlt.iterations=3"}},
      {"canonical_pinv_intrinsics",
       {"model.fusion=canonical", "model.ftl.transform=pseudo_inverse",
        "model.ftl.normalisation=intrinsics"}},
  };
  return all;
}

// A checkpoint of `config`'s network with every parameter and BatchNorm buffer random.
void write_random_checkpoint(const core::Config& config, const std::string& path) {
  torch::manual_seed(11);
  models::MultiViewPose model(train::model_options(config));
  torch::NoGradGuard no_grad;
  for (auto& item : model->named_modules()) {
    if (auto* bn = item.value()->as<torch::nn::BatchNorm2dImpl>()) {
      bn->weight.uniform_(0.5, 1.5);
      bn->bias.normal_(0.0, 0.1);
      bn->running_mean.normal_(0.0, 0.1);
      bn->running_var.uniform_(0.5, 1.5);
    }
  }
  train::Checkpoint checkpoint = train::capture_checkpoint(*model, nullptr);
  checkpoint.config_yaml = config.to_yaml(false);
  train::save_checkpoint(path, checkpoint);
}

// Runs the exported model on two frames of three views (the second frame without its second
// view) in `type` and writes inputs and outputs as a dict torch.load reads.
void write_sample(LoadedModel& loaded, torch::ScalarType type, const std::string& path) {
  torch::manual_seed(5);
  const int64_t size = loaded.pipeline.input_size;
  const auto images = torch::randn({2, 3, 3, size, size}, type);
  const auto proj = models::testing::rig_proj(2, 3, size).to(type);
  const auto valid = torch::tensor({true, true, true, true, false, true}).view({2, 3});
  loaded.model->to(type);
  torch::NoGradGuard no_grad;
  const models::ModelOutput out = loaded.model->forward(images, proj, valid);
  c10::Dict<std::string, torch::Tensor> sample;
  sample.insert("images", images);
  sample.insert("proj", proj);
  sample.insert("valid", valid);
  sample.insert("heatmaps", out.heatmaps);
  sample.insert("joints_2d", out.joints_2d);
  sample.insert("confidence", out.confidence);
  sample.insert("joints_3d", out.joints_3d);
  if (out.p3d.defined()) sample.insert("p3d", out.p3d);
  const std::vector<char> bytes = torch::pickle_save(c10::IValue(sample));
  std::ofstream(path, std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(torch::isfinite(out.joints_3d).all().item<bool>()) << "every point has two views";
}

// Runs the script on one export and its samples; returns its report (sample path -> output ->
// largest absolute difference).
nlohmann::json compare_in_python(const std::string& model, const std::vector<std::string>& samples,
                                 bool in_double, const std::string& report) {
  std::string command = std::string(kPython) + " " MVPOSE_SOURCE_DIR "/scripts/mvpose_model.py " +
                        model + " --report " + report + (in_double ? " --double" : "");
  for (const auto& sample : samples) command += " " + sample;
  const auto result = run_command(command);
  EXPECT_EQ(result.status, 0) << result.output;
  std::ifstream in(report);
  const nlohmann::json parsed = nlohmann::json::parse(in);
  std::cout << (in_double ? "float64: " : "float32: ") << parsed.begin().value().dump() << "\n";
  return parsed;
}

bool has_torch_and_yaml() {
  return python_available() &&
         run_command(std::string(kPython) + " -c 'import torch, yaml'").status == 0;
}

class PythonModel : public ::testing::TestWithParam<Variant> {};

TEST_P(PythonModel, ReproducesMvposesForwardFromTheExportAlone) {
  if (!has_torch_and_yaml()) GTEST_SKIP() << "torch or yaml is not available to " << kPython;
  const Variant& variant = GetParam();
  const std::string dir = fresh_dir(std::string("python_model_") + variant.name);
  write_random_checkpoint(tiny_training_config(variant.overrides), dir + "/model.ckpt");
  export_model(dir + "/model.ckpt", dir + "/model.pt");
  LoadedModel loaded = load_model(dir + "/model.pt");
  write_sample(loaded, torch::kDouble, dir + "/double.pt");
  write_sample(loaded, torch::kFloat, dir + "/float.pt");
  const bool canonical = loaded.model->options().fusion.kind == models::FusionKind::kCanonical;
  std::vector<std::string> outputs = {"heatmaps", "joints_2d", "confidence", "joints_3d"};
  if (canonical) outputs.push_back("p3d");

  // In float64 the two are the same arithmetic up to the order of operations: 1e-4 (pixels,
  // millimetres, heatmap units) is far above that and far below any real discrepancy.
  const auto in_double =
      compare_in_python(dir + "/model.pt", {dir + "/double.pt"}, true, dir + "/double.json");
  for (const auto& output : outputs) {
    ASSERT_TRUE(in_double[dir + "/double.pt"].contains(output)) << output;
    EXPECT_LT(in_double[dir + "/double.pt"][output].get<double>(), 1e-4) << output;
  }
  // In float32, as users run it: the same to float32 rounding (3D joints sit about 4 m from
  // the cameras, where one float32 step of the conditioning is a few hundredths of a mm).
  const auto in_float =
      compare_in_python(dir + "/model.pt", {dir + "/float.pt"}, false, dir + "/float.json");
  const auto& report = in_float[dir + "/float.pt"];
  EXPECT_LT(report["heatmaps"].get<double>(), 1e-4);
  EXPECT_LT(report["joints_2d"].get<double>(), 1e-3);
  EXPECT_LT(report["confidence"].get<double>(), 1e-5);
  EXPECT_LT(report["joints_3d"].get<double>(), 0.05);
  if (canonical) {
    EXPECT_LT(report["p3d"].get<double>(), 1e-4);
  }
  std::filesystem::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(EveryNetworkKind, PythonModel, ::testing::ValuesIn(variants()),
                         [](const ::testing::TestParamInfo<Variant>& info) {
                           return std::string(info.param.name);
                         });

TEST(PythonModel, RefusesAFileThatIsNotAnExport) {
  if (!has_torch_and_yaml()) GTEST_SKIP() << "torch or yaml is not available to " << kPython;
  const std::string dir = fresh_dir("python_model_not_export");
  write_random_checkpoint(tiny_training_config(), dir + "/model.ckpt");
  const auto result =
      run_command(std::string(kPython) + " " MVPOSE_SOURCE_DIR "/scripts/mvpose_model.py " + dir +
                  "/model.ckpt " + dir + "/none.pt");
  EXPECT_NE(result.status, 0);
  EXPECT_NE(result.output.find("model.ckpt"), std::string::npos) << result.output;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace mvpose::deploy
