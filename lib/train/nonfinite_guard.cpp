#include "train/nonfinite_guard.h"

#include <spdlog/spdlog.h>

#include "core/error.h"

namespace mvpose::train {

NonFiniteGuard::NonFiniteGuard(NonFiniteGuardOptions options) : options_(options) {
  if (options_.max_consecutive < 1)
    throw Error("non-finite guard: max_consecutive must be >= 1, got " +
                std::to_string(options_.max_consecutive));
}

StepVerdict NonFiniteGuard::check(const torch::Tensor& loss,
                                  const torch::OrderedDict<std::string, torch::Tensor>& parameters,
                                  int64_t step) {
  // One flag for everything, so the common (finite) case costs a single device sync.
  auto finite =
      loss.defined() ? torch::isfinite(loss.detach()).all() : torch::zeros({}, torch::kBool);
  for (const auto& item : parameters) {
    const auto& grad = item.value().grad();
    if (grad.defined())
      finite = finite.logical_and(torch::isfinite(grad).all().to(finite.device()));
  }
  if (finite.item<bool>()) {
    consecutive_ = 0;
    return StepVerdict::kProceed;
  }
  ++consecutive_;
  ++total_skipped_;
  std::string what;
  if (!loss.defined()) {
    what = "the loss is undefined";
  } else if (!torch::isfinite(loss.detach()).all().item<bool>()) {
    what = "the loss is " +
           c10::str(loss.detach().to(torch::kCPU).to(torch::kDouble).sum().item<double>());
  } else {
    for (const auto& item : parameters) {
      const auto& grad = item.value().grad();
      if (grad.defined() && !torch::isfinite(grad).all().item<bool>()) {
        what = "the gradient of '" + item.key() + "' is not finite";
        break;
      }
    }
  }
  message_ = "step " + std::to_string(step) + ": " + what + " (" + std::to_string(consecutive_) +
             " non-finite step(s) in a row, " + std::to_string(total_skipped_) + " in all)";
  if (consecutive_ >= options_.max_consecutive) {
    message_ += "; stopping after " + std::to_string(options_.max_consecutive) +
                " in a row: lower the learning rate, enable gradient clipping "
                "(optim.clip_grad_norm), or check the labels and cameras of the batches";
    return StepVerdict::kStop;
  }
  spdlog::warn("{}; skipping this step", message_);
  return StepVerdict::kSkip;
}

}  // namespace mvpose::train
