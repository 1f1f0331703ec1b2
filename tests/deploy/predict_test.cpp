#include "deploy/predict.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "core/error.h"
#include "data/dataset.h"
#include "deploy/evaluation.h"
#include "deploy_fixture.h"

namespace mvpose::deploy {
namespace {

namespace fs = std::filesystem;
using namespace mvpose::testing;  // NOLINT: the fixtures and helpers of every deploy test

// The request that predicts dataset sample `raw` from its own files: its cameras as a rig file,
// its images and boxes.
PredictRequest request_for(const data::RawSample& raw, const std::string& dir,
                           const std::string& model) {
  geometry::Rig rig;
  PredictRequest request;
  for (const auto& view : raw.views) {
    rig.cameras.push_back(view.camera);
    request.images.push_back(view.image_path);
    request.boxes.push_back(view.box);
  }
  geometry::write_rig_yaml(rig, dir + "/rig.yaml");
  request.rig = dir + "/rig.yaml";
  request.model = model;
  request.threads = 1;
  request.device = "cpu";
  request.json_out = dir + "/prediction.json";
  return request;
}

TEST(Predict, AnExportPredictsWhatEvalMeasuresOnTheSameSample) {
  const std::string dir = fresh_dir("predict_eval");
  // One validation sample: subject B, walking, the first kept frame.
  const core::Config config = tiny_training_config({"val.actions=[Walking-1]", "val.stride=100"});
  config.save(dir + "/eval.yaml");
  write_untrained_checkpoint(config, dir + "/model.ckpt");
  export_model(dir + "/model.ckpt", dir + "/model.pt");

  const auto dataset = data::make_dataset(train::validation_dataset_options(config));
  ASSERT_EQ(dataset->size(), 1u);
  const data::RawSample raw = dataset->get(0);
  PredictRequest request = request_for(raw, dir, dir + "/model.pt");
  request.png_out = dir + "/prediction.png";
  const Prediction prediction = run_predict(request);
  EXPECT_TRUE(fs::exists(dir + "/prediction.json"));
  EXPECT_TRUE(fs::exists(dir + "/prediction.png"));

  double mpjpe = 0.0;
  const auto p = prediction.joints_3d.to(torch::kDouble);
  for (int j = 0; j < raw.joints_3d.cols(); ++j)
    mpjpe += std::sqrt(std::pow(p[j][0].item<double>() - raw.joints_3d(0, j), 2) +
                       std::pow(p[j][1].item<double>() - raw.joints_3d(1, j), 2) +
                       std::pow(p[j][2].item<double>() - raw.joints_3d(2, j), 2)) /
             raw.joints_3d.cols();

  EvalRequest eval;
  eval.model = dir + "/model.pt";
  eval.config = dir + "/eval.yaml";
  eval.threads = 1;
  eval.device = "cpu";
  eval.progress = false;
  const EvalReport report = evaluate_model(eval);
  ASSERT_EQ(report.results.samples, 1);
  EXPECT_NEAR(report.results.mpjpe.overall.mean, mpjpe, 1e-3);

  // The 2D joints mapped back to the original (distorted) images lie on the same rays as the
  // crop detections they came from.
  for (size_t v = 0; v < raw.views.size(); ++v) {
    const auto crop = prediction.joints_2d_crop[v].to(torch::kDouble);
    const auto image = prediction.joints_2d_image[v].to(torch::kDouble);
    Eigen::Matrix2Xd crop_pixels(2, crop.size(0)), image_pixels(2, crop.size(0));
    for (int64_t j = 0; j < crop.size(0); ++j) {
      crop_pixels.col(j) << crop[j][0].item<double>(), crop[j][1].item<double>();
      image_pixels.col(j) << image[j][0].item<double>(), image[j][1].item<double>();
    }
    const Eigen::Matrix3Xd crop_rays = prediction.sample.cameras[v].rays_world(crop_pixels);
    const geometry::Camera& original = raw.views[v].camera;
    const Eigen::Matrix3Xd image_rays =
        original.rays_world(original.undistort_pixels(image_pixels));
    for (int64_t j = 0; j < crop.size(0); ++j)
      EXPECT_LT((crop_rays.col(j).normalized() - image_rays.col(j).normalized()).norm(), 1e-5)
          << "view " << v << " joint " << j;
  }
  fs::remove_all(dir);
}

// The network sees the world in millimetres whatever the rig's unit: the same sample given by a
// rig in metres predicts the same 2D joints and the same 3D joints in metres. The pseudo-inverse
// FTL depends on the unit (its P is scaled to metres from millimetres), so without the conversion
// the metre rig's features and detections would differ.
TEST(Predict, ARigInMetresPredictsWhatTheSameRigInMillimetresDoes) {
  const std::string dir = fresh_dir("predict_units");
  const core::Config config = tiny_training_config(
      {"model.fusion=canonical", "model.ftl.transform=pseudo_inverse", "val.stride=100"});
  write_untrained_checkpoint(config, dir + "/model.ckpt");
  const auto dataset = data::make_dataset(train::validation_dataset_options(config));
  const data::RawSample raw = dataset->get(0);
  PredictRequest request = request_for(raw, dir, dir + "/model.ckpt");
  geometry::Rig rig = geometry::read_rig_yaml(request.rig);
  rig.unit = "mm";
  geometry::write_rig_yaml(rig, request.rig);
  const Prediction in_millimetres = run_predict(request);

  for (auto& camera : rig.cameras) camera.t /= 1000.0;
  rig.unit = "m";
  geometry::write_rig_yaml(rig, request.rig);
  const Prediction in_metres = run_predict(request);

  const auto detections_mm = in_millimetres.joints_2d_image.to(torch::kDouble);
  const auto detections_m = in_metres.joints_2d_image.to(torch::kDouble);
  EXPECT_LT((detections_m - detections_mm).abs().max().item<double>(), 1e-3);
  const auto joints_mm = in_millimetres.joints_3d.to(torch::kDouble);
  const auto joints_m = in_metres.joints_3d.to(torch::kDouble);
  ASSERT_TRUE(torch::isfinite(joints_mm).all().item<bool>());
  EXPECT_LT((1000.0 * joints_m - joints_mm).abs().max().item<double>(),
            1e-4 * joints_mm.abs().max().item<double>() + 1e-2);
  fs::remove_all(dir);
}

std::string hex_of(const std::string& text) {
  std::string hex;
  for (const unsigned char c : text) {
    char byte[3];
    std::snprintf(byte, sizeof byte, "%02x", c);
    hex += byte;
  }
  return hex;
}

// The JSON is valid whatever the camera names hold, and carries the rig's unit; Python's json
// module reads it and compares the names byte for byte.
TEST(Predict, TheJsonEscapesNamesAndCarriesTheRigsUnit) {
  if (!python_available()) GTEST_SKIP() << "no " << kPython;
  const std::string dir = fresh_dir("predict_json");
  const core::Config config = tiny_training_config();
  write_untrained_checkpoint(config, dir + "/model.ckpt");
  const auto dataset = data::make_dataset(train::validation_dataset_options(config));
  const data::RawSample raw = dataset->get(0);
  PredictRequest request = request_for(raw, dir, dir + "/model.ckpt");
  geometry::Rig rig = geometry::read_rig_yaml(request.rig);
  const std::vector<std::string> names = {"q\"x\\y", "line\nbreak", "tab\tand \x01"};
  ASSERT_EQ(rig.cameras.size(), names.size());
  for (size_t v = 0; v < names.size(); ++v) rig.cameras[v].name = names[v];
  rig.unit = "m";
  geometry::write_rig_yaml(rig, request.rig);
  run_predict(request);

  std::string expected;
  for (const auto& name : names) expected += (expected.empty() ? "" : ",") + hex_of(name);
  const auto check = run_command(std::string(kPython) +
                                 " -c \"import json, sys; d = json.load(open('" + request.json_out +
                                 "')); assert d['unit'] == 'm', d['unit']; "
                                 "names = [v['camera'].encode().hex() for v in d['views']]; "
                                 "assert names == sys.argv[1].split(','), names; "
                                 "assert len(d['joints_3d']) == len(d['joints'])\" " +
                                 expected);
  EXPECT_EQ(check.status, 0) << check.output;

  // A rig that states no unit gives null, not a unit it does not know.
  rig.unit.clear();
  geometry::write_rig_yaml(rig, request.rig);
  run_predict(request);
  const auto unstated =
      run_command(std::string(kPython) + " -c \"import json; d = json.load(open('" +
                  request.json_out + "')); assert d['unit'] is None, d['unit']\"");
  EXPECT_EQ(unstated.status, 0) << unstated.output;
  fs::remove_all(dir);
}

TEST(Predict, BadInputsExitNonZeroWithAMessage) {
  const std::string dir = fresh_dir("predict_bad");
  const core::Config config = tiny_training_config();
  write_untrained_checkpoint(config, dir + "/model.ckpt");
  const auto dataset = data::make_dataset(train::validation_dataset_options(config));
  const data::RawSample raw = dataset->get(0);
  const PredictRequest request = request_for(raw, dir, dir + "/model.ckpt");
  std::string base = std::string(MVPOSE_CLI_PATH) + " predict --model " + request.model +
                     " --rig " + request.rig + " --threads 1 --device cpu";
  const std::string images = request.images[0] + " " + request.images[1] + " " + request.images[2];
  fs::copy_file(dir + "/rig.yaml", dir + "/copy.yaml");
  std::ofstream(dir + "/broken.jpg") << "not a jpeg";
  struct Case {
    std::string arguments;
    std::string message;
  };
  const std::vector<Case> cases = {
      {" --images " + request.images[0] + " " + request.images[1], "2 image(s) for 3 camera(s)"},
      {" --images " + request.images[0] + " " + request.images[1] + " " + dir + "/broken.jpg",
       "broken.jpg"},
      {" --images " + images + " --cameras " + raw.id.cameras[0] + "," + raw.id.cameras[1] +
           ",nowhere",
       "nowhere"},
      {" --images " + images + " --cameras " + raw.id.cameras[0] + "," + raw.id.cameras[0] + "," +
           raw.id.cameras[0],
       "--cameras lists '" + raw.id.cameras[0] + "' twice"},
      {" --images " + images + " --bbox 1,2,3", "--bbox"},
      {" --images " + images + " --bbox 10,10,50,50 10,10,50,50 0,0,inf,50",
       "--bbox '0,0,inf,50': values must be finite"},
      {" --images " + images + " --bbox 10,10,50,50", "1 --bbox for 3 images"},
      {" --images " + images + " --bbox 10,10,50,50 10,10,50,50 5000,10,5050,50",
       "--bbox 3 (5000,10,5050,50) lies outside " + request.images[2]},
  };
  for (const auto& c : cases) {
    const auto result = run_command(base + c.arguments);
    EXPECT_NE(result.status, 0) << c.arguments;
    EXPECT_NE(result.output.find(c.message), std::string::npos) << c.arguments << "\n"
                                                                << result.output;
  }
  // A picture that cannot be written (its path is a folder) leaves no JSON either.
  const auto no_png =
      run_command(base + " --images " + images + " --out " + dir + "/q.json --png " + dir);
  EXPECT_NE(no_png.status, 0) << no_png.output;
  EXPECT_FALSE(fs::exists(dir + "/q.json"));
  const auto ok = run_command(base + " --images " + images + " --out " + dir + "/p.json");
  EXPECT_EQ(ok.status, 0) << ok.output;
  EXPECT_TRUE(fs::exists(dir + "/p.json"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvpose::deploy
