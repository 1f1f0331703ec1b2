// BatchNorm folded into the convolutions gives the network's outputs to rounding, for each
// encoder block kind, both decoder kernels and the fusion modules, with BatchNorm statistics and
// affine terms far from the identity; a folded network refuses to train.

#include "models/batchnorm_fold.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "../test_support.h"
#include "models/multiview_pose.h"
#include "test_cameras.h"

namespace mvpose::models {
namespace {

void perturb_batchnorm(MultiViewPoseImpl& model) {
  torch::NoGradGuard no_grad;
  for (auto& item : model.named_modules()) {
    if (auto* bn = item.value()->as<torch::nn::BatchNorm2dImpl>()) {
      bn->weight.uniform_(0.5, 1.5);
      bn->bias.normal_(0.0, 0.2);
      bn->running_mean.normal_(0.0, 0.2);
      bn->running_var.uniform_(0.3, 2.0);
    }
  }
}

struct Case {
  int64_t depth, width, kernel;
  FusionKind fusion;
};

TEST(BatchNormFold, FoldedNetworksGiveTheSameOutputs) {
  for (const Case& c :
       {Case{18, 16, 4, FusionKind::kCanonical}, Case{50, 8, 3, FusionKind::kBaseline},
        Case{34, 8, 4, FusionKind::kFusion}}) {
    SCOPED_TRACE("ResNet-" + std::to_string(c.depth) + ", kernel " + std::to_string(c.kernel));
    torch::manual_seed(2);
    ModelOptions options;
    options.backbone.depth = c.depth;
    options.backbone.width = c.width;
    options.decoder.channels = 16;
    options.decoder.kernel = c.kernel;
    options.fusion.kind = c.fusion;
    options.fusion.channels = 24;
    options.fusion.views = 3;
    options.input_size = 64;
    MultiViewPose model(options);
    perturb_batchnorm(*model);
    model->eval();
    const auto images = torch::randn({2, 3, 3, 64, 64});
    const auto proj = testing::rig_proj(2, 3, 64).to(torch::kFloat);
    const auto valid = torch::ones({2, 3}, torch::kBool);
    torch::NoGradGuard no_grad;
    const ModelOutput before = model->forward(images, proj, valid);
    model->fold_batchnorm();
    model->fold_batchnorm();  // a second call changes nothing
    const ModelOutput after = model->forward(images, proj, valid);
    const double scale = before.heatmaps.abs().max().item<double>();
    EXPECT_GT(scale, 1e-3) << "heatmaps that are all zero would prove nothing";
    EXPECT_LT((after.heatmaps - before.heatmaps).abs().max().item<double>(), 1e-4 * scale);
    EXPECT_LT((after.joints_2d - before.joints_2d).abs().max().item<double>(), 1e-3);
    EXPECT_LT((after.joints_3d - before.joints_3d).abs().max().item<double>(), 1e-2);
    // The folded convolutions replace the originals under their own names, with a bias.
    EXPECT_TRUE(model->encoder->conv1->bias.defined());
    EXPECT_TRUE(model->decoder->deconv2->bias.defined());
    EXPECT_NE(mvpose::testing::error_of([&] { model->train(); }).find("for inference only"),
              std::string::npos);
  }
}

TEST(BatchNormFold, TheFoldedWeightsAreTheAffineMapsProduct) {
  // One output channel by hand: W = 2, b = 1; BatchNorm mean 3, var 4 - eps, gamma 5, beta 6:
  // s = 5 / 2, W' = 5, b' = (1 - 3) 5 / 2 + 6 = 1.
  torch::nn::BatchNorm2d bn(1);
  torch::NoGradGuard no_grad;
  bn->running_mean.fill_(3.0);
  bn->running_var.fill_(4.0 - bn->options.eps());
  bn->weight.fill_(5.0);
  bn->bias.fill_(6.0);
  const auto folded = fold_batchnorm(torch::full({1, 1, 1, 1}, 2.0), torch::full({1}, 1.0), *bn, 0);
  EXPECT_NEAR(folded.weight.item<double>(), 5.0, 1e-6);
  EXPECT_NEAR(folded.bias.item<double>(), 1.0, 1e-6);
}

}  // namespace
}  // namespace mvpose::models
