#include "models/multiview_pose.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>

#include "../test_support.h"
#include "core/error.h"
#include "core/options.h"
#include "test_cameras.h"

namespace mvpose::models {
namespace {

using mvpose::testing::error_of;
using testing::rig_proj;

constexpr int64_t kSize = 64, kJoints = 5;

ModelOptions tiny(FusionKind kind, int64_t views = 3) {
  ModelOptions options;
  options.backbone.depth = 18;
  options.fusion.kind = kind;
  options.fusion.channels = 12;
  options.fusion.views = views;
  options.decoder.channels = 16;
  options.joints = kJoints;
  options.input_size = kSize;
  return options;
}

struct Batch {
  explicit Batch(int64_t b = 2, int64_t v = 3, double offset = 0.0)
      : images(torch::randn({b, v, 3, kSize, kSize})),
        proj(rig_proj(b, v, kSize, offset).to(torch::kFloat32)),
        valid(torch::ones({b, v}, torch::kBool)) {}
  torch::Tensor images, proj, valid;
};

const FusionKind kKinds[] = {FusionKind::kBaseline, FusionKind::kFusion, FusionKind::kCanonical};

TEST(MultiViewPose, OutputShapesForEachVariant) {
  torch::manual_seed(0);
  Batch batch;
  for (auto kind : kKinds) {
    MultiViewPose model(tiny(kind));
    model->eval();
    torch::NoGradGuard no_grad;
    const auto out = model->forward(batch.images, batch.proj, batch.valid);
    EXPECT_EQ(out.heatmaps.sizes(), torch::IntArrayRef({2, 3, kJoints, 16, 16}));
    EXPECT_EQ(out.joints_2d.sizes(), torch::IntArrayRef({2, 3, kJoints, 2}));
    EXPECT_EQ(out.joints_3d.sizes(), torch::IntArrayRef({2, kJoints, 3}));
    EXPECT_TRUE(torch::isfinite(out.joints_3d).all().item<bool>());
    EXPECT_EQ(out.p3d.defined(), kind == FusionKind::kCanonical);
    if (kind == FusionKind::kCanonical) {
      EXPECT_EQ(out.p3d.sizes(), torch::IntArrayRef({2, 12, 2, 2}));
    }
  }
}

TEST(MultiViewPose, BottleneckEncoderFeedsTheFusionAndDecoder) {
  auto options = tiny(FusionKind::kCanonical, 2);
  options.backbone.depth = 50;
  MultiViewPose model(options);
  model->eval();
  torch::NoGradGuard no_grad;
  Batch batch(1, 2);
  EXPECT_EQ(model->encoder->out_channels(), 2048);
  EXPECT_EQ(model->forward(batch.images, batch.proj, batch.valid).joints_2d.sizes(),
            torch::IntArrayRef({1, 2, kJoints, 2}));
}

TEST(MultiViewPose, TrainModeUpdatesBatchNormEvalIsDeterministic) {
  MultiViewPose model(tiny(FusionKind::kCanonical));
  Batch batch;
  const auto before = model->decoder->bn1->running_mean.clone();
  model->train();
  model->forward(batch.images, batch.proj, batch.valid);
  EXPECT_GT((model->decoder->bn1->running_mean - before).abs().max().item<double>(), 0.0);
  model->eval();
  const auto frozen = model->decoder->bn1->running_mean.clone();
  torch::NoGradGuard no_grad;
  const auto a = model->forward(batch.images, batch.proj, batch.valid);
  const auto b = model->forward(batch.images, batch.proj, batch.valid);
  EXPECT_TRUE(torch::equal(model->decoder->bn1->running_mean, frozen));
  EXPECT_TRUE(torch::equal(a.joints_2d, b.joints_2d));
  EXPECT_TRUE(torch::equal(a.joints_3d, b.joints_3d));
}

TEST(MultiViewPose, A3dLossReachesTheFirstEncoderConvInEveryVariant) {
  torch::manual_seed(2);
  Batch batch;
  for (auto kind : kKinds) {
    auto options = tiny(kind);
    options.heatmap_confidence = kind == FusionKind::kCanonical;  // through that path too
    MultiViewPose model(options);
    model->train();
    const auto out = model->forward(batch.images, batch.proj, batch.valid);
    const auto target = torch::zeros_like(out.joints_3d);
    (out.joints_3d - target).norm(2, -1).mean().backward();
    const auto grad = model->encoder->conv1->weight.grad();
    ASSERT_TRUE(grad.defined());
    EXPECT_TRUE(torch::isfinite(grad).all().item<bool>());
    EXPECT_GT(grad.abs().sum().item<double>(), 0.0);
    if (kind != FusionKind::kBaseline) {
      EXPECT_GT(model->fusion->fuse1->weight.grad().abs().sum().item<double>(), 0.0);
    }
  }
}

TEST(MultiViewPose, SavedAndLoadedModelGivesIdenticalOutputs) {
  const auto path =
      (std::filesystem::temp_directory_path() / "mvpose_multiview_pose_test.pt").string();
  Batch batch;
  MultiViewPose model(tiny(FusionKind::kCanonical));
  model->train();
  model->forward(batch.images, batch.proj, batch.valid);  // non-trivial running statistics
  model->eval();
  torch::save(model, path);
  torch::manual_seed(99);
  MultiViewPose loaded(tiny(FusionKind::kCanonical));
  torch::load(loaded, path);
  loaded->eval();
  torch::NoGradGuard no_grad;
  const auto a = model->forward(batch.images, batch.proj, batch.valid);
  const auto b = loaded->forward(batch.images, batch.proj, batch.valid);
  EXPECT_TRUE(torch::equal(a.heatmaps, b.heatmaps));
  EXPECT_TRUE(torch::equal(a.joints_3d, b.joints_3d));
  std::filesystem::remove(path);
}

TEST(MultiViewPose, TheCodeDecodesIntoSeenAndUnseenCameras) {
  auto options = tiny(FusionKind::kCanonical);
  options.fusion.combine = ViewCombine::kMean;
  MultiViewPose model(options);
  model->eval();
  torch::NoGradGuard no_grad;
  Batch batch;
  const auto out = model->forward(batch.images, batch.proj, batch.valid);
  EXPECT_TRUE(torch::allclose(model->decode(out.p3d, batch.proj), out.joints_2d, 1e-5, 1e-4));
  const auto unseen = rig_proj(2, 5, kSize, 1.3).to(torch::kFloat32);
  const auto novel = model->decode(out.p3d, unseen);
  EXPECT_EQ(novel.sizes(), torch::IntArrayRef({2, 5, kJoints, 2}));
  EXPECT_TRUE(torch::isfinite(novel).all().item<bool>());
  // A mean-combined model also runs on another number of views.
  Batch four(2, 4);
  EXPECT_EQ(model->forward(four.images, four.proj, four.valid).joints_2d.size(1), 4);

  MultiViewPose baseline(tiny(FusionKind::kBaseline));
  EXPECT_NE(error_of([&] { baseline->decode(out.p3d, batch.proj); }).find("canonical"),
            std::string::npos);
}

TEST(MultiViewPose, MissingViewsAreLeftOutOfTheTriangulation) {
  MultiViewPose model(tiny(FusionKind::kBaseline));
  model->eval();
  torch::NoGradGuard no_grad;
  Batch batch;
  auto valid = batch.valid.clone();
  valid[0][2] = false;
  valid[1][1] = false;
  valid[1][2] = false;  // one view left: cannot be triangulated
  const auto out = model->forward(batch.images, batch.proj, valid);
  // Baseline decodes views independently, so the two remaining views of sample 0 triangulate as
  // they would without the third camera.
  const auto two = model->forward(batch.images.slice(1, 0, 2), batch.proj.slice(1, 0, 2),
                                  batch.valid.slice(1, 0, 2));
  EXPECT_TRUE(torch::allclose(out.joints_3d[0], two.joints_3d[0], 1e-4, 1e-2));
  EXPECT_TRUE(torch::isnan(out.joints_3d[1]).all().item<bool>());
}

TEST(MultiViewPose, RunsOnCudaLikeOnCpu) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device";
  torch::manual_seed(4);
  MultiViewPose model(tiny(FusionKind::kCanonical));
  model->eval();
  Batch batch;
  torch::NoGradGuard no_grad;
  const auto cpu = model->forward(batch.images, batch.proj, batch.valid);
  model->to(torch::kCUDA);
  const auto cuda = model->forward(batch.images.cuda(), batch.proj.cuda(), batch.valid.cuda());
  EXPECT_LT((cuda.joints_2d.cpu() - cpu.joints_2d).abs().max().item<double>(), 1e-2);
  EXPECT_LT((cuda.joints_3d.cpu() - cpu.joints_3d).abs().max().item<double>(), 1.0);
}

TEST(ModelOptions, ConfigRoundTripAndBadConfigsAreErrors) {
  core::Schema schema;
  core::declare_options<models::ModelOptions>(schema, "model");
  const auto config =
      core::Config::resolve(schema, "",
                            {"model.backbone.depth=18", "model.fusion=fusion", "model.channels=30",
                             "model.ftl.transform=pseudo_inverse", "model.ftl.combine=mean",
                             "model.joints=16", "model.soft_argmax.beta=50"});
  const auto options = core::read_options<models::ModelOptions>(config, "model");
  EXPECT_EQ(options.backbone.depth, 18);
  EXPECT_EQ(options.fusion.kind, FusionKind::kFusion);
  EXPECT_EQ(options.fusion.channels, 30);
  EXPECT_EQ(options.fusion.ftl.transform, FtlTransform::kPseudoInverse);
  EXPECT_EQ(options.fusion.combine, ViewCombine::kMean);
  EXPECT_EQ(core::Schema(schema).find("model.input_size"), nullptr)
      << "a run's crop side is data.input_size (train::model_options)";
  EXPECT_EQ(options.joints, 16);
  EXPECT_DOUBLE_EQ(options.soft_argmax.beta, 50.0);

  auto from = [&](const std::vector<std::string>& overrides) {
    return error_of([&] {
      core::read_options<models::ModelOptions>(core::Config::resolve(schema, "", overrides),
                                               "model");
    });
  };
  EXPECT_NE(from({"model.backbone.depth=42"}).find("unknown ResNet depth 42"), std::string::npos);
  ModelOptions odd_size;
  odd_size.input_size = 100;
  EXPECT_NE(
      error_of([&] { odd_size.check(); }).find("input_size: must be a positive multiple of 32"),
      std::string::npos);
  EXPECT_NE(from({"model.channels=100"}).find("divisible by 3"), std::string::npos);
  EXPECT_NE(from({"model.decoder.kernel=5"}).find("model.decoder.kernel"), std::string::npos);
  EXPECT_THROW(core::Config::resolve(schema, "", {"model.fusion=late"}), Error);

  MultiViewPose fusion(tiny(FusionKind::kFusion, 4));
  Batch batch;
  EXPECT_NE(error_of([&] {
              fusion->forward(batch.images, batch.proj, batch.valid);
            }).find("model.views=4"),
            std::string::npos);
  Batch odd(1, 3);
  EXPECT_NE(error_of([&] {
              fusion->forward(odd.images.slice(3, 0, 48), odd.proj, odd.valid);
            }).find("multiple of 32"),
            std::string::npos);
}

}  // namespace
}  // namespace mvpose::models
