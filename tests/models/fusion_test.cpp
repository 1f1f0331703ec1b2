#include "models/fusion.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <functional>
#include <limits>

#include "../test_support.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "test_cameras.h"

namespace mvpose::models {
namespace {

using mvpose::testing::error_of;
using testing::rig_proj;

FusionOptions tiny(FusionKind kind, ViewCombine combine = ViewCombine::kConcat,
                   FtlTransform transform = FtlTransform::kRotation) {
  FusionOptions options;
  options.kind = kind;
  options.feature_channels = 16;
  options.channels = 12;
  options.views = 3;
  options.combine = combine;
  options.ftl.transform = transform;
  return options;
}

struct Inputs {
  torch::Tensor features = torch::randn({2, 3, 16, 2, 2});
  torch::Tensor proj = rig_proj(2, 3, 64).to(torch::kFloat32);
  torch::Tensor valid = torch::ones({2, 3}, torch::kBool);
};

TEST(Fusion, EachVariantKeepsTheFeatureShapeAndCanonicalHasOneCode) {
  torch::manual_seed(0);
  Inputs in;
  for (auto kind : {FusionKind::kBaseline, FusionKind::kFusion, FusionKind::kCanonical}) {
    Fusion fusion(tiny(kind));
    const auto out = fusion->forward(in.features, in.proj, in.valid);
    EXPECT_EQ(out.features.sizes(), in.features.sizes());
    EXPECT_EQ(out.p3d.defined(), kind == FusionKind::kCanonical);
  }
  Fusion baseline(tiny(FusionKind::kBaseline));
  EXPECT_TRUE(baseline->parameters().empty());
  EXPECT_TRUE(
      torch::equal(baseline->forward(in.features, in.proj, in.valid).features, in.features));
  // Code width: C for the rotation FTL, 4C/3 for the pseudo-inverse one.
  Fusion rotation(tiny(FusionKind::kCanonical));
  EXPECT_EQ(rotation->forward(in.features, in.proj, in.valid).p3d.sizes(),
            torch::IntArrayRef({2, 12, 2, 2}));
  Fusion pinv(tiny(FusionKind::kCanonical, ViewCombine::kConcat, FtlTransform::kPseudoInverse));
  EXPECT_EQ(pinv->forward(in.features, in.proj, in.valid).p3d.sizes(),
            torch::IntArrayRef({2, 16, 2, 2}));
}

TEST(Fusion, ModulesTiedToTheirViewCountRejectAnother) {
  const auto features = torch::randn({1, 4, 16, 2, 2});
  const auto proj = rig_proj(1, 4, 64).to(torch::kFloat32);
  const auto valid = torch::ones({1, 4}, torch::kBool);
  Fusion fusion(tiny(FusionKind::kFusion));
  EXPECT_NE(error_of([&] { fusion->forward(features, proj, valid); }).find("model.views=3"),
            std::string::npos);
  Fusion concat(tiny(FusionKind::kCanonical));
  EXPECT_NE(error_of([&] {
              concat->forward(features, proj, valid);
            }).find("model.ftl.combine=concat fixes the number of views"),
            std::string::npos);
  Fusion mean(tiny(FusionKind::kCanonical, ViewCombine::kMean));
  EXPECT_EQ(mean->forward(features, proj, valid).features.sizes(), features.sizes());
}

TEST(Fusion, MeanCodeIsSymmetricInTheViewsAndIgnoresInvalidOnes) {
  torch::manual_seed(1);
  Inputs in;
  Fusion mean(tiny(FusionKind::kCanonical, ViewCombine::kMean, FtlTransform::kPseudoInverse));
  const auto p3d = mean->forward(in.features, in.proj, in.valid).p3d;
  const auto order = torch::tensor({2, 0, 1});
  const auto permuted =
      mean->forward(in.features.index_select(1, order), in.proj.index_select(1, order), in.valid)
          .p3d;
  EXPECT_LT((p3d - permuted).abs().max().item<double>(), 1e-5);

  // View 1 missing: its features and camera (NaN) must not reach the code.
  auto valid = in.valid.clone();
  valid[0][1] = false;
  auto features = in.features.clone();
  auto proj = in.proj.clone();
  const auto reference = mean->forward(features, proj, valid).p3d;
  features[0][1].normal_();
  proj[0][1].fill_(std::numeric_limits<float>::quiet_NaN());
  const auto changed = mean->forward(features, proj, valid);
  EXPECT_TRUE(torch::isfinite(changed.p3d).all().item<bool>());
  EXPECT_TRUE(torch::equal(changed.p3d, reference));
}

TEST(Fusion, TheCodeDecodesThroughAnyCameraAndOnlyCanonicalHasOne) {
  Inputs in;
  Fusion canonical(tiny(FusionKind::kCanonical));
  const auto out = canonical->forward(in.features, in.proj, in.valid);
  // The same cameras give back the forward's features; five unseen cameras work as well.
  EXPECT_LT((canonical->lift(out.p3d, in.proj) - out.features).abs().max().item<double>(), 1e-5);
  const auto unseen = rig_proj(2, 5, 64, 0.9).to(torch::kFloat32);
  EXPECT_EQ(canonical->lift(out.p3d, unseen).sizes(), torch::IntArrayRef({2, 5, 16, 2, 2}));
  Fusion fusion(tiny(FusionKind::kFusion));
  EXPECT_NE(error_of([&] { fusion->lift(out.p3d, in.proj); }).find("model.fusion=canonical"),
            std::string::npos);
}

TEST(Fusion, ChannelsThatDoNotSplitIntoPointsAreAnError) {
  auto options = tiny(FusionKind::kCanonical);
  options.channels = 10;
  EXPECT_NE(error_of([&] { Fusion{options}; }).find("divisible by 3"), std::string::npos);
  EXPECT_THROW(core::parse_enum<models::FusionKind>("late", "fusion_kind"), Error);
}

}  // namespace
}  // namespace mvpose::models
