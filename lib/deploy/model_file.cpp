#include "deploy/model_file.h"

#include <spdlog/spdlog.h>
#include <torch/serialize.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>

#include "core/crc32.h"
#include "core/error.h"
#include "core/io.h"
#include "core/options.h"
#include "core/tensor_file.h"
#include "data/joints.h"
#include "models/state_dict.h"
#include "train/checkpoint.h"
#include "train/trainer.h"

namespace mvpose::deploy {
namespace {

constexpr int kFormatVersion = 1;

std::string first_bytes(const std::string& path, size_t n) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("model file not found or unreadable: " + path);
  std::string bytes(n, '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(n));
  bytes.resize(static_cast<size_t>(in.gcount()));
  return bytes;
}

const data::JointSet& joints_of_format(const std::string& format) {
  return core::parse_enum<data::DatasetFormat>(format, "data.format") ==
                 data::DatasetFormat::kTotalCapture
             ? data::totalcapture16()
             : data::h36m17();
}

LoadedModel describe(models::MultiViewPose model, core::Config config, const std::string& path) {
  LoadedModel loaded;
  loaded.model = std::move(model);
  loaded.model->eval();
  loaded.joints = joints_of_format(config.get_string("data.format")).joints;
  loaded.pipeline = core::read_options<data::PipelineOptions>(config, "data");
  loaded.training_cameras = config.get_string_list("data.cameras");
  loaded.training_views = loaded.model->options().fusion.views;
  loaded.config = std::move(config);
  loaded.path = path;
  return loaded;
}

std::string meta_yaml(const LoadedModel& model, int64_t step) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "format_version" << YAML::Value << kFormatVersion;
  out << YAML::Key << "mvpose_version" << YAML::Value << MVPOSE_VERSION;
  out << YAML::Key << "step" << YAML::Value << step;
  out << YAML::Key << "joints" << YAML::Value << YAML::Flow << model.joints;
  out << YAML::Key << "input_size" << YAML::Value << model.pipeline.input_size;
  out << YAML::Key << "crop_scale" << YAML::Value << model.pipeline.crop_scale;
  out << YAML::Key << "mean" << YAML::Value << YAML::Flow
      << std::vector<double>(model.pipeline.mean.begin(), model.pipeline.mean.end());
  out << YAML::Key << "std" << YAML::Value << YAML::Flow
      << std::vector<double>(model.pipeline.std.begin(), model.pipeline.std.end());
  out << YAML::Key << "world_unit" << YAML::Value << "mm";
  out << YAML::Key << "config" << YAML::Value << YAML::Literal << model.config.to_yaml(false);
  out << YAML::EndMap;
  return out.c_str();
}

// Verifies the export's checksum and removes it from `entries`. An export written before exports
// had one loads with a warning.
void verify_checksum(std::map<std::string, torch::Tensor>* entries, const std::string& path) {
  const auto stored = entries->find(kChecksumKey);
  if (stored == entries->end()) {
    spdlog::warn(
        "{} has no '{}' entry (exported before exports carried one): its weights cannot "
        "be verified; export it again to add one",
        path, kChecksumKey);
    return;
  }
  if (stored->second.numel() != 1 || stored->second.scalar_type() != torch::kInt64)
    throw Error(path + ": corrupt export ('" + std::string(kChecksumKey) +
                "' is not one int64 value)");
  const int64_t expected = stored->second.item<int64_t>();
  entries->erase(stored);
  const uint32_t computed = export_checksum(*entries);
  if (static_cast<int64_t>(computed) != expected)
    throw Error(
        fmt::format("{}: corrupt export: its weights do not match its checksum (stored "
                    "{:08x}, computed {:08x}); export it again from its checkpoint",
                    path, expected, computed));
}

LoadedModel load_export(const std::string& path) {
  std::map<std::string, torch::Tensor> entries = core::read_tensor_dict(
      path,
      "a model file is an export (mvpose export) or a training checkpoint (its first bytes are "
      "MVPOSECK)");
  verify_checksum(&entries, path);
  const auto meta = entries.find(kMetaKey);
  if (meta == entries.end())
    throw Error(path + ": not an mvpose export (no '" + std::string(kMetaKey) +
                "' entry; write one with mvpose export)");
  const torch::Tensor bytes = meta->second.contiguous().to(torch::kUInt8);
  const std::string text(reinterpret_cast<const char*>(bytes.data_ptr<uint8_t>()),
                         static_cast<size_t>(bytes.numel()));
  entries.erase(meta);
  YAML::Node node;
  try {
    node = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(path + ": corrupt metadata (" + e.msg + ")");
  }
  if (!node.IsMap() || !node["format_version"] || !node["config"])
    throw Error(path + ": corrupt metadata (format_version or config missing)");
  const int version = node["format_version"].as<int>();
  if (version != kFormatVersion)
    throw Error(path + ": export format " + std::to_string(version) + ", this mvpose reads " +
                std::to_string(kFormatVersion) + " (re-export it with this version)");
  core::Config config = core::Config::from_yaml_text(
      train::run_schema(), node["config"].as<std::string>(), path + " (saved config)");
  models::MultiViewPose model = model_with_weights(config, entries, path);
  LoadedModel loaded = describe(std::move(model), std::move(config), path);
  const auto joints = node["joints"].as<std::vector<std::string>>();
  if (joints.size() != static_cast<size_t>(loaded.model->options().joints))
    throw Error(path + ": " + std::to_string(joints.size()) + " joint names for a model of " +
                std::to_string(loaded.model->options().joints) + " joints");
  loaded.joints = joints;
  return loaded;
}

}  // namespace

uint32_t export_checksum(const std::map<std::string, torch::Tensor>& entries) {
  uint32_t crc = 0;
  for (const auto& [name, tensor] : entries) {  // std::map: keys in byte order
    if (name == kChecksumKey) continue;
    const torch::Tensor data = tensor.detach().cpu().contiguous();
    crc = core::crc32(name.c_str(), name.size() + 1, crc);  // the name and its terminating NUL
    crc = core::crc32(data.data_ptr(), data.numel() * data.element_size(), crc);
  }
  return crc;
}

models::MultiViewPose model_with_weights(const core::Config& config,
                                         const std::map<std::string, torch::Tensor>& weights,
                                         const std::string& origin) {
  models::ModelOptions options = train::model_options(config);
  options.backbone.weights.clear();
  options.pretrained_decoder = false;
  models::MultiViewPose model(options);
  models::load_state_dict(*model, weights, origin);
  model->eval();
  return model;
}

namespace {

LoadedModel from_checkpoint(const train::Checkpoint& checkpoint, const std::string& path) {
  core::Config config = core::Config::from_yaml_text(train::run_schema(), checkpoint.config_yaml,
                                                     path + " (saved config)");
  models::MultiViewPose model = model_with_weights(config, checkpoint.model, path);
  return describe(std::move(model), std::move(config), path);
}

}  // namespace

LoadedModel load_model(const std::string& path) {
  if (first_bytes(path, 8) == "MVPOSECK") {
    return from_checkpoint(train::load_checkpoint(path), path);
  }
  return load_export(path);
}

void export_model(const std::string& checkpoint_path, const std::string& out_path) {
  std::error_code ignored;
  if (std::filesystem::exists(out_path) &&
      std::filesystem::equivalent(checkpoint_path, out_path, ignored))
    throw Error("export: --out " + out_path + " is the checkpoint itself (" + checkpoint_path +
                "); choose another output file");
  if (first_bytes(checkpoint_path, 8) != "MVPOSECK")
    throw Error(checkpoint_path +
                ": not a training checkpoint (checkpoints/step_*.ckpt or "
                "best.ckpt of a run folder)");
  const train::Checkpoint checkpoint = train::load_checkpoint(checkpoint_path);
  const LoadedModel model = from_checkpoint(checkpoint, checkpoint_path);
  std::map<std::string, torch::Tensor> entries;
  for (const auto& item : model.model->named_parameters())
    entries[item.key()] = item.value().detach().cpu().contiguous();
  for (const auto& item : model.model->named_buffers())
    entries[item.key()] = item.value().detach().cpu().contiguous();
  const std::string meta = meta_yaml(model, checkpoint.step);
  entries[kMetaKey] = torch::from_blob(const_cast<char*>(meta.data()),
                                       {static_cast<int64_t>(meta.size())}, torch::kUInt8)
                          .clone();
  const int64_t checksum = export_checksum(entries);
  c10::Dict<std::string, torch::Tensor> dict;
  for (const auto& [name, tensor] : entries) dict.insert(name, tensor);
  dict.insert(kChecksumKey, torch::tensor({checksum}, torch::kInt64));
  const std::vector<char> bytes = torch::pickle_save(c10::IValue(dict));
  core::write_file_atomic(out_path, [&](std::ostream& out) {
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  });
}

}  // namespace mvpose::deploy
