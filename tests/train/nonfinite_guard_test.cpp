#include "train/nonfinite_guard.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <limits>

#include "core/error.h"

namespace mvpose::train {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

struct Parameters {
  torch::nn::Linear layer{2, 2};
  void set_grads(float value) {
    for (auto& p : layer->parameters()) p.mutable_grad() = torch::full_like(p, value);
  }
};

TEST(NonFiniteGuard, FiniteStepsProceed) {
  Parameters p;
  p.set_grads(1.0f);
  NonFiniteGuard guard;
  EXPECT_EQ(guard.check(torch::tensor(0.5f), p.layer->named_parameters(), 1),
            StepVerdict::kProceed);
  EXPECT_EQ(guard.consecutive(), 0);
}

TEST(NonFiniteGuard, NonFiniteLossOrGradientIsSkippedAndNamed) {
  Parameters p;
  p.set_grads(1.0f);
  NonFiniteGuard guard;
  EXPECT_EQ(guard.check(torch::tensor(kNaN), p.layer->named_parameters(), 7), StepVerdict::kSkip);
  EXPECT_NE(guard.message().find("step 7: the loss is nan"), std::string::npos) << guard.message();
  p.layer->bias.mutable_grad()[1] = kInf;
  EXPECT_EQ(guard.check(torch::tensor(0.5f), p.layer->named_parameters(), 8), StepVerdict::kSkip);
  EXPECT_NE(guard.message().find("gradient of 'bias'"), std::string::npos) << guard.message();
  EXPECT_EQ(guard.consecutive(), 2);
}

TEST(NonFiniteGuard, StopsAfterTooManyInARowAndAFiniteStepResetsTheCount) {
  Parameters p;
  p.set_grads(1.0f);
  NonFiniteGuard guard({3});
  const auto params = p.layer->named_parameters();
  EXPECT_EQ(guard.check(torch::tensor(kNaN), params, 1), StepVerdict::kSkip);
  EXPECT_EQ(guard.check(torch::tensor(kNaN), params, 2), StepVerdict::kSkip);
  EXPECT_EQ(guard.check(torch::tensor(1.0f), params, 3), StepVerdict::kProceed);
  EXPECT_EQ(guard.check(torch::tensor(kInf), params, 4), StepVerdict::kSkip);
  EXPECT_EQ(guard.check(torch::tensor(kNaN), params, 5), StepVerdict::kSkip);
  EXPECT_EQ(guard.check(torch::tensor(kNaN), params, 6), StepVerdict::kStop);
  EXPECT_NE(guard.message().find("3 in a row"), std::string::npos) << guard.message();
  EXPECT_EQ(guard.total_skipped(), 5);
  EXPECT_THROW(NonFiniteGuard({0}), Error);
}

}  // namespace
}  // namespace mvpose::train
