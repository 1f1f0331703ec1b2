#include "models/pretrained.h"

#include <fmt/format.h>
#include <torch/torch.h>

#include <map>
#include <set>

#include "core/error.h"
#include "core/tensor_file.h"

namespace mvpose::models {
namespace {

bool starts_with(const std::string& text, const std::string& prefix) {
  return text.compare(0, prefix.size(), prefix) == 0;
}

// The names a file's network had before DataParallel (`module.`) or a wrapping model
// (`backbone.`, as the algebraic-triangulation peer's networks hold their 2D network) prefixed
// them.
std::string without_wrappers(std::string name) {
  for (bool stripped = true; stripped;) {
    stripped = false;
    for (const char* wrapper : {"module.", "backbone."}) {
      if (starts_with(name, wrapper)) {
        name = name.substr(std::string(wrapper).size());
        stripped = true;
      }
    }
  }
  return name;
}

bool is_encoder_tensor(const std::string& name) {
  for (const char* part : {"conv1.", "bn1.", "layer1.", "layer2.", "layer3.", "layer4."})
    if (starts_with(name, part)) return true;
  return false;
}

// A pose_resnet decoder name -> mvpose's, or "" when it is not one. deconv_layers is a Sequential
// of (ConvTranspose2d, BatchNorm2d, ReLU) x 3: indices 0, 3, 6 are the convolutions, 1, 4, 7 their
// BatchNorms.
std::string decoder_target(const std::string& name) {
  if (starts_with(name, "final_layer.")) return "decoder." + name;
  const std::string prefix = "deconv_layers.";
  if (!starts_with(name, prefix)) return "";
  const auto dot = name.find('.', prefix.size());
  if (dot == std::string::npos) return "";
  const std::string index = name.substr(prefix.size(), dot - prefix.size());
  const std::string rest = name.substr(dot);
  static const std::map<std::string, std::string> parts = {{"0", "deconv1"}, {"1", "bn1"},
                                                           {"3", "deconv2"}, {"4", "bn2"},
                                                           {"6", "deconv3"}, {"7", "bn3"}};
  const auto part = parts.find(index);
  return part == parts.end() ? "" : "decoder." + part->second + rest;
}

bool is_batch_counter(const std::string& name) {
  // Absent from files saved before PyTorch 0.4.1 (the original simple-baselines weights); only
  // BatchNorm's momentum-free mode reads it.
  return name.size() >= 19 && name.compare(name.size() - 19, 19, "num_batches_tracked") == 0;
}

std::string described(const torch::Tensor& t) {
  return c10::str(t.sizes()) + " " + c10::toString(t.scalar_type());
}

}  // namespace

size_t PretrainedReport::renamed() const {
  size_t count = 0;
  for (const auto& [source, target] : used)
    if (target != "encoder." + without_wrappers(source)) ++count;
  return count;
}

std::string PretrainedReport::summary() const {
  bool decoder = false;
  for (const auto& item : used) decoder = decoder || starts_with(item.second, "decoder.");
  return fmt::format(
      "{}: {} weights, {} tensors used ({} renamed), {} left out, {} model tensors not in the "
      "file (initialised as usual); set: encoder{}",
      path, layout, used.size(), renamed(), left_out.size(), missing.size(),
      decoder ? ", decoder" : "");
}

std::string PretrainedReport::listing() const {
  std::string text = summary() + "\n";
  for (const auto& [source, target] : used) text += "used      " + source + " -> " + target + "\n";
  for (const auto& [source, why] : left_out) text += "left out  " + source + ": " + why + "\n";
  for (const auto& name : missing) text += "missing   " + name + "\n";
  return text;
}

PretrainedReport load_pretrained(torch::nn::Module& model, const std::string& path, bool decoder) {
  const std::map<std::string, torch::Tensor> entries = core::read_tensor_dict(
      path,
      "write pretrained weights with scripts/export_torchvision_weights.py or "
      "scripts/export_pose_resnet_weights.py");
  PretrainedReport report;
  report.path = path;
  report.layout = "torchvision";
  for (const auto& item : entries) {
    const std::string name = without_wrappers(item.first);
    if (starts_with(name, "deconv_layers.") || starts_with(name, "final_layer."))
      report.layout = "pose_resnet";
  }
  if (decoder && report.layout != "pose_resnet")
    throw Error("model.decoder.pretrained: " + path +
                " holds no decoder (no deconv_layers.* or final_layer.*: a torchvision "
                "classifier file?); set it to false or give a pose_resnet file");

  std::map<std::string, torch::Tensor> targets;  // the model's parameters and buffers
  for (const auto& item : model.named_parameters()) targets[item.key()] = item.value();
  for (const auto& item : model.named_buffers())
    if (item.value().defined()) targets[item.key()] = item.value();

  std::vector<std::string> problems;
  std::vector<std::pair<torch::Tensor, torch::Tensor>> copies;  // (model tensor, file tensor)
  std::set<std::string> set_names;
  for (const auto& [source, value] : entries) {
    const std::string name = without_wrappers(source);
    std::string target;
    if (is_encoder_tensor(name)) {
      target = "encoder." + name;
    } else if (report.layout == "pose_resnet" && !decoder_target(name).empty()) {
      if (!decoder) {
        report.left_out.emplace_back(source, "decoder tensor; model.decoder.pretrained is false");
        continue;
      }
      target = decoder_target(name);
    } else {
      report.left_out.emplace_back(source, starts_with(name, "fc.")
                                               ? "the ImageNet classifier (the encoder ends at "
                                                 "layer4)"
                                               : "not part of mvpose's network");
      continue;
    }
    const auto it = targets.find(target);
    if (it == targets.end()) {
      problems.push_back("'" + source + "' has no place in the model (no '" + target + "')");
      continue;
    }
    if (value.sizes() != it->second.sizes()) {
      if (starts_with(target, "decoder.final_layer.")) {
        report.left_out.emplace_back(
            source, "a final layer of shape " + c10::str(value.sizes()) + " for the model's " +
                        c10::str(it->second.sizes()) + " (another number of joints)");
        continue;
      }
      problems.push_back("'" + source + "' is " + described(value) + ", the model's '" + target +
                         "' is " + described(it->second));
      continue;
    }
    if (value.is_floating_point() != it->second.is_floating_point()) {
      problems.push_back("'" + source + "' is " + described(value) + ", the model's '" + target +
                         "' is " + described(it->second));
      continue;
    }
    report.used.emplace_back(source, target);
    copies.emplace_back(it->second, value);
    set_names.insert(target);
  }
  for (const auto& [name, tensor] : targets) {
    if (set_names.count(name)) continue;
    const bool required =
        !is_batch_counter(name) &&
        (starts_with(name, "encoder.") ||
         (decoder && starts_with(name, "decoder.") && !starts_with(name, "decoder.final_layer.")));
    if (required)
      problems.push_back("no tensor for the model's '" + name + "' " + c10::str(tensor.sizes()));
    else
      report.missing.push_back(name);
  }
  if (!problems.empty())
    throw Error(path + ": " + report.layout +
                " weights that do not fit model.backbone (or model.decoder): " +
                core::first_problems(problems) +
                "; was the file saved from a network of another depth or decoder width?");
  torch::NoGradGuard no_grad;
  for (auto& [target, value] : copies) target.copy_(value);
  return report;
}

}  // namespace mvpose::models
