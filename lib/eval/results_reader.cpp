#include "eval/results_reader.h"

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <limits>
#include <utility>

#include "core/enum_names.h"
#include "core/error.h"
#include "core/yaml_file.h"

namespace mvpose::eval {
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
  stat.mean = mean.IsNull() ? std::numeric_limits<double>::quiet_NaN() : mean.as<double>();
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

// A group of groups (split -> action -> stat, camera -> sequence -> stat); empty when the file
// has none and `optional`.
MetricBreakdown::SequenceGroups nested_group_from(const YAML::Node& node, const std::string& key,
                                                  const std::string& where, bool optional) {
  MetricBreakdown::SequenceGroups groups;
  if (optional && !node[key]) return groups;
  const YAML::Node outer = child(node, key, where);
  for (const auto& item : outer) {
    const std::string name = item.first.as<std::string>();
    groups[name] = group_from(outer, name, where + "." + key);
  }
  return groups;
}

MetricBreakdown breakdown_from(const YAML::Node& node, const std::string& where) {
  MetricBreakdown b;
  b.overall = stat_from(child(node, "overall", where), where + ".overall");
  b.per_action = group_from(node, "per_action", where);
  b.per_subject = group_from(node, "per_subject", where);
  if (node["per_sequence"]) b.per_sequence = group_from(node, "per_sequence", where);
  b.per_split = group_from(node, "per_split", where);
  b.per_split_action = nested_group_from(node, "per_split_action", where, false);
  b.per_camera = group_from(node, "per_camera", where);
  if (node["per_joint"]) b.per_joint = group_from(node, "per_joint", where);
  // Written since the tables' bootstrap intervals exist.
  b.per_split_sequence = nested_group_from(node, "per_split_sequence", where, true);
  b.per_camera_sequence = nested_group_from(node, "per_camera_sequence", where, true);
  b.per_joint_sequence = nested_group_from(node, "per_joint_sequence", where, true);
  return b;
}

}  // namespace

std::vector<Results> read_results_json(const std::string& path) {
  if (!std::filesystem::is_regular_file(path))
    throw Error(path + (std::filesystem::exists(path) ? ": not a file" : ": no such file"));
  const YAML::Node root = core::load_yaml_file(path, "results", "JSON");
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
      for (const ResultsMetric& m : results_metrics()) {
        const std::string key = core::enum_name(m.metric);
        if (m.optional && !metrics[key]) continue;
        r.*m.member = breakdown_from(child(metrics, key, where), where + "." + key);
      }
      all.push_back(std::move(r));
    }
  } catch (const YAML::Exception& e) {
    throw Error(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  } catch (const Error& e) {
    throw Error(path + ": not an `mvpose eval --json` file: " + e.what());
  }
  return all;
}

}  // namespace mvpose::eval
