// Pretrained pose_resnet weights as the algebraic-triangulation peer saves them: the fixture is
// built in Python from torchvision's resnet18 and a simple-baselines decoder, named and nested
// as the peer's files are (legacy torch.save format, {'state_dict': ...}, `module.backbone.`
// prefixes, an alg_confidences head and a volumetric layer mvpose has no place for), then
// converted by scripts/export_pose_resnet_weights.py. mvpose's encoder + decoder must then give
// the Python network's heatmaps, and the report must account for every tensor.

#include "models/pretrained.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "../test_support.h"
#include "core/error.h"
#include "core/tensor_file.h"
#include "models/multiview_pose.h"

namespace mvpose::models {
namespace {

using mvpose::testing::error_of;
using mvpose::testing::kPython;
using mvpose::testing::run_command;

constexpr const char* kPeerFixture = R"(
import sys, torch, torch.nn as nn, torchvision
out = sys.argv[1]
torch.manual_seed(0)
resnet = torchvision.models.resnet18()
layers, inputs = [], 512
for _ in range(3):
    layers += [nn.ConvTranspose2d(inputs, 256, 4, stride=2, padding=1, bias=False),
               nn.BatchNorm2d(256), nn.ReLU(inplace=True)]
    inputs = 256
deconv, final = nn.Sequential(*layers), nn.Conv2d(256, 17, 1)
confidences = nn.Sequential(nn.Conv2d(512, 8, 3, padding=1), nn.BatchNorm2d(8))
with torch.no_grad():
    for m in list(resnet.modules()) + list(deconv.modules()):
        if isinstance(m, nn.BatchNorm2d):
            m.running_mean.normal_(0, 0.1); m.running_var.uniform_(0.5, 1.5)
            m.weight.uniform_(0.5, 1.5); m.bias.normal_(0, 0.1)
state = {}
for prefix, part in (('', resnet), ('deconv_layers.', deconv), ('final_layer.', final),
                     ('alg_confidences.features.', confidences)):
    for k, v in part.state_dict().items():
        if not k.startswith('fc.'):
            state['module.backbone.' + prefix + k] = v
state['module.process_features.weight'] = torch.randn(32, 256, 1, 1)
torch.save({'state_dict': state, 'epoch': 3}, out + '/pose_resnet.pth',
           _use_new_zipfile_serialization=False)
resnet.eval(); deconv.eval()
x = torch.randn(2, 3, 64, 64)
with torch.no_grad():
    t = resnet.maxpool(resnet.relu(resnet.bn1(resnet.conv1(x))))
    heatmaps = final(deconv(resnet.layer4(resnet.layer3(resnet.layer2(resnet.layer1(t))))))
torch.save({'input': x, 'heatmaps': heatmaps, 'deconv2': deconv[3].weight.detach(),
            'bn3_var': deconv[7].running_var, 'conv1': resnet.conv1.weight.detach()},
           out + '/forward.pt')
print(len(state))
)";

bool python_with_torchvision() {
  return std::filesystem::exists(kPython) &&
         run_command(std::string(kPython) + " -c 'import torch, torchvision'").status == 0;
}

class PoseResNetWeights : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!python_with_torchvision()) GTEST_SKIP() << kPython << " with torch and torchvision";
    dir_ = mvpose::testing::empty_temp_dir(
        "mvpose_pretrained_test", ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::ofstream(dir_ + "/fixture.py") << kPeerFixture;
    const auto fixture = run_command(std::string(kPython) + " " + dir_ + "/fixture.py " + dir_);
    ASSERT_EQ(fixture.status, 0) << fixture.output;
    file_tensors_ = std::stoul(fixture.output);
    const auto converted =
        run_command(std::string(kPython) +
                    " " MVPOSE_SOURCE_DIR "/scripts/export_pose_resnet_weights.py --checkpoint " +
                    dir_ + "/pose_resnet.pth --out " + weights());
    ASSERT_EQ(converted.status, 0) << converted.output;
  }
  void TearDown() override {
    if (!dir_.empty()) std::filesystem::remove_all(dir_);
  }
  std::string weights() const { return dir_ + "/pose_resnet.pt"; }

  // The peer's network shape: ResNet-18 at torchvision's width, a 256-wide kernel-4 decoder.
  ModelOptions options(bool decoder, int64_t joints = 17) const {
    ModelOptions options;
    options.backbone.depth = 18;
    options.backbone.width = 64;
    options.backbone.weights = weights();
    options.pretrained_decoder = decoder;
    options.fusion.kind = FusionKind::kBaseline;
    options.decoder.channels = 256;
    options.decoder.kernel = 4;
    options.joints = joints;
    options.input_size = 64;
    return options;
  }

  std::string dir_;
  size_t file_tensors_ = 0;
};

size_t count_starting(const std::vector<std::pair<std::string, std::string>>& items,
                      const std::string& prefix) {
  return std::count_if(items.begin(), items.end(),
                       [&](const auto& item) { return item.first.rfind(prefix, 0) == 0; });
}

TEST_F(PoseResNetWeights, EncoderAndDecoderGiveThePeersHeatmaps) {
  MultiViewPose model(options(/*decoder=*/true));
  model->eval();
  const auto reference = core::read_tensor_dict(dir_ + "/forward.pt");
  torch::NoGradGuard no_grad;
  const auto heatmaps = model->decoder(model->encoder(reference.at("input")));
  ASSERT_EQ(heatmaps.sizes(), reference.at("heatmaps").sizes());
  EXPECT_LT((heatmaps - reference.at("heatmaps")).abs().max().item<double>(), 1e-4);
  EXPECT_TRUE(torch::equal(model->decoder->deconv2->weight, reference.at("deconv2")));
  EXPECT_TRUE(torch::equal(model->decoder->bn3->running_var, reference.at("bn3_var")));
  EXPECT_TRUE(torch::equal(model->encoder->conv1->weight, reference.at("conv1")));

  ASSERT_TRUE(model->pretrained().has_value());
  const PretrainedReport& report = *model->pretrained();
  EXPECT_EQ(report.layout, "pose_resnet");
  // Every tensor of the file is used or left out, and only the peer's extra heads are left out.
  EXPECT_EQ(report.used.size() + report.left_out.size(), file_tensors_);
  EXPECT_EQ(report.left_out.size(), count_starting(report.left_out, "module.backbone.alg_") +
                                        count_starting(report.left_out, "module.process_"));
  EXPECT_EQ(count_starting(report.left_out, "module.process_features."), 1u);
  EXPECT_EQ(count_starting(report.left_out, "module.backbone.alg_confidences."), 7u);
  // The decoder's 3 x (weight + 5 BatchNorm tensors) and the final layer's 2 are the renamed.
  EXPECT_EQ(report.renamed(), 20u);
  EXPECT_TRUE(report.missing.empty()) << report.listing();
  const std::string listing = report.listing();
  EXPECT_NE(listing.find("used      module.backbone.deconv_layers.3.weight -> "
                         "decoder.deconv2.weight"),
            std::string::npos)
      << listing;
  EXPECT_NE(listing.find("used      module.backbone.layer4.1.bn2.running_var -> "
                         "encoder.layer4.1.bn2.running_var"),
            std::string::npos);
  EXPECT_NE(report.summary().find("set: encoder, decoder"), std::string::npos) << report.summary();
}

TEST_F(PoseResNetWeights, TheDecoderIsLeftOutUnlessAskedAndAFinalLayerForOtherJointsAlways) {
  {
    ModelOptions canonical = options(/*decoder=*/false);
    canonical.fusion.kind = FusionKind::kCanonical;
    canonical.fusion.channels = 48;
    MultiViewPose model(canonical);
    const PretrainedReport& report = *model->pretrained();
    // 3 x 6 deconv tensors and 2 final-layer tensors, with why.
    EXPECT_EQ(count_starting(report.left_out, "module.backbone.deconv_layers."), 18u);
    EXPECT_EQ(count_starting(report.left_out, "module.backbone.final_layer."), 2u);
    for (const auto& [name, why] : report.left_out) {
      if (name.find("deconv_layers") != std::string::npos) {
        EXPECT_EQ(why, "decoder tensor; model.decoder.pretrained is false");
      }
    }
    EXPECT_EQ(report.renamed(), 0u);
    const auto missing = [&](const std::string& name) {
      return std::find(report.missing.begin(), report.missing.end(), name) != report.missing.end();
    };
    EXPECT_TRUE(missing("fusion.down.weight"));
    EXPECT_TRUE(missing("decoder.deconv1.weight"));
    EXPECT_FALSE(missing("encoder.conv1.weight"));
  }
  {
    MultiViewPose model(options(/*decoder=*/true, /*joints=*/16));
    const PretrainedReport& report = *model->pretrained();
    ASSERT_EQ(count_starting(report.left_out, "module.backbone.final_layer."), 2u)
        << report.listing();
    EXPECT_NE(report.listing().find("(another number of joints)"), std::string::npos);
    EXPECT_EQ(report.renamed(), 18u);      // the deconvolutions are still used
    EXPECT_EQ(report.missing.size(), 2u);  // decoder.final_layer.weight and .bias
  }
}

TEST_F(PoseResNetWeights, FilesThatDoNotFitAreErrorsNamingTheFileAndTheTensor) {
  ModelOptions narrow = options(/*decoder=*/true);
  narrow.decoder.channels = 128;
  std::string error = error_of([&] { MultiViewPose model(narrow); });
  EXPECT_NE(error.find(weights()), std::string::npos) << error;
  EXPECT_NE(error.find("'module.backbone.deconv_layers.0.weight' is [512, 256, 4, 4]"),
            std::string::npos)
      << error;
  // Without the decoder, the same width is no problem: its tensors are left out.
  narrow.pretrained_decoder = false;
  EXPECT_NO_THROW({ MultiViewPose unused(narrow); });

  ModelOptions deeper = options(/*decoder=*/false);
  deeper.backbone.depth = 34;
  error = error_of([&] { MultiViewPose model(deeper); });
  EXPECT_NE(error.find("no tensor for the model's 'encoder.layer1.2.bn1.bias'"), std::string::npos)
      << error;

  ModelOptions no_file = options(/*decoder=*/true);
  no_file.backbone.weights.clear();
  EXPECT_NE(error_of([&] { MultiViewPose model(no_file); }).find("decoder.pretrained: needs"),
            std::string::npos);

  // A torchvision classifier file has no decoder to take.
  const std::string torchvision = dir_ + "/resnet18.pt";
  ASSERT_EQ(run_command(std::string(kPython) +
                        " " MVPOSE_SOURCE_DIR
                        "/scripts/export_torchvision_weights.py --arch resnet18 --out " +
                        torchvision)
                .status,
            0);
  ModelOptions classifier = options(/*decoder=*/true);
  classifier.backbone.weights = torchvision;
  EXPECT_NE(error_of([&] { MultiViewPose model(classifier); }).find("holds no decoder"),
            std::string::npos);
  classifier.pretrained_decoder = false;
  MultiViewPose from_torchvision(classifier);
  EXPECT_EQ(from_torchvision->pretrained()->layout, "torchvision");
  EXPECT_EQ(from_torchvision->pretrained()->renamed(), 0u);

  // The converter refuses a file that is not a pose_resnet.
  const auto refused =
      run_command(std::string(kPython) +
                  " " MVPOSE_SOURCE_DIR "/scripts/export_pose_resnet_weights.py --checkpoint " +
                  torchvision + " --out " + dir_ + "/not.pt");
  EXPECT_NE(refused.status, 0);
  EXPECT_NE(refused.output.find("not a pose_resnet"), std::string::npos) << refused.output;
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/not.pt"));
}

}  // namespace
}  // namespace mvpose::models
