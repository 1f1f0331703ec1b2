#include "eval/results.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>

#include "core/error.h"
#include "core/io.h"
#include "core/json.h"
#include "eval/bootstrap.h"

namespace mvpose::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const char* const kSeen = "seen";
const char* const kUnseen = "unseen";

using Sum = ErrorSum;

// The unit of the tables' bootstrap: one subject performing one action (its trials together).
std::string sequence_key(const data::SampleId& info) { return info.subject + "/" + info.action; }

using NestedSums = std::map<std::string, std::map<std::string, Sum>>;

std::map<std::string, ErrorStat> stats_of(const std::map<std::string, Sum>& sums) {
  std::map<std::string, ErrorStat> out;
  for (const auto& [key, sum] : sums) out[key] = sum.stat();
  return out;
}

MetricBreakdown::SequenceGroups stats_of(const NestedSums& sums) {
  MetricBreakdown::SequenceGroups out;
  for (const auto& [key, group] : sums) out[key] = stats_of(group);
  return out;
}

struct BreakdownSums {
  Sum overall;
  std::map<std::string, Sum> per_action, per_subject, per_sequence, per_split, per_camera;
  NestedSums per_split_action, per_split_sequence, per_camera_sequence;

  void add(double value, const data::SampleId& info, const std::string& split) {
    overall.add(value);
    per_action[info.action].add(value);
    per_subject[info.subject].add(value);
    per_sequence[sequence_key(info)].add(value);
    if (!split.empty()) {
      per_split[split].add(value);
      per_split_action[split][info.action].add(value);
      per_split_sequence[split][sequence_key(info)].add(value);
    }
  }

  void add_camera(double value, const data::SampleId& info, const std::string& camera) {
    per_camera[camera].add(value);
    per_camera_sequence[camera][sequence_key(info)].add(value);
  }

  MetricBreakdown breakdown() const {
    MetricBreakdown result;
    result.overall = overall.stat();
    result.per_action = stats_of(per_action);
    result.per_subject = stats_of(per_subject);
    result.per_sequence = stats_of(per_sequence);
    result.per_split = stats_of(per_split);
    result.per_camera = stats_of(per_camera);
    result.per_split_action = stats_of(per_split_action);
    result.per_split_sequence = stats_of(per_split_sequence);
    result.per_camera_sequence = stats_of(per_camera_sequence);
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

void write_nested_group(core::JsonWriter& json, const std::string& name,
                        const MetricBreakdown::SequenceGroups& groups) {
  json.key(name).begin_object();
  for (const auto& [key, group] : groups) write_group(json, key, group);
  json.end_object();
}

void write_breakdown(core::JsonWriter& json, const MetricBreakdown& breakdown, const char* unit) {
  json.begin_object().key("unit").value(unit);
  write_stat(json.key("overall"), breakdown.overall);
  write_group(json, "per_action", breakdown.per_action);
  write_group(json, "per_subject", breakdown.per_subject);
  write_group(json, "per_sequence", breakdown.per_sequence);
  write_group(json, "per_split", breakdown.per_split);
  write_nested_group(json, "per_split_action", breakdown.per_split_action);
  write_group(json, "per_camera", breakdown.per_camera);
  write_group(json, "per_joint", breakdown.per_joint);
  write_nested_group(json, "per_split_sequence", breakdown.per_split_sequence);
  write_nested_group(json, "per_camera_sequence", breakdown.per_camera_sequence);
  write_nested_group(json, "per_joint_sequence", breakdown.per_joint_sequence);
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

/// A table column: its title, where each method's value comes from, and the sequences behind
/// that value (what its bootstrap interval resamples).
struct Column {
  std::string title;
  std::function<std::optional<ErrorStat>(const MetricBreakdown&)> value;
  std::function<std::vector<ErrorStat>(const MetricBreakdown&)> sequences;
};

using KeyFilter = std::function<bool(const std::string&)>;

std::optional<ErrorStat> lookup(const std::map<std::string, ErrorStat>& group,
                                const std::string& key) {
  const auto it = group.find(key);
  if (it == group.end()) return std::nullopt;
  return it->second;
}

const std::map<std::string, ErrorStat>& inner(const MetricBreakdown::SequenceGroups& groups,
                                              const std::string& key) {
  static const std::map<std::string, ErrorStat> none;
  const auto it = groups.find(key);
  return it == groups.end() ? none : it->second;
}

// The stats of `group` whose keys pass `keep`, as one (the mean over all their errors);
// std::nullopt when no key passes.
std::optional<ErrorStat> merged(const std::map<std::string, ErrorStat>& group,
                                const KeyFilter& keep) {
  ErrorSum total;
  bool any = false;
  for (const auto& [key, stat] : group) {
    if (!keep(key)) continue;
    any = true;
    total.add(ErrorSum{stat.count ? stat.mean * static_cast<double>(stat.count) : 0.0, stat.count,
                       stat.non_finite});
  }
  if (!any) return std::nullopt;
  return total.stat();
}

std::vector<ErrorStat> values_where(const std::map<std::string, ErrorStat>& group,
                                    const KeyFilter& keep) {
  std::vector<ErrorStat> values;
  for (const auto& [key, stat] : group)
    if (keep(key)) values.push_back(stat);
  return values;
}

// "<subject>/<action>" -> the action (subjects are folder names: no '/').
std::string action_of_sequence(const std::string& sequence) {
  return sequence.substr(sequence.find('/') + 1);
}

const KeyFilter kEveryKey = [](const std::string&) { return true; };

// A column of the actions that pass `actions`, over every subject or over one split's.
Column action_column(const std::string& title, const std::string& split, const KeyFilter& actions) {
  return {title,
          [split, actions](const MetricBreakdown& b) {
            return merged(split.empty() ? b.per_action : inner(b.per_split_action, split), actions);
          },
          [split, actions](const MetricBreakdown& b) {
            return values_where(
                split.empty() ? b.per_sequence : inner(b.per_split_sequence, split),
                [&](const std::string& sequence) { return actions(action_of_sequence(sequence)); });
          }};
}

// An action name as the datasets' variants all spell it: lower case, letters only, no trial
// number ("TakingPhoto 1" -> "takingphoto", "walking2" -> "walking").
std::string plain_action(const std::string& action) {
  std::string plain;
  for (const char c : action)
    if (std::isalpha(static_cast<unsigned char>(c)))
      plain += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return plain;
}

struct PaperColumn {
  const char* title;
  std::vector<std::string> actions;  ///< plain_action names it gathers
};

// Table 3 of Remelli et al. 2020: Human3.6M's 15 actions, with the names the dataset's subjects
// and tools use for each.
const std::vector<PaperColumn>& paper_h36m_columns() {
  static const std::vector<PaperColumn> columns = {{"Dir.", {"directions", "direction"}},
                                                   {"Disc.", {"discussion"}},
                                                   {"Eat", {"eating"}},
                                                   {"Greet", {"greeting"}},
                                                   {"Phone", {"phoning", "phone"}},
                                                   {"Photo", {"photo", "takingphoto"}},
                                                   {"Pose", {"posing"}},
                                                   {"Purch.", {"purchases"}},
                                                   {"Sit", {"sitting"}},
                                                   {"SitD.", {"sittingdown"}},
                                                   {"Smoke", {"smoking"}},
                                                   {"Wait", {"waiting"}},
                                                   {"WalkD.", {"walkdog", "walkingdog"}},
                                                   {"Walk", {"walking"}},
                                                   {"WalkT.", {"walktogether", "walkingtogether"}}};
  return columns;
}

// Tables 1 and 2: TotalCapture's three test actions (Walking2, Freestyle3, Acting3).
const std::vector<PaperColumn>& paper_totalcapture_columns() {
  static const std::vector<PaperColumn> columns = {
      {"Walking", {"walking"}}, {"Freestyle", {"freestyle"}}, {"Acting", {"acting"}}};
  return columns;
}

KeyFilter gathers(const PaperColumn& column) {
  return [names = column.actions](const std::string& action) {
    return std::find(names.begin(), names.end(), plain_action(action)) != names.end();
  };
}

std::vector<std::string> keys_or(
    const std::vector<std::string>& given, const std::vector<Results>& results, TableMetric metric,
    const std::function<void(const MetricBreakdown&, std::set<std::string>&)>& collect) {
  if (!given.empty()) return given;
  std::set<std::string> keys;
  for (const auto& r : results) collect(metric_of(r, metric), keys);
  return {keys.begin(), keys.end()};
}

void keys_of(const std::map<std::string, ErrorStat>& group, std::set<std::string>& keys) {
  for (const auto& item : group) keys.insert(item.first);
}

// The paper layout's columns, and the actions in the results that none of them gathers.
std::vector<Column> paper_columns(const std::vector<PaperColumn>& paper,
                                  const std::vector<std::string>& splits,
                                  const std::vector<Results>& results, TableMetric metric,
                                  std::set<std::string>* left_out) {
  std::vector<Column> columns;
  for (const auto& split : splits)
    for (const auto& column : paper)
      columns.push_back(action_column(split.empty() ? column.title : split + " " + column.title,
                                      split, gathers(column)));
  for (const auto& r : results)
    for (const auto& item : metric_of(r, metric).per_action) {
      bool gathered = false;
      for (const auto& column : paper) gathered = gathered || gathers(column)(item.first);
      if (!gathered) left_out->insert(item.first);
    }
  return columns;
}

std::vector<Column> columns_for(const std::vector<Results>& results, const MarkdownOptions& options,
                                std::set<std::string>* left_out) {
  std::vector<Column> columns;
  using Group = std::map<std::string, ErrorStat> MetricBreakdown::*;
  using Sequences = MetricBreakdown::SequenceGroups MetricBreakdown::*;
  // One column per key of a group (camera or joint), in the given or sorted order.
  auto keyed_columns = [&](Group group, Sequences sequences) {
    for (const auto& key :
         keys_or(options.columns, results, options.metric,
                 [&](const MetricBreakdown&b, std::set<std::string>&k) { keys_of(b.*group, k); }))
      columns.push_back({key,
                         [group, key](const MetricBreakdown& b) { return lookup(b.*group, key); },
                         [sequences, key](const MetricBreakdown& b) {
                           return values_where(inner(b.*sequences, key), kEveryKey);
                         }});
  };
  auto actions_of =
      [&](const std::function<void(const MetricBreakdown&, std::set<std::string>&)>& collect) {
        return keys_or(options.columns, results, options.metric, collect);
      };
  auto is = [](const std::string& action) {
    return KeyFilter([action](const std::string& key) { return key == action; });
  };
  switch (options.layout) {
    case TableLayout::kActions:
      for (const auto& action : actions_of(
               [](const MetricBreakdown&b, std::set<std::string>&k) { keys_of(b.per_action, k); }))
        columns.push_back(action_column(action, "", is(action)));
      break;
    case TableLayout::kSplitActions: {
      const auto actions = actions_of([](const MetricBreakdown& b, std::set<std::string>& k) {
        for (const auto& split : b.per_split_action) keys_of(split.second, k);
      });
      for (const std::string split : {kSeen, kUnseen})
        for (const auto& action : actions)
          columns.push_back(action_column(split + " " + action, split, is(action)));
      break;
    }
    case TableLayout::kSplits:
      for (const std::string split : {kSeen, kUnseen})
        columns.push_back({split,
                           [split](const MetricBreakdown& b) { return lookup(b.per_split, split); },
                           [split](const MetricBreakdown& b) {
                             return values_where(inner(b.per_split_sequence, split), kEveryKey);
                           }});
      break;
    case TableLayout::kCameras:
      keyed_columns(&MetricBreakdown::per_camera, &MetricBreakdown::per_camera_sequence);
      break;
    case TableLayout::kJoints:
      keyed_columns(&MetricBreakdown::per_joint, &MetricBreakdown::per_joint_sequence);
      break;
    case TableLayout::kPaperHuman36m:
      columns = paper_columns(paper_h36m_columns(), {""}, results, options.metric, left_out);
      break;
    case TableLayout::kPaperTotalCapture:
      columns = paper_columns(paper_totalcapture_columns(), {kSeen, kUnseen}, results,
                              options.metric, left_out);
      break;
  }
  columns.push_back(
      {"Mean",
       [](const MetricBreakdown& b) {
         return b.overall.count + b.overall.non_finite > 0 ? std::optional<ErrorStat>(b.overall)
                                                           : std::nullopt;
       },
       [](const MetricBreakdown& b) { return values_where(b.per_sequence, kEveryKey); }});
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
    add_joint_errors(infos, errors.joint_errors_2d,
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
      const std::string name = j < static_cast<int64_t>(joint_names.size())
                                   ? joint_names[j]
                                   : "joint " + std::to_string(j);
      joint_3d_[name][sequence_key(infos[i / joints])].add(values.data_ptr<double>()[i]);
    }
  }
}

void ErrorSum::add(double value) {
  if (std::isfinite(value)) {
    sum += value;
    ++count;
  } else {
    ++non_finite;
  }
}

void ErrorSum::add(const ErrorSum& other) {
  sum += other.sum;
  count += other.count;
  non_finite += other.non_finite;
}

ErrorStat ErrorSum::stat() const { return {count ? sum / count : kNaN, count, non_finite}; }

void ResultsAccumulator::add_joint_errors(const std::vector<data::SampleId>& infos,
                                          const torch::Tensor& errors,
                                          const torch::Tensor& measured,
                                          const torch::Tensor& visibility,
                                          const std::vector<std::string>& joint_names) {
  if (errors.dim() != 3 || measured.sizes() != errors.sizes() ||
      (visibility.defined() && visibility.sizes() != errors.sizes()) ||
      errors.size(0) != static_cast<int64_t>(infos.size()))
    throw Error(
        "results: per-joint errors, their mask and visibility must all be [B, V, J] with "
        "B = " +
        std::to_string(infos.size()) + " samples, got " + c10::str(errors.sizes()) + ", " +
        c10::str(measured.sizes()) +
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
  const int64_t per_sample = errors.size(1) * joints;
  for (int64_t i = 0; i < entries; ++i) {
    if (!mask.data_ptr<bool>()[i]) continue;
    const std::string& name = names[i % joints];
    const std::string sequence = sequence_key(infos[i / per_sample]);
    const double value = values.data_ptr<double>()[i];
    joint_all_[name][sequence].add(value);
    const int8_t visible = seen.data_ptr<int8_t>()[i];
    if (visible == 1) joint_visible_[name][sequence].add(value);
    if (visible == 0) joint_hidden_[name][sequence].add(value);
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
        sums.add_camera(*values[v], info,
                        v < info.cameras.size() ? info.cameras[v] : "view" + std::to_string(v));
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
  // Each joint's stat over all its sequences, and per sequence.
  auto per_joint = [](const JointSequenceTotals& totals, MetricBreakdown* breakdown) {
    for (const auto& [name, sequences] : totals) {
      Sum joint;
      for (const auto& [sequence, sum] : sequences) {
        joint.add(sum);
        breakdown->per_joint_sequence[name][sequence] = sum.stat();
      }
      breakdown->per_joint[name] = joint.stat();
    }
  };
  const ErrorStat& overall = results.mpjpe.overall;
  if (overall.non_finite > 0)
    spdlog::warn(
        "{}: {} of {} sample(s) have a non-finite 3D prediction: {}", name, overall.non_finite,
        overall.count + overall.non_finite,
        overall.count > 0 ? "the 3D errors leave them out" : "no 3D error can be measured (NaN)");
  per_joint(joint_3d_, &results.mpjpe);
  per_joint(joint_all_, &results.mpjpe_2d);
  per_joint(joint_visible_, &results.mpjpe_2d_visible);
  per_joint(joint_hidden_, &results.mpjpe_2d_hidden);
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
  core::write_string_atomic(path, results_to_json(results));
}

std::string results_markdown(const std::vector<Results>& results, const MarkdownOptions& options) {
  if (results.empty()) throw Error("results table: no results to tabulate");
  if (options.layout == TableLayout::kSplitActions || options.layout == TableLayout::kSplits ||
      options.layout == TableLayout::kPaperTotalCapture)
    for (const auto& r : results)
      if (metric_of(r, options.metric).per_split.empty())
        throw Error("results table: '" + r.name +
                    "' has no seen/unseen split; summarise it with "
                    "the set of seen (training) subjects");
  std::set<std::string> left_out;
  const auto columns = columns_for(results, options, &left_out);
  bool flagged = false, without_interval = false;
  auto number = [&](double value) {
    char text[32];
    std::snprintf(text, sizeof text, "%.*f", options.decimals, value);
    return std::string(text);
  };
  std::vector<std::vector<std::string>> grid;  // grid[method][column]
  for (const auto& r : results) {
    const MetricBreakdown& breakdown = metric_of(r, options.metric);
    std::vector<std::string> cells;
    for (const auto& column : columns) {
      const auto stat = column.value(breakdown);
      if (!stat || stat->count == 0) {
        cells.push_back(stat && stat->non_finite ? "n/a*" : "-");
        flagged = flagged || (stat && stat->non_finite);
        continue;
      }
      std::string cell = number(stat->mean) + (stat->non_finite ? "*" : "");
      flagged = flagged || stat->non_finite;
      if (options.interval > 0) {
        const auto interval = bootstrap_interval(column.sequences(breakdown), options.interval,
                                                 options.resamples, options.seed);
        if (interval) {
          cell += " [" + number(interval->low) + ", " + number(interval->high) + "]";
        } else {
          without_interval = true;
        }
      }
      cells.push_back(cell);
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
  std::string notes;
  if (flagged)
    notes +=
        "\\* some predictions in this group were non-finite; they are left out of the mean "
        "and counted in `non_finite` in the JSON results.\n";
  if (options.interval > 0)
    notes += fmt::format(
        "[low, high]: {:g}% bootstrap interval of the mean over sequences (subject x action, "
        "each weighted by its frames; {} resamples, seed {}){}.\n",
        options.interval * 100.0, options.resamples, options.seed,
        without_interval ? "; a mean without one comes from a single sequence, or from a results "
                           "file without per-sequence breakdowns"
                         : "");
  if (!left_out.empty()) {
    std::string names;
    for (const auto& action : left_out) names += (names.empty() ? "" : ", ") + action;
    notes +=
        "Actions in the results that the paper's table has no column for (in Mean only): " + names +
        ".\n";
  }
  if (!notes.empty()) out += "\n" + notes;
  return out;
}

}  // namespace mvpose::eval
