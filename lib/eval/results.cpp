#include "eval/results.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>

#include "core/error.h"
#include "core/io.h"
#include "core/json.h"

namespace mvpose::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const char* const kSeen = "seen";
const char* const kUnseen = "unseen";

struct Sum {
  double sum = 0.0;
  int64_t count = 0;
  int64_t non_finite = 0;

  void add(double value) {
    if (std::isfinite(value)) {
      sum += value;
      ++count;
    } else {
      ++non_finite;
    }
  }
  // No finite error: the mean is undefined (NaN, null in JSON), never a perfect 0.
  ErrorStat stat() const { return {count ? sum / count : kNaN, count, non_finite}; }
};

struct BreakdownSums {
  Sum overall;
  std::map<std::string, Sum> per_action, per_subject, per_sequence, per_split, per_camera;
  std::map<std::string, std::map<std::string, Sum>> per_split_action;

  void add(double value, const data::SampleId& info, const std::string& split) {
    overall.add(value);
    per_action[info.action].add(value);
    per_subject[info.subject].add(value);
    per_sequence[info.subject + "/" + info.action].add(value);
    if (!split.empty()) {
      per_split[split].add(value);
      per_split_action[split][info.action].add(value);
    }
  }

  MetricBreakdown breakdown() const {
    auto stats = [](const std::map<std::string, Sum>& sums) {
      std::map<std::string, ErrorStat> out;
      for (const auto& [key, sum] : sums) out[key] = sum.stat();
      return out;
    };
    MetricBreakdown result;
    result.overall = overall.stat();
    result.per_action = stats(per_action);
    result.per_subject = stats(per_subject);
    result.per_sequence = stats(per_sequence);
    result.per_split = stats(per_split);
    result.per_camera = stats(per_camera);
    for (const auto& [split, actions] : per_split_action)
      result.per_split_action[split] = stats(actions);
    return result;
  }
};

std::vector<std::optional<double>> values_of(const PoseErrors& errors, int64_t batch,
                                             const char* what) {
  std::vector<std::optional<double>> values;
  if (!errors.mean.defined()) return values;
  if (errors.mean.numel() != batch || errors.counted.sizes() != errors.mean.sizes())
    throw Error(std::string("results: ") + what + " must hold one value per sample (" +
                std::to_string(batch) + "), got " + c10::str(errors.mean.sizes()));
  const auto mean = errors.mean.detach().to(torch::kCPU, torch::kDouble).contiguous();
  const auto counted = errors.counted.to(torch::kCPU).to(torch::kBool).contiguous();
  for (int64_t i = 0; i < batch; ++i) {
    if (counted.data_ptr<bool>()[i])
      values.emplace_back(mean.data_ptr<double>()[i]);
    else
      values.emplace_back(std::nullopt);
  }
  return values;
}

void write_stat(core::JsonWriter& json, const ErrorStat& stat) {
  json.begin_object();
  if (stat.count > 0) {
    json.key("mean").value(stat.mean);
  } else {
    json.key("mean").null();
  }
  json.key("count").value(stat.count).key("non_finite").value(stat.non_finite).end_object();
}

void write_group(core::JsonWriter& json, const std::string& name,
                 const std::map<std::string, ErrorStat>& group) {
  json.key(name).begin_object();
  for (const auto& [key, stat] : group) write_stat(json.key(key), stat);
  json.end_object();
}

void write_breakdown(core::JsonWriter& json, const MetricBreakdown& breakdown, const char* unit) {
  json.begin_object().key("unit").value(unit);
  write_stat(json.key("overall"), breakdown.overall);
  write_group(json, "per_action", breakdown.per_action);
  write_group(json, "per_subject", breakdown.per_subject);
  write_group(json, "per_sequence", breakdown.per_sequence);
  write_group(json, "per_split", breakdown.per_split);
  json.key("per_split_action").begin_object();
  for (const auto& [split, actions] : breakdown.per_split_action) write_group(json, split, actions);
  json.end_object();
  write_group(json, "per_camera", breakdown.per_camera);
  write_group(json, "per_joint", breakdown.per_joint);
  json.end_object();
}

void write_results(core::JsonWriter& json, const Results& results) {
  json.begin_object().key("name").value(results.name).key("samples").value(results.samples);
  json.key("metrics").begin_object();
  for (const ResultsMetric& m : results_metrics())
    write_breakdown(json.key(core::enum_name(m.metric)), results.*m.member, m.unit);
  json.end_object().end_object();
}

const MetricBreakdown& metric_of(const Results& results, TableMetric metric) {
  for (const ResultsMetric& m : results_metrics())
    if (m.metric == metric) return results.*m.member;
  throw Error("results: metric " + core::enum_name(metric) + " has no place in Results");
}

/// A table column: its title and where each method's value comes from.
struct Column {
  std::string title;
  std::function<std::optional<ErrorStat>(const MetricBreakdown&)> value;
};

std::optional<ErrorStat> lookup(const std::map<std::string, ErrorStat>& group,
                                const std::string& key) {
  const auto it = group.find(key);
  if (it == group.end()) return std::nullopt;
  return it->second;
}

std::vector<std::string> keys_or(
    const std::vector<std::string>& given, const std::vector<Results>& results, TableMetric metric,
    const std::function<void(const MetricBreakdown&, std::set<std::string>&)>& collect) {
  if (!given.empty()) return given;
  std::set<std::string> keys;
  for (const auto& r : results) collect(metric_of(r, metric), keys);
  return {keys.begin(), keys.end()};
}

std::vector<Column> columns_for(const std::vector<Results>& results,
                                const MarkdownOptions& options) {
  std::vector<Column> columns;
  auto keys_of = [](const std::map<std::string, ErrorStat>& group, std::set<std::string>& keys) {
    for (const auto& item : group) keys.insert(item.first);
  };
  using Group = std::map<std::string, ErrorStat> MetricBreakdown::*;
  // One column per key of a group (per action, camera or joint), in the given or sorted order.
  auto group_columns = [&](Group group) {
    for (const auto& key :
         keys_or(options.columns, results, options.metric,
                 [&](const MetricBreakdown&b, std::set<std::string>&k) { keys_of(b.*group, k); }))
      columns.push_back(
          {key, [group, key](const MetricBreakdown& b) { return lookup(b.*group, key); }});
  };
  switch (options.layout) {
    case TableLayout::kActions:
      group_columns(&MetricBreakdown::per_action);
      break;
    case TableLayout::kSplitActions: {
      const auto actions = keys_or(options.columns, results, options.metric,
                                   [&](const MetricBreakdown& b, std::set<std::string>& k) {
                                     for (const auto& split : b.per_split_action)
                                       keys_of(split.second, k);
                                   });
      for (const std::string split : {kSeen, kUnseen})
        for (const auto& action : actions)
          columns.push_back({split + " " + action, [split, action](const MetricBreakdown& b) {
                               const auto it = b.per_split_action.find(split);
                               if (it == b.per_split_action.end())
                                 return std::optional<ErrorStat>();
                               return lookup(it->second, action);
                             }});
      break;
    }
    case TableLayout::kSplits:
      for (const std::string split : {kSeen, kUnseen})
        columns.push_back(
            {split, [split](const MetricBreakdown& b) { return lookup(b.per_split, split); }});
      break;
    case TableLayout::kCameras:
      group_columns(&MetricBreakdown::per_camera);
      break;
    case TableLayout::kJoints:
      group_columns(&MetricBreakdown::per_joint);
      break;
  }
  columns.push_back({"Mean", [](const MetricBreakdown& b) {
                       return b.overall.count + b.overall.non_finite > 0
                                  ? std::optional<ErrorStat>(b.overall)
                                  : std::nullopt;
                     }});
  return columns;
}

std::string table_row(const std::vector<std::string>& cells) {
  std::string row = "|";
  for (const auto& cell : cells) row += " " + cell + " |";
  return row + "\n";
}

// The header rule: the title column left-aligned, `numbers` right-aligned columns.
std::string table_rule(size_t numbers) {
  std::string rule = "|---|";
  for (size_t i = 0; i < numbers; ++i) rule += "---:|";
  return rule + "\n";
}

}  // namespace

void ResultsAccumulator::add(const data::SampleId& info, const SampleErrors& errors) {
  samples_.emplace_back(info, errors);
}

void ResultsAccumulator::add_batch(const std::vector<data::SampleId>& infos,
                                   const PoseErrors& mpjpe, const PoseErrors& root_relative,
                                   const PoseErrors& mpjpe_2d, const PoseErrors& mpjpe_2d_visible,
                                   const PoseErrors& mpjpe_2d_hidden) {
  const auto batch = static_cast<int64_t>(infos.size());
  const auto errors_3d = values_of(mpjpe, batch, "mpjpe");
  const auto errors_relative = values_of(root_relative, batch, "mpjpe_root_relative");
  // [B, V] errors as B lists of V values (empty lists for an undefined metric).
  auto per_view = [&](const PoseErrors& errors, const char* what) {
    std::vector<std::vector<std::optional<double>>> values(batch);
    if (!errors.mean.defined()) return values;
    if (errors.mean.dim() != 2 || errors.mean.size(0) != batch)
      throw Error(std::string("results: ") + what + " must be [B, V] with B = " +
                  std::to_string(batch) + ", got " + c10::str(errors.mean.sizes()));
    const int64_t views = errors.mean.size(1);
    const auto flat =
        values_of({errors.mean.reshape({-1}), errors.counted.reshape({-1})}, batch * views, what);
    for (int64_t b = 0; b < batch; ++b)
      values[b].assign(flat.begin() + b * views, flat.begin() + (b + 1) * views);
    return values;
  };
  const auto errors_2d = per_view(mpjpe_2d, "mpjpe_2d");
  const auto errors_visible = per_view(mpjpe_2d_visible, "mpjpe_2d_visible");
  const auto errors_hidden = per_view(mpjpe_2d_hidden, "mpjpe_2d_hidden");
  for (int64_t b = 0; b < batch; ++b) {
    SampleErrors errors;
    if (!errors_3d.empty()) errors.mpjpe = errors_3d[b];
    if (!errors_relative.empty()) errors.mpjpe_root_relative = errors_relative[b];
    errors.mpjpe_2d = errors_2d[b];
    errors.mpjpe_2d_visible = errors_visible[b];
    errors.mpjpe_2d_hidden = errors_hidden[b];
    add(infos[b], errors);
  }
}

void ResultsAccumulator::add_batch(const std::vector<data::SampleId>& infos,
                                   const BatchErrors& errors, const torch::Tensor& view_valid,
                                   const torch::Tensor& visibility,
                                   const std::vector<std::string>& joint_names) {
  const size_t first = samples_.size();
  add_batch(infos, errors.mpjpe, errors.mpjpe_root_relative, errors.mpjpe_2d,
            errors.mpjpe_2d_visible, errors.mpjpe_2d_hidden);
  const auto batch = static_cast<int64_t>(infos.size());
  const std::pair<const PoseErrors&, std::optional<double> SampleErrors::*> extras[] = {
      {errors.mpjpe_procrustes, &SampleErrors::mpjpe_procrustes},
      {errors.mpjpe_scaled, &SampleErrors::mpjpe_scaled},
      {errors.pck3d, &SampleErrors::pck3d},
      {errors.auc3d, &SampleErrors::auc3d}};
  for (const auto& [metric, member] : extras) {
    const auto values = values_of(metric, batch, "a 3D metric");
    for (size_t b = 0; b < values.size(); ++b) samples_[first + b].second.*member = values[b];
  }
  if (errors.joint_errors_2d.defined())
    add_joint_errors(errors.joint_errors_2d,
                     view_valid.to(torch::kBool).unsqueeze(-1).expand_as(errors.joint_errors_2d),
                     visibility, joint_names);
  if (errors.joint_errors_3d.defined()) {
    const auto values =
        errors.joint_errors_3d.detach().to(torch::kCPU, torch::kDouble).contiguous();
    if (values.dim() != 2 || values.size(0) != batch)
      throw Error("results: per-joint 3D errors must be [B, J] with B = " + std::to_string(batch) +
                  ", got " + c10::str(values.sizes()));
    const int64_t joints = values.size(1);
    for (int64_t i = 0; i < values.numel(); ++i) {
      const int64_t j = i % joints;
      JointTotals& totals =
          joint_3d_[j < static_cast<int64_t>(joint_names.size()) ? joint_names[j]
                                                                 : "joint " + std::to_string(j)];
      const double value = values.data_ptr<double>()[i];
      if (std::isfinite(value)) {
        totals.sum += value;
        ++totals.count;
      } else {
        ++totals.non_finite;
      }
    }
  }
}

void ResultsAccumulator::add_joint_errors(const torch::Tensor& errors,
                                          const torch::Tensor& measured,
                                          const torch::Tensor& visibility,
                                          const std::vector<std::string>& joint_names) {
  if (errors.dim() != 3 || measured.sizes() != errors.sizes() ||
      (visibility.defined() && visibility.sizes() != errors.sizes()))
    throw Error("results: per-joint errors, their mask and visibility must all be [B, V, J], got " +
                c10::str(errors.sizes()) + ", " + c10::str(measured.sizes()) +
                (visibility.defined() ? ", " + c10::str(visibility.sizes()) : ""));
  const auto values = errors.detach().to(torch::kCPU, torch::kDouble).contiguous();
  const auto mask = measured.to(torch::kCPU, torch::kBool).contiguous();
  const auto seen = visibility.defined() ? visibility.to(torch::kCPU, torch::kChar).contiguous()
                                         : torch::full(errors.sizes(), int8_t{-1}, torch::kChar);
  const int64_t joints = errors.size(2), entries = errors.numel();
  std::vector<std::string> names(joints);
  for (int64_t j = 0; j < joints; ++j)
    names[j] = j < static_cast<int64_t>(joint_names.size()) ? joint_names[j]
                                                            : "joint " + std::to_string(j);
  auto add = [](JointTotals& totals, double value) {
    if (std::isfinite(value)) {
      totals.sum += value;
      ++totals.count;
    } else {
      ++totals.non_finite;
    }
  };
  for (int64_t i = 0; i < entries; ++i) {
    if (!mask.data_ptr<bool>()[i]) continue;
    const std::string& name = names[i % joints];
    const double value = values.data_ptr<double>()[i];
    add(joint_all_[name], value);
    const int8_t visible = seen.data_ptr<int8_t>()[i];
    if (visible == 1) add(joint_visible_[name], value);
    if (visible == 0) add(joint_hidden_[name], value);
  }
}

Results ResultsAccumulator::summarize(const std::string& name,
                                      const std::set<std::string>& seen_subjects) const {
  BreakdownSums absolute, relative, image, image_visible, image_hidden, procrustes, scaled, pck,
      auc;
  for (const auto& [info, errors] : samples_) {
    const std::string split =
        seen_subjects.empty() ? "" : (seen_subjects.count(info.subject) ? kSeen : kUnseen);
    const std::pair<const std::optional<double>&, BreakdownSums&> per_sample[] = {
        {errors.mpjpe, absolute},
        {errors.mpjpe_root_relative, relative},
        {errors.mpjpe_procrustes, procrustes},
        {errors.mpjpe_scaled, scaled},
        {errors.pck3d, pck},
        {errors.auc3d, auc}};
    for (const auto& [value, sums] : per_sample)
      if (value) sums.add(*value, info, split);
    auto add_views = [&, &info = info](const std::vector<std::optional<double>>& values,
                                       BreakdownSums& sums) {
      for (size_t v = 0; v < values.size(); ++v) {
        if (!values[v]) continue;
        sums.add(*values[v], info, split);
        const std::string camera =
            v < info.cameras.size() ? info.cameras[v] : "view" + std::to_string(v);
        sums.per_camera[camera].add(*values[v]);
      }
    };
    add_views(errors.mpjpe_2d, image);
    add_views(errors.mpjpe_2d_visible, image_visible);
    add_views(errors.mpjpe_2d_hidden, image_hidden);
  }
  Results results;
  results.name = name;
  results.samples = static_cast<int64_t>(samples_.size());
  results.mpjpe = absolute.breakdown();
  results.mpjpe_root_relative = relative.breakdown();
  results.mpjpe_2d = image.breakdown();
  results.mpjpe_2d_visible = image_visible.breakdown();
  results.mpjpe_2d_hidden = image_hidden.breakdown();
  results.mpjpe_procrustes = procrustes.breakdown();
  results.mpjpe_scaled = scaled.breakdown();
  results.pck3d = pck.breakdown();
  results.auc3d = auc.breakdown();
  auto per_joint = [](const std::map<std::string, JointTotals>& totals) {
    std::map<std::string, ErrorStat> stats;
    for (const auto& [name, t] : totals)
      stats[name] = {t.count ? t.sum / t.count : kNaN, t.count, t.non_finite};
    return stats;
  };
  const ErrorStat& overall = results.mpjpe.overall;
  if (overall.non_finite > 0)
    spdlog::warn(
        "{}: {} of {} sample(s) have a non-finite 3D prediction: {}", name, overall.non_finite,
        overall.count + overall.non_finite,
        overall.count > 0 ? "the 3D errors leave them out" : "no 3D error can be measured (NaN)");
  results.mpjpe.per_joint = per_joint(joint_3d_);
  results.mpjpe_2d.per_joint = per_joint(joint_all_);
  results.mpjpe_2d_visible.per_joint = per_joint(joint_visible_);
  results.mpjpe_2d_hidden.per_joint = per_joint(joint_hidden_);
  return results;
}

const std::vector<ResultsMetric>& results_metrics() {
  static const std::vector<ResultsMetric> metrics = {
      {TableMetric::kMpjpe, &Results::mpjpe, "mm", false},
      {TableMetric::kMpjpeRootRelative, &Results::mpjpe_root_relative, "mm", false},
      {TableMetric::kMpjpe2d, &Results::mpjpe_2d, "px", false},
      {TableMetric::kMpjpe2dVisible, &Results::mpjpe_2d_visible, "px", true},
      {TableMetric::kMpjpe2dHidden, &Results::mpjpe_2d_hidden, "px", true},
      {TableMetric::kMpjpeProcrustes, &Results::mpjpe_procrustes, "mm", true},
      {TableMetric::kMpjpeScaled, &Results::mpjpe_scaled, "mm", true},
      {TableMetric::kPck3d, &Results::pck3d, "%", true},
      {TableMetric::kAuc3d, &Results::auc3d, "%", true}};
  return metrics;
}

std::string results_to_json(const Results& results) {
  core::JsonWriter json;
  write_results(json, results);
  return json.str() + "\n";
}

std::string results_to_json(const std::vector<Results>& results) {
  core::JsonWriter json;
  json.begin_object().key("results").begin_array();
  for (const auto& r : results) write_results(json, r);
  json.end_array().end_object();
  return json.str() + "\n";
}

void write_results_json(const std::string& path, const std::vector<Results>& results) {
  const std::string text = results_to_json(results);
  core::write_file_atomic(path, [&](std::ostream& out) { out << text; });
}

std::string results_markdown(const std::vector<Results>& results, const MarkdownOptions& options) {
  if (results.empty()) throw Error("results table: no results to tabulate");
  if (options.layout == TableLayout::kSplitActions || options.layout == TableLayout::kSplits)
    for (const auto& r : results)
      if (metric_of(r, options.metric).per_split.empty())
        throw Error("results table: '" + r.name +
                    "' has no seen/unseen split; summarise it with "
                    "the set of seen (training) subjects");
  const auto columns = columns_for(results, options);
  bool flagged = false;
  std::vector<std::vector<std::string>> grid;  // grid[method][column]
  for (const auto& r : results) {
    std::vector<std::string> cells;
    for (const auto& column : columns) {
      const auto stat = column.value(metric_of(r, options.metric));
      if (!stat || stat->count == 0) {
        cells.push_back(stat && stat->non_finite ? "n/a*" : "-");
        flagged = flagged || (stat && stat->non_finite);
        continue;
      }
      char text[32];
      std::snprintf(text, sizeof text, "%.*f%s", options.decimals, stat->mean,
                    stat->non_finite ? "*" : "");
      flagged = flagged || stat->non_finite;
      cells.push_back(text);
    }
    grid.push_back(std::move(cells));
  }
  std::string out;
  if (!options.transpose) {
    std::vector<std::string> header = {"Method"};
    for (const auto& column : columns) header.push_back(column.title);
    out += table_row(header);
    out += table_rule(columns.size());
    for (size_t m = 0; m < results.size(); ++m) {
      std::vector<std::string> row = {results[m].name};
      row.insert(row.end(), grid[m].begin(), grid[m].end());
      out += table_row(row);
    }
  } else {
    std::vector<std::string> header = {""};
    for (const auto& r : results) header.push_back(r.name);
    out += table_row(header);
    out += table_rule(results.size());
    for (size_t c = 0; c < columns.size(); ++c) {
      std::vector<std::string> row = {columns[c].title};
      for (size_t m = 0; m < results.size(); ++m) row.push_back(grid[m][c]);
      out += table_row(row);
    }
  }
  if (flagged)
    out +=
        "\n\\* some predictions in this group were non-finite; they are left out of the mean "
        "and counted in `non_finite` in the JSON results.\n";
  return out;
}

}  // namespace mvpose::eval
