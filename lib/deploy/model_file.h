#pragma once

// Deployable model files. `mvpose export` turns a training checkpoint into one file that holds
// everything needed to predict: the weights, the resolved config (model, input size, crop scale,
// normalisation), the joint names and the format version. The file is what Python's torch.save
// writes for a dict of tensors (torch::pickle_save of a c10::Dict, zip format), so
//   sd = torch.load("model.pt")
// gives the weights by name: "encoder.<torchvision ResNet name>" for the backbone, "fusion.*",
// "decoder.*" for the rest, "mvpose.meta", a uint8 tensor holding the metadata as YAML text, and
// "mvpose.checksum", the CRC-32 of every other entry (export_checksum), verified on load: one
// flipped bit in a weight is an error, not a different number.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/config.h"
#include "data/pipeline.h"
#include "models/multiview_pose.h"

namespace mvpose::deploy {

/// The key of the metadata entry in an export.
inline constexpr const char* kMetaKey = "mvpose.meta";
/// The key of the checksum entry: an int64 tensor of one element.
inline constexpr const char* kChecksumKey = "mvpose.checksum";

/// The CRC-32 of an export's entries other than the checksum: for each key in byte order, the
/// key's bytes, one zero byte, then the tensor's contiguous bytes. In Python:
///   crc = 0
///   for k in sorted(sd): crc = zlib.crc32(k.encode() + b"\0" +
///   sd[k].contiguous().numpy().tobytes(), crc)
uint32_t export_checksum(const std::map<std::string, torch::Tensor>& entries);

/// A model ready to run, from a checkpoint or an export.
struct LoadedModel {
  /// In eval mode, on the CPU.
  models::MultiViewPose model{nullptr};
  /// The run's resolved config (schema: train::run_schema()).
  core::Config config = core::Config::resolve(core::Schema());
  /// Joint names in output order.
  std::vector<std::string> joints;
  /// Crop size, crop scale and normalisation the model was trained with (augment off).
  data::PipelineOptions pipeline;
  /// Cameras the model was trained on (data.cameras; empty: the dataset's default set).
  std::vector<std::string> training_cameras;
  /// Number of views its fusion module is built for (model.views).
  int64_t training_views = 0;
  /// The file it came from.
  std::string path;
};

/// Writes the export of the checkpoint at `checkpoint_path` to `out_path` (atomically).
void export_model(const std::string& checkpoint_path, const std::string& out_path);

/// Loads an export or a training checkpoint (told apart by their first bytes). Throws
/// mvpose::Error naming the file when it is neither, is truncated or corrupt, or its weights do
/// not fit its config.
LoadedModel load_model(const std::string& path);

/// The model of a run_schema() config with every parameter and buffer set from `weights` (names
/// as in a state dict); `origin` names the source in errors. A backbone weights file named by
/// the config is not read: `weights` replaces it.
models::MultiViewPose model_with_weights(const core::Config& config,
                                         const std::map<std::string, torch::Tensor>& weights,
                                         const std::string& origin);

}  // namespace mvpose::deploy
