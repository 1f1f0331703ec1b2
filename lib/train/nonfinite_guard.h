#pragma once

// A guard against non-finite training steps. A NaN or Inf loss or gradient would poison the
// weights (and the optimiser's momentum) for good, so the step is skipped instead; a run that
// keeps producing them is broken (learning rate too high, bad labels, a degenerate camera in the
// DLT) and must stop with a message saying so rather than spin.

#include <torch/torch.h>

#include <cstdint>
#include <string>

namespace mvpose::train {

struct NonFiniteGuardOptions {
  /// Stop after this many non-finite steps in a row (at least 1).
  int64_t max_consecutive = 5;
};

enum class StepVerdict {
  /// Loss and gradients are finite: clip and take the optimiser step.
  kProceed,
  /// Something is non-finite: zero the gradients and skip this step.
  kSkip,
  /// Too many non-finite steps in a row: stop the run with message().
  kStop,
};

class NonFiniteGuard {
 public:
  explicit NonFiniteGuard(NonFiniteGuardOptions options = {});

  // loss: the scalar that was back-propagated
  // parameters: the trained parameters, checked after backward() (undefined gradients are skipped)
  // step: the optimiser step, for the message
  StepVerdict check(const torch::Tensor& loss,
                    const torch::OrderedDict<std::string, torch::Tensor>& parameters, int64_t step);

  /// Non-finite steps in a row up to the last check.
  int64_t consecutive() const { return consecutive_; }
  /// Non-finite steps since the guard was made.
  int64_t total_skipped() const { return total_skipped_; }
  /// What the last non-kProceed verdict was about (the step, loss and first bad gradient).
  const std::string& message() const { return message_; }

 private:
  NonFiniteGuardOptions options_;
  int64_t consecutive_ = 0;
  int64_t total_skipped_ = 0;
  std::string message_;
};

}  // namespace mvpose::train
