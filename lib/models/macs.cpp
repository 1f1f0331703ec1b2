#include "models/macs.h"

namespace mvpose::models {
namespace {

int64_t ceil_div(int64_t a, int64_t b) { return (a + b - 1) / b; }

}  // namespace

int64_t conv2d_macs(const torch::nn::Conv2d& conv, int64_t h, int64_t w, int64_t* out_h,
                    int64_t* out_w) {
  const auto stride = conv->options.stride();
  *out_h = ceil_div(h, stride->at(0));
  *out_w = ceil_div(w, stride->at(1));
  // weight: [out, in / groups, kh, kw]: every weight is used once per output position.
  return *out_h * *out_w * conv->weight.numel();
}

int64_t conv_transpose2d_macs(const torch::nn::ConvTranspose2d& conv, int64_t h, int64_t w,
                              int64_t* out_h, int64_t* out_w) {
  const auto stride = conv->options.stride();
  *out_h = h * stride->at(0);
  *out_w = w * stride->at(1);
  // weight: [in, out / groups, kh, kw]: every input position scatters through the whole kernel.
  return h * w * conv->weight.numel();
}

}  // namespace mvpose::models
