#pragma once

// Pretrained weights for the network, from the files the field starts from
// (model.backbone.weights):
//   torchvision  an ImageNet ResNet as scripts/export_torchvision_weights.py writes it: conv1,
//                bn1, layer1..4 go to the encoder; the classifier (fc.*) is left out.
//   pose_resnet  a 2D pose network of the "simple baselines" family (Xiao et al. 2018) as its
//                Python reproductions save it, e.g. the algebraic-triangulation peer's
//                pose_resnet_*.pth, converted by scripts/export_pose_resnet_weights.py: the same
//                ResNet names under optional `module.` (DataParallel) and `backbone.` prefixes,
//                deconv_layers.{0,1,3,4,6,7} (three transposed convs, each with a BatchNorm;
//                2, 5, 8 are ReLUs) and final_layer (a 1x1 conv to the joints' heatmaps). With
//                model.decoder.pretrained these go to the decoder, otherwise they are left out.
// The layout is told from the names. Every tensor of the file is accounted for in the report:
// used (with the model name it went to), left out (with why), and every tensor of the model the
// file did not set is listed as missing (it keeps its initialisation).

#include <torch/nn/module.h>

#include <string>
#include <utility>
#include <vector>

namespace mvpose::models {

/// Where each tensor of a pretrained weights file went.
struct PretrainedReport {
  /// The file.
  std::string path;
  /// "torchvision" or "pose_resnet".
  std::string layout;
  /// File name -> model name, in file order (the names differ by a prefix at least).
  std::vector<std::pair<std::string, std::string>> used;
  /// File name -> why it was not used.
  std::vector<std::pair<std::string, std::string>> left_out;
  /// Model tensors the file did not set.
  std::vector<std::string> missing;

  /// The used tensors whose name changed beyond the `encoder.` prefix and the file's `module.` /
  /// `backbone.` wrappers (deconv_layers.N -> decoder.*).
  size_t renamed() const;
  /// One line: layout, counts, and which parts of the model were set.
  std::string summary() const;
  /// Every tensor, one per line, grouped as used, left out, missing.
  std::string listing() const;
};

/// Sets the encoder (and, with `decoder`, the decoder) of `model` from the weights file at
/// `path`. The model's modules must be named encoder.* and decoder.* as in MultiViewPose. Throws
/// mvpose::Error naming the file and the tensor when an encoder tensor is absent or of another
/// shape (a file of another depth), when `decoder` is asked of a file without a decoder, or when
/// a decoder tensor other than the final layer does not fit (model.decoder.channels or kernel).
/// A final layer for another number of joints is left out, as the peers do.
PretrainedReport load_pretrained(torch::nn::Module& model, const std::string& path, bool decoder);

}  // namespace mvpose::models
