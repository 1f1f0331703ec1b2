#include "train/results_reader.h"

#include <yaml-cpp/yaml.h>

#include <utility>

#include "core/error.h"

namespace mvpose::train {
namespace {

// JSON is read with yaml-cpp: every JSON document is valid YAML (flow style).
YAML::Node child(const YAML::Node& node, const std::string& key, const std::string& where) {
  const YAML::Node value = node[key];
  if (!value) throw Error(where + ": missing '" + key + "'");
  return value;
}

ErrorStat stat_from(const YAML::Node& node, const std::string& where) {
  ErrorStat stat;
  const YAML::Node mean = child(node, "mean", where);
  stat.mean = mean.IsNull() ? 0.0 : mean.as<double>();
  stat.count = child(node, "count", where).as<int64_t>();
  stat.non_finite = child(node, "non_finite", where).as<int64_t>();
  return stat;
}

std::map<std::string, ErrorStat> group_from(const YAML::Node& node, const std::string& key,
                                            const std::string& where) {
  std::map<std::string, ErrorStat> group;
  for (const auto& item : child(node, key, where)) {
    const std::string name = item.first.as<std::string>();
    group[name] = stat_from(item.second, where + "." + key + "." + name);
  }
  return group;
}

MetricBreakdown breakdown_from(const YAML::Node& node, const std::string& where) {
  MetricBreakdown b;
  b.overall = stat_from(child(node, "overall", where), where + ".overall");
  b.per_action = group_from(node, "per_action", where);
  b.per_subject = group_from(node, "per_subject", where);
  b.per_split = group_from(node, "per_split", where);
  for (const auto& split : child(node, "per_split_action", where)) {
    const std::string name = split.first.as<std::string>();
    b.per_split_action[name] =
        group_from(child(node, "per_split_action", where), name, where + ".per_split_action");
  }
  b.per_camera = group_from(node, "per_camera", where);
  if (node["per_joint"]) b.per_joint = group_from(node, "per_joint", where);
  return b;
}

// A metric that older files lack (the visibility breakdowns) reads as empty.
MetricBreakdown optional_breakdown(const YAML::Node& metrics, const std::string& key,
                                   const std::string& where) {
  return metrics[key] ? breakdown_from(metrics[key], where + "." + key) : MetricBreakdown{};
}

}  // namespace

std::vector<Results> read_results_json(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw Error(path + ":" + std::to_string(e.mark.line + 1) + ": not a JSON file: " + e.msg);
  }
  std::vector<Results> all;
  try {
    if (!root.IsMap()) throw Error("expected an object with 'results'");
    const YAML::Node list = child(root, "results", "the top level");
    for (size_t i = 0; i < list.size(); ++i) {
      const std::string where = "results[" + std::to_string(i) + "]";
      const YAML::Node item = list[i];
      Results r;
      r.name = child(item, "name", where).as<std::string>();
      r.samples = child(item, "samples", where).as<int64_t>();
      const YAML::Node metrics = child(item, "metrics", where);
      r.mpjpe = breakdown_from(child(metrics, "mpjpe", where), where + ".mpjpe");
      r.mpjpe_root_relative = breakdown_from(child(metrics, "mpjpe_root_relative", where),
                                             where + ".mpjpe_root_relative");
      r.mpjpe_2d = breakdown_from(child(metrics, "mpjpe_2d", where), where + ".mpjpe_2d");
      r.mpjpe_2d_visible = optional_breakdown(metrics, "mpjpe_2d_visible", where);
      r.mpjpe_2d_hidden = optional_breakdown(metrics, "mpjpe_2d_hidden", where);
      all.push_back(std::move(r));
    }
  } catch (const YAML::Exception& e) {
    throw Error(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  } catch (const Error& e) {
    throw Error(path + ": not an `mvpose eval --json` file: " + e.what());
  }
  return all;
}

TableLayout table_layout_from(const std::string& name) {
  if (name == "actions") return TableLayout::kActions;
  if (name == "split_actions") return TableLayout::kSplitActions;
  if (name == "splits") return TableLayout::kSplits;
  if (name == "cameras") return TableLayout::kCameras;
  if (name == "joints") return TableLayout::kJoints;
  throw Error("unknown table layout '" + name +
              "' (actions, split_actions, splits, cameras, joints)");
}

TableMetric table_metric_from(const std::string& name) {
  if (name == "mpjpe") return TableMetric::kMpjpe;
  if (name == "mpjpe_root_relative") return TableMetric::kMpjpeRootRelative;
  if (name == "mpjpe_2d") return TableMetric::kMpjpe2d;
  if (name == "mpjpe_2d_visible") return TableMetric::kMpjpe2dVisible;
  if (name == "mpjpe_2d_hidden") return TableMetric::kMpjpe2dHidden;
  throw Error("unknown metric '" + name +
              "' (mpjpe, mpjpe_root_relative, mpjpe_2d, mpjpe_2d_visible, mpjpe_2d_hidden)");
}

}  // namespace mvpose::train
