#pragma once

// Multiply-accumulate counts of convolutions, from the module's weight shape and the input size,
// for `mvpose bench model`. One MAC per weight per output position (bias and BatchNorm ignored);
// FLOPs are 2 x MACs.

#include <torch/nn/modules/conv.h>

#include <cstdint>

namespace mvpose::models {

/// For the "same"-padded convolutions mvpose builds (odd kernel k, padding (k - 1) / 2), whose
/// output is ceil(h / stride) x ceil(w / stride). Sets *out_h, *out_w.
int64_t conv2d_macs(const torch::nn::Conv2d& conv, int64_t h, int64_t w, int64_t* out_h,
                    int64_t* out_w);

/// For the size-doubling transposed convolutions of the decoder (output h * stride x w * stride).
/// A transposed convolution multiplies each input position by its whole kernel.
int64_t conv_transpose2d_macs(const torch::nn::ConvTranspose2d& conv, int64_t h, int64_t w,
                              int64_t* out_h, int64_t* out_w);

}  // namespace mvpose::models
