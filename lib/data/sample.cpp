#include "data/sample.h"

#include <cstdio>

#include "core/error.h"

namespace mvpose::data {

std::string SampleId::to_string() const {
  char frame_text[32];
  std::snprintf(frame_text, sizeof(frame_text), "frame %06d", frame);
  std::string text = dataset + ":" + subject + "/" + action;
  if (trial > 0) text += "-" + std::to_string(trial);
  return text + "/" + frame_text;
}

Batch collate(const std::vector<Sample>& samples) {
  if (samples.empty()) throw Error("collate: no samples to batch");
  const Sample& first = samples.front();
  for (const Sample& s : samples) {
    if (s.images.sizes() != first.images.sizes() || s.joints_3d.sizes() != first.joints_3d.sizes())
      throw Error("collate: " + s.id.to_string() + " has " + std::to_string(s.images.size(0)) +
                  " views of " + std::to_string(s.images.size(2)) + " px and " +
                  std::to_string(s.joints_3d.size(0)) + " joints, but " + first.id.to_string() +
                  " has " + std::to_string(first.images.size(0)) + " views of " +
                  std::to_string(first.images.size(2)) + " px and " +
                  std::to_string(first.joints_3d.size(0)) +
                  " joints; every sample of a batch needs the same views (check data.cameras)");
  }
  auto stack = [&](auto member) {
    std::vector<torch::Tensor> parts;
    parts.reserve(samples.size());
    for (const Sample& s : samples) parts.push_back(s.*member);
    return torch::stack(parts);
  };
  Batch batch;
  batch.images = stack(&Sample::images);
  batch.K = stack(&Sample::K);
  batch.R = stack(&Sample::R);
  batch.t = stack(&Sample::t);
  batch.proj = stack(&Sample::proj);
  batch.joints_2d = stack(&Sample::joints_2d);
  batch.joints_3d = stack(&Sample::joints_3d);
  batch.valid = stack(&Sample::valid);
  batch.joints_visible = stack(&Sample::joints_visible);
  for (const Sample& s : samples) batch.ids.push_back(s.id);
  return batch;
}

}  // namespace mvpose::data
