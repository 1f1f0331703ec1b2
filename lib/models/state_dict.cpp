#include "models/state_dict.h"

#include <torch/torch.h>

#include <set>
#include <utility>

#include "core/error.h"
#include "core/tensor_file.h"

namespace mvpose::models {

void load_state_dict(torch::nn::Module& module, const std::string& path,
                     const std::vector<std::string>& ignored_prefixes) {
  load_state_dict(module,
                  core::read_tensor_dict(
                      path, "write backbone weights with scripts/export_torchvision_weights.py"),
                  path, ignored_prefixes);
}

void load_state_dict(torch::nn::Module& module, const std::map<std::string, torch::Tensor>& entries,
                     const std::string& origin, const std::vector<std::string>& ignored_prefixes) {
  auto ignored = [&](const std::string& name) {
    for (const auto& prefix : ignored_prefixes)
      if (name.compare(0, prefix.size(), prefix) == 0) return true;
    return false;
  };
  // Parameters then buffers, each in module order, so the problems are listed in the order a
  // reader meets them in the network.
  std::vector<std::pair<std::string, torch::Tensor>> targets;
  for (const auto& item : module.named_parameters()) targets.emplace_back(item.key(), item.value());
  for (const auto& item : module.named_buffers())
    if (item.value().defined()) targets.emplace_back(item.key(), item.value());
  auto described = [](const torch::Tensor& t) {
    return c10::str(t.sizes()) + " " + c10::toString(t.scalar_type());
  };
  std::vector<std::string> problems;
  std::set<std::string> known;
  for (const auto& [name, target] : targets) {
    known.insert(name);
    const auto it = entries.find(name);
    if (it == entries.end())
      problems.push_back("missing '" + name + "' " + c10::str(target.sizes()));
    else if (it->second.sizes() != target.sizes() ||
             it->second.scalar_type() != target.scalar_type())
      problems.push_back("'" + name + "' is " + described(it->second) + ", the model expects " +
                         described(target));
  }
  for (const auto& [name, value] : entries)
    if (!known.count(name) && !ignored(name))
      problems.push_back("unexpected '" + name + "' " + c10::str(value.sizes()));
  if (!problems.empty())
    throw Error(origin + ": the weights do not fit the model (" + core::first_problems(problems) +
                "); were they saved from a network of another configuration?");
  torch::NoGradGuard no_grad;
  for (auto& [name, target] : targets) target.copy_(entries.at(name));
}

}  // namespace mvpose::models
