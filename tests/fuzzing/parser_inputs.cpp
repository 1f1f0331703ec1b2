#include "parser_inputs.h"

#include <torch/torch.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "../deploy/deploy_fixture.h"
#include "../geometry/three_cameras.h"
#include "../test_support.h"
#include "core/config.h"
#include "core/error.h"
#include "core/npy.h"
#include "data/totalcapture_dataset.h"
#include "data/transforms.h"
#include "deploy/model_file.h"
#include "eval/results.h"
#include "eval/results_reader.h"
#include "geometry/camera.h"
#include "geometry/triangulate_observations.h"
#include "synth/asf_amc.h"
#include "synth/bvh.h"
#include "train/checkpoint.h"
#include "train/trainer.h"

namespace mvpose::fuzzing {
namespace {

namespace fs = std::filesystem;

using mvpose::testing::read_bytes;

geometry::Rig three_cameras() {
  geometry::Rig rig = geometry::testing::three_cameras();
  rig.unit = "mm";
  for (auto& camera : rig.cameras) camera.distortion.coefficients = {-0.1, 0.01, 0.0, 0.0, 0.0};
  return rig;
}

// The real CMU skeleton and motion in ../shared (absent on a user's machine).
const fs::path& cmu_fixture() {
  static const fs::path cmu =
      fs::path(MVPOSE_SOURCE_DIR) / "../shared/data/real/cmu-mocap-asfamc-02";
  return cmu;
}

ParserInput rig_yaml() {
  return {"rig_yaml", "rig.yaml",
          [](const std::string& folder) -> std::optional<std::string> {
            geometry::write_rig_yaml(three_cameras(), folder + "/seed.yaml");
            return read_bytes(folder + "/seed.yaml");
          },
          [](const std::string& path) { geometry::read_rig_yaml(path); }};
}

ParserInput observation_csv() {
  return {"observation_csv", "observations.csv",
          [](const std::string&) -> std::optional<std::string> {
            return "frame,joint,camera,u,v,confidence\n"
                   "0,0,c0,512.5,490.25,1\n0,0,c1,480,501,0.5\n0,0,c2,500,500,1\n"
                   "1,3,c0,300,700,1\n1,3,c2,650,720,0.9\n";
          },
          [](const std::string& path) {
            static const geometry::Rig rig = three_cameras();
            geometry::triangulate_observations(rig, geometry::read_observations_csv(path, rig));
          }};
}

ParserInput config_yaml() {
  return {"config_yaml", "child.yaml",
          [](const std::string& folder) -> std::optional<std::string> {
            std::ofstream(folder + "/base.yaml")
                << "model:\n  backbone:\n    depth: 18\n    width: 16\n";
            return "_base_: base.yaml\n"
                   "data:\n  root: data/small\n  subjects: [S1, S5]\n  input_size: 64\n"
                   "model:\n  input_size: 64\n  fusion: canonical\n  soft_argmax:\n"
                   "    beta: 1.0\n"
                   "train:\n  stage1:\n    epochs: 3\n    optim:\n      algorithm: adam\n"
                   "      lr: 1.0e-3\n";
          },
          [](const std::string& path) { core::Config::resolve(train::run_schema(), path); }};
}

ParserInput npy() {
  return {"npy", "array.npy",
          [](const std::string& folder) -> std::optional<std::string> {
            core::write_npy(
                folder + "/seed.npy",
                core::make_npy(std::vector<float>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12}, {3, 4}));
            return read_bytes(folder + "/seed.npy");
          },
          [](const std::string& path) { core::read_npy(path); }};
}

ParserInput checkpoint() {
  return {"checkpoint", "run.ckpt",
          [](const std::string& folder) -> std::optional<std::string> {
            torch::nn::Linear net(3, 2);
            torch::optim::SGD optimizer(net->parameters(),
                                        torch::optim::SGDOptions(0.1).momentum(0.9));
            net->forward(torch::ones({1, 3})).sum().backward();
            optimizer.step();
            train::Checkpoint checkpoint = train::capture_checkpoint(*net, &optimizer);
            checkpoint.config_yaml = "model:\n  fusion: canonical\n";
            checkpoint.step = 7;
            checkpoint.metric = 12.5;
            train::save_checkpoint(folder + "/seed.ckpt", checkpoint);
            return read_bytes(folder + "/seed.ckpt");
          },
          [](const std::string& path) { train::load_checkpoint(path); }, 800};
}

ParserInput model_export() {
  return {"export", "model.pt",
          [](const std::string& folder) -> std::optional<std::string> {
            const core::Config config = mvpose::testing::tiny_training_config();
            mvpose::testing::write_untrained_checkpoint(config, folder + "/model.ckpt");
            deploy::export_model(folder + "/model.ckpt", folder + "/seed.pt");
            return read_bytes(folder + "/seed.pt");
          },
          [](const std::string& path) { deploy::load_model(path); }, 300};
}

ParserInput eval_json() {
  return {"eval_json", "eval.json",
          [](const std::string& folder) -> std::optional<std::string> {
            eval::ResultsAccumulator accumulator;
            eval::SampleErrors walking, sitting;
            walking.mpjpe = 40.0;
            walking.mpjpe_root_relative = 30.0;
            walking.mpjpe_2d = {2.0, 3.0};
            sitting.mpjpe = 50.0;
            sitting.mpjpe_root_relative = 35.0;
            sitting.mpjpe_2d = {1.0, 4.0};
            accumulator.add({"h36m", "S9", "Walking", 1, 0, {"c1", "c2"}}, walking);
            accumulator.add({"h36m", "S9", "Sitting", 1, 4, {"c1", "c2"}}, sitting);
            eval::write_results_json(folder + "/seed.json",
                                     {accumulator.summarize("canonical fusion", {})});
            return read_bytes(folder + "/seed.json");
          },
          [](const std::string& path) { eval::read_results_json(path); }};
}

ParserInput bvh() {
  return {"bvh", "clip.bvh",
          [](const std::string&) -> std::optional<std::string> {
            return "HIERARCHY\nROOT Hips\n{\n  OFFSET 0.0 0.0 0.0\n"
                   "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                   "  JOINT Chest\n  {\n    OFFSET 0.0 5.2 0.0\n"
                   "    CHANNELS 3 Zrotation Xrotation Yrotation\n"
                   "    End Site\n    {\n      OFFSET 0.0 4.0 0.0\n    }\n  }\n"
                   "  JOINT LeftHip\n  {\n    OFFSET 1.6 -0.5 0.0\n"
                   "    CHANNELS 3 Zrotation Xrotation Yrotation\n"
                   "    End Site\n    {\n      OFFSET 0.0 -7.0 0.0\n    }\n  }\n}\n"
                   "MOTION\nFrames: 2\nFrame Time: 0.008333\n"
                   "0.1 17.0 0.2 1.0 2.0 3.0 4.0 5.0 6.0 7.0 8.0 9.0\n"
                   "0.2 17.1 0.3 1.5 2.5 3.5 4.5 5.5 6.5 7.5 8.5 9.5\n";
          },
          [](const std::string& path) { synth::read_bvh(path); }};
}

ParserInput asf() {
  return {"asf", "skeleton.asf",
          [](const std::string&) -> std::optional<std::string> {
            if (!fs::exists(cmu_fixture() / "02.asf")) return std::nullopt;
            return read_bytes((cmu_fixture() / "02.asf").string());
          },
          [](const std::string& path) { synth::read_asf(path); }, 600};
}

ParserInput amc() {
  // The skeleton the motion refers to, read while preparing.
  auto skeleton = std::make_shared<synth::AsfSkeleton>();
  return {"amc", "motion.amc",
          [skeleton](const std::string&) -> std::optional<std::string> {
            if (!fs::exists(cmu_fixture() / "02_01.amc")) return std::nullopt;
            *skeleton = synth::read_asf((cmu_fixture() / "02.asf").string());
            // The header and the first three frames.
            const std::string amc = read_bytes((cmu_fixture() / "02_01.amc").string());
            const size_t fourth = amc.find("\n4\n");
            if (fourth == std::string::npos)
              throw Error((cmu_fixture() / "02_01.amc").string() + ": has no fourth frame");
            return amc.substr(0, fourth + 1);
          },
          [skeleton](const std::string& path) { synth::read_amc(path, *skeleton); }, 1000};
}

ParserInput totalcapture_calibration() {
  return {"totalcapture_calibration", "calibration.cal",
          [](const std::string&) -> std::optional<std::string> {
            std::ostringstream calibration;
            calibration << "2 1\n";
            for (const auto& camera : three_cameras().cameras) {
              if (camera.name == "c2") break;
              calibration << "0 1079 0 1919\n"
                          << camera.K(0, 0) << " " << camera.K(1, 1) << " 960 540\n-0.1\n";
              for (int r = 0; r < 3; ++r)
                calibration << camera.R(r, 0) << " " << camera.R(r, 1) << " " << camera.R(r, 2)
                            << "\n";
              calibration << camera.t.x() / 1000 << " " << camera.t.y() / 1000 << " "
                          << camera.t.z() / 1000 << "\n";
            }
            return calibration.str();
          },
          [](const std::string& path) { data::read_totalcapture_calibration(path); }};
}

ParserInput totalcapture_ground_truth() {
  return {"totalcapture_ground_truth", "gt_skel_gbl_pos.txt",
          [](const std::string&) -> std::optional<std::string> {
            std::ostringstream ground_truth;
            for (int j = 0; j < 21; ++j) ground_truth << "J" << j << "\t";
            ground_truth << "\n";
            for (int f = 0; f < 2; ++f)
              for (int j = 0; j < 21; ++j)
                ground_truth << 0.5 * j + f << " " << 30.0 + j << " " << -2.0 * j
                             << (j < 20 ? " " : "\n");
            return ground_truth.str();
          },
          [](const std::string& path) { data::read_totalcapture_skeleton(path); }};
}

ParserInput jpeg() {
  return {"jpeg", "image.jpg",
          [](const std::string&) -> std::optional<std::string> {
            // A small colour gradient, so that every 8x8 block carries coefficients.
            cv::Mat image(24, 32, CV_8UC3);
            for (int y = 0; y < image.rows; ++y)
              for (int x = 0; x < image.cols; ++x)
                image.at<cv::Vec3b>(y, x) =
                    cv::Vec3b(static_cast<uchar>(8 * x), static_cast<uchar>(10 * y),
                              static_cast<uchar>(4 * (x + y)));
            std::vector<uchar> bytes;
            cv::imencode(".jpg", image, bytes);
            return std::string(bytes.begin(), bytes.end());
          },
          [](const std::string& path) { data::read_image(path); }};
}

}  // namespace

const std::vector<ParserInput>& parser_inputs() {
  static const std::vector<ParserInput> all = {rig_yaml(),
                                               observation_csv(),
                                               config_yaml(),
                                               npy(),
                                               checkpoint(),
                                               model_export(),
                                               eval_json(),
                                               bvh(),
                                               asf(),
                                               amc(),
                                               totalcapture_calibration(),
                                               totalcapture_ground_truth(),
                                               jpeg()};
  return all;
}

const ParserInput& parser_input(const std::string& name) {
  std::string names;
  for (const auto& input : parser_inputs()) {
    if (input.name == name) return input;
    names += (names.empty() ? "" : ", ") + input.name;
  }
  throw Error("no parser named '" + name + "' (there are: " + names + ")");
}

}  // namespace mvpose::fuzzing
