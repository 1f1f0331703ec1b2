#include "models/resnet.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <vector>

#include "../test_support.h"
#include "core/error.h"
#include "core/tensor_file.h"
#include "models/state_dict.h"

namespace mvpose::models {
namespace {

using mvpose::testing::error_of;

std::filesystem::path temp_dir() {
  const auto dir = std::filesystem::temp_directory_path() / "mvpose_resnet_test";
  std::filesystem::create_directories(dir);
  return dir;
}

bool python_with_torchvision() {
  return std::system("/usr/bin/python3 -c 'import torch, torchvision' > /dev/null 2>&1") == 0;
}

// Runs scripts/export_torchvision_weights.py; returns its exit status.
int export_weights(const std::string& arch, const std::string& out, const std::string& extra) {
  const std::string command = std::string("/usr/bin/python3 ") + MVPOSE_SOURCE_DIR +
                              "/scripts/export_torchvision_weights.py --arch " + arch + " --out " +
                              out + " " + extra + " > /dev/null";
  return std::system(command.c_str());
}

TEST(ResNet, ParameterNamesAreTorchvisionsForBothBlockTypes) {
  // Names written out from torchvision's resnet18/resnet50 definitions (fc excluded).
  ResNet r18(ResNetOptions{18, 64, "", false});
  std::set<std::string> names;
  for (const auto& p : r18->named_parameters()) names.insert(p.key());
  for (const auto& b : r18->named_buffers()) names.insert(b.key());
  for (const char* expected :
       {"conv1.weight", "bn1.weight", "bn1.running_var", "bn1.num_batches_tracked",
        "layer1.0.conv1.weight", "layer1.1.bn2.bias", "layer2.0.downsample.0.weight",
        "layer2.0.downsample.1.running_mean", "layer4.1.conv2.weight"})
    EXPECT_TRUE(names.count(expected)) << expected;
  EXPECT_FALSE(names.count("layer1.0.downsample.0.weight"));  // no shortcut conv in layer1
  // From Debian's torchvision: resnet18 without fc has 60 parameter tensors, 60 buffers.
  EXPECT_EQ(r18->named_parameters().size(), 60u);
  EXPECT_EQ(r18->named_buffers().size(), 60u);
  int64_t count = 0;
  for (const auto& p : r18->parameters()) count += p.numel();
  EXPECT_EQ(count, 11689512 - (512 * 1000 + 1000));

  ResNet r50(ResNetOptions{50, 64, "", false});
  names.clear();
  for (const auto& p : r50->named_parameters()) names.insert(p.key());
  for (const char* expected : {"layer1.0.conv3.weight", "layer1.0.bn3.weight",
                               "layer1.0.downsample.0.weight", "layer3.5.conv2.weight"})
    EXPECT_TRUE(names.count(expected)) << expected;
  count = 0;
  for (const auto& p : r50->parameters()) count += p.numel();
  EXPECT_EQ(count, 25557032 - (2048 * 1000 + 1000));  // torchvision resnet50 without fc
}

TEST(ResNet, EveryDepthHasOutputStride32AndItsChannels) {
  torch::NoGradGuard no_grad;
  const auto x = torch::randn({1, 3, 64, 64});
  for (int64_t depth : {18, 34, 50, 101, 152}) {
    ResNet net(ResNetOptions{depth, 64, "", false});
    net->eval();
    const int64_t channels = depth < 50 ? 512 : 2048;
    EXPECT_EQ(net->out_channels(), channels) << depth;
    EXPECT_EQ(net->forward(x).sizes(), torch::IntArrayRef({1, channels, 2, 2})) << depth;
  }
}

TEST(ResNet, ANarrowEncoderKeepsTorchvisionsNamesWithScaledChannels) {
  torch::NoGradGuard no_grad;
  ResNet full(ResNetOptions{18, 64, "", false});
  ResNet narrow(ResNetOptions{18, 16, "", false});
  EXPECT_EQ(narrow->out_channels(), 128);  // 16 << 3
  // Held here: find() points into the dict, which named_parameters() returns by value.
  const auto narrow_parameters = narrow->named_parameters();
  ASSERT_EQ(narrow_parameters.size(), full->named_parameters().size());
  for (const auto& item : full->named_parameters()) {
    const auto* p = narrow_parameters.find(item.key());
    ASSERT_NE(p, nullptr) << item.key();
    // Every tensor shrinks by the width ratio (4) in each channel dimension: once for BN vectors
    // and the stem (its 3 input channels stay), twice for the other convolutions.
    const bool one_channel_dim = item.value().dim() == 1 || item.key() == "conv1.weight";
    EXPECT_EQ(p->numel() * (one_channel_dim ? 4 : 16), item.value().numel()) << item.key();
  }
  narrow->eval();
  EXPECT_EQ(narrow->forward(torch::randn({1, 3, 64, 64})).sizes(),
            torch::IntArrayRef({1, 128, 2, 2}));
  EXPECT_THROW(ResNet(ResNetOptions{18, 12, "", false}), Error);
}

TEST(ResNet, ConvolutionMacsMatchACountOverTorchvisionsModules) {
  // Reference: Debian's torchvision with forward hooks summing out_h x out_w x weight.numel()
  // over every Conv2d (resnet18 at 224 px is the well-known 1.82 GMACs).
  EXPECT_EQ(ResNet(ResNetOptions{18, 64, "", false})->macs(224, 224), 1813561344);
  EXPECT_EQ(ResNet(ResNetOptions{50, 64, "", false})->macs(96, 96), 750698496);
}

TEST(ResNet, UnknownDepthIsAnError) {
  EXPECT_NE(error_of([] {
              ResNet{ResNetOptions{42, 64, "", false}};
            }).find("18, 34, 50, 101 or 152"),
            std::string::npos);
}

TEST(ResNet, TrainModeUpdatesBatchNormStatisticsEvalDoesNot) {
  ResNet net(ResNetOptions{18, 64, "", false});
  const auto x = torch::randn({2, 3, 64, 64});
  const auto before = net->bn1->running_mean.clone();
  net->train();
  net->forward(x);
  EXPECT_GT((net->bn1->running_mean - before).abs().max().item<double>(), 0.0);
  net->eval();
  const auto after_train = net->bn1->running_mean.clone();
  torch::NoGradGuard no_grad;
  const auto y1 = net->forward(x);
  const auto y2 = net->forward(x);
  EXPECT_TRUE(torch::equal(net->bn1->running_mean, after_train));
  EXPECT_TRUE(torch::equal(y1, y2));
}

TEST(ResNet, FrozenBatchNormStaysInEvalModeWhenTraining) {
  ResNet net(ResNetOptions{18, 64, "", true});
  net->train();
  EXPECT_TRUE(net->is_training());
  EXPECT_FALSE(net->bn1->is_training());
  const auto before = net->layer2->named_buffers()["0.bn1.running_mean"].clone();
  net->forward(torch::randn({2, 3, 64, 64}));
  EXPECT_TRUE(torch::equal(net->layer2->named_buffers()["0.bn1.running_mean"], before));
}

TEST(ResNet, MatchesTorchvisionForwardAfterLoadingItsWeights) {
  if (!python_with_torchvision())
    GTEST_SKIP() << "/usr/bin/python3 with torch and torchvision not found";
  for (const auto& [arch, depth] : {std::pair<std::string, int64_t>{"resnet18", 18},
                                    std::pair<std::string, int64_t>{"resnet50", 50}}) {
    const auto weights = (temp_dir() / (arch + ".pt")).string();
    const auto parity = (temp_dir() / (arch + "_parity.pt")).string();
    ASSERT_EQ(export_weights(arch, weights,
                             "--seed 3 --perturb-bn --parity-out " + parity +
                                 " --parity-size 64 --parity-batch 2"),
              0);
    ResNet net(ResNetOptions{depth, 64, weights, false});
    net->eval();
    const auto expected = core::read_tensor_dict(parity);
    torch::NoGradGuard no_grad;
    const auto y = net->forward(expected.at("input"));
    ASSERT_EQ(y.sizes(), expected.at("output").sizes()) << arch;
    EXPECT_LT((y - expected.at("output")).abs().max().item<double>(), 1e-4) << arch;
    // The comparison is not trivially passed by a near-zero output.
    EXPECT_GT(expected.at("output").abs().max().item<double>(), 0.1) << arch;
  }
}

// README's command for exporting ImageNet weights, run as written but for its two paths: the
// ImageNet file in a user's torchvision cache is replaced by a torchvision state dict of the same
// architecture saved here (random weights, the same names and shapes), the output by a
// temporary file. The exported file must load into the encoder.
TEST(ResNet, TheReadmeExportCommandRunsAsWritten) {
  if (!python_with_torchvision())
    GTEST_SKIP() << "/usr/bin/python3 with torch and torchvision not found";
  std::ifstream readme(std::string(MVPOSE_SOURCE_DIR) + "/README.md");
  std::string line, command;
  while (std::getline(readme, line))
    if (line.find("/usr/bin/python3 scripts/export_torchvision_weights.py") != std::string::npos)
      command = line;
  ASSERT_FALSE(command.empty()) << "README.md documents no export command";
  std::istringstream words(command);
  std::vector<std::string> tokens;
  for (std::string word; words >> word;) tokens.push_back(word);
  const auto value_of = [&](const std::string& flag) -> std::string& {
    const auto at = std::find(tokens.begin(), tokens.end(), flag);
    if (at == tokens.end() || at + 1 == tokens.end()) {
      static std::string none;
      ADD_FAILURE() << "README's command has no " << flag << ": " << command;
      return none;
    }
    return *(at + 1);
  };
  const std::string arch = value_of("--arch");
  ASSERT_EQ(arch.rfind("resnet", 0), 0u) << command;
  const auto cache = (temp_dir() / "imagenet_stand_in.pth").string();
  const auto out = (temp_dir() / "readme_export.pt").string();
  ASSERT_EQ(std::system(("/usr/bin/python3 -c 'import sys, torch, torchvision; "
                         "torch.save(getattr(torchvision.models, sys.argv[1])(weights=None)"
                         ".state_dict(), sys.argv[2])' " +
                         arch + " " + cache)
                            .c_str()),
            0);
  value_of("--state-dict") = cache;
  value_of("--out") = out;
  std::string rewritten = "cd " + std::string(MVPOSE_SOURCE_DIR) + " &&";
  for (const auto& token : tokens) rewritten += " " + token;
  ASSERT_EQ(std::system((rewritten + " > /dev/null").c_str()), 0) << rewritten;
  ResNet net(ResNetOptions{std::stoi(arch.substr(6)), 64, out, false});
  const auto saved = core::read_tensor_dict(out);
  EXPECT_TRUE(torch::equal(net->conv1->weight, saved.at("conv1.weight")));
}

TEST(ResNet, LoadingNamesTheFirstMissingUnexpectedOrMismatchedEntry) {
  const auto dir = temp_dir();
  ResNet net(ResNetOptions{18, 64, "", false});
  // Files written here by LibTorch's own pickle_save, in the format torch.save writes.
  auto save = [&](const std::string& name, const c10::Dict<std::string, torch::Tensor>& dict) {
    const auto bytes = torch::pickle_save(dict);
    const auto path = (dir / name).string();
    std::ofstream(path, std::ios::binary)
        .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return path;
  };
  c10::Dict<std::string, torch::Tensor> full;
  for (const auto& p : net->named_parameters()) full.insert(p.key(), p.value().detach().clone());
  for (const auto& b : net->named_buffers()) full.insert(b.key(), b.value().clone());

  auto missing = full.copy();
  ASSERT_EQ(missing.erase("layer3.1.bn2.bias"), 1u);
  EXPECT_NE(error_of([&] {
              load_state_dict(*net, save("missing.pt", missing));
            }).find("missing 'layer3.1.bn2.bias'"),
            std::string::npos);
  auto unexpected = full.copy();
  unexpected.insert("layer5.weight", torch::zeros({2}));
  EXPECT_NE(error_of([&] {
              load_state_dict(*net, save("unexpected.pt", unexpected));
            }).find("unexpected 'layer5.weight'"),
            std::string::npos);
  auto mismatched = full.copy();
  mismatched.insert_or_assign("conv1.weight", torch::zeros({64, 3, 3, 3}));
  EXPECT_NE(error_of([&] {
              load_state_dict(*net, save("mismatched.pt", mismatched));
            }).find("'conv1.weight' is [64, 3, 3, 3] Float, the model expects [64, 3, 7, 7] Float"),
            std::string::npos);
  // A classifier is tolerated when asked for (the encoder drops torchvision's fc on purpose).
  auto with_fc = full.copy();
  with_fc.insert("fc.weight", torch::zeros({1000, 512}));
  EXPECT_NO_THROW(load_state_dict(*net, save("with_fc.pt", with_fc), {"fc."}));
  const std::string absent = (dir / "absent.pt").string();
  EXPECT_NE(error_of([&] {
              load_state_dict(*net, absent);
            }).find("cannot read tensor file " + absent + ": No such file"),
            std::string::npos);
}

}  // namespace
}  // namespace mvpose::models

namespace mvpose::models {
namespace {

// Channels-last is a memory layout: the same features (to rounding) from NCHW input, plain or
// folded, with NCHW-contiguous output; the convolution weights are stored NHWC.
TEST(ResNet, ChannelsLastGivesTheSameFeatures) {
  // Rounding of another summation order, relative to the features' scale (up to a few hundred).
  const auto close = [](const torch::Tensor& a, const torch::Tensor& b) {
    return (a - b).abs().max().item<double>() <= 1e-5 * b.abs().max().item<double>();
  };
  for (const int64_t depth : {18, 50}) {
    torch::manual_seed(3);
    ResNet net(ResNetOptions{depth, 16, "", false});
    net->eval();
    torch::NoGradGuard no_grad;
    const torch::Tensor images = torch::randn({2, 3, 64, 96});
    const torch::Tensor plain = net(images);
    net->use_channels_last();
    EXPECT_TRUE(net->conv1->weight.is_contiguous(at::MemoryFormat::ChannelsLast));
    const torch::Tensor nhwc = net(images);
    EXPECT_TRUE(nhwc.is_contiguous());
    EXPECT_TRUE(close(nhwc, plain)) << "depth " << depth;
    net->fold_batchnorm();
    net->use_channels_last();
    EXPECT_TRUE(close(net(images), plain)) << "folded, depth " << depth;
  }
}

}  // namespace
}  // namespace mvpose::models
