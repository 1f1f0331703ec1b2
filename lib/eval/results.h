#pragma once

// Evaluation results shaped like the paper's tables: per-sample errors are accumulated with the
// sample's ids, then summarised per action, per subject, seen vs unseen subjects, per camera, and
// overall; written as JSON and as markdown tables (several named results merged into one table,
// one row per method, as in Tables 1-3 of Remelli et al. 2020).
//
// Means are over samples (frames) for 3D errors and over (sample, view) pairs for 2D errors; the
// trials of an action are one action. A non-finite error (a failed prediction) is never part of a
// mean: it is counted apart, in `non_finite`, shown in JSON and flagged in markdown.

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/enum_names.h"
#include "data/sample_id.h"
#include "eval/metrics.h"

namespace mvpose::eval {

/// The errors of one sample; std::nullopt where nothing was measured (an invalid view).
struct SampleErrors {
  /// 3D-MPJPE, world millimetres.
  std::optional<double> mpjpe;
  /// Root-relative 3D-MPJPE, millimetres.
  std::optional<double> mpjpe_root_relative;
  /// 2D-MPJPE of each view, crop pixels (empty when not measured).
  std::vector<std::optional<double>> mpjpe_2d;
  /// The same over the joints seen in each view, and over those hidden in it (by a nearer surface
  /// or outside the image); std::nullopt for a view without such joints, empty when the dataset
  /// has no visibility labels.
  std::vector<std::optional<double>> mpjpe_2d_visible, mpjpe_2d_hidden;
  /// P-MPJPE and N-MPJPE (mm), PCK3D at 150 mm and its AUC over 0-150 mm (%), metrics.h.
  std::optional<double> mpjpe_procrustes, mpjpe_scaled, pck3d, auc3d;
};

/// The errors of a batch of B samples over V views and J joints (metrics.h); an undefined
/// `mean` leaves that metric out.
struct BatchErrors {
  PoseErrors mpjpe;                ///< [B] world mm
  PoseErrors mpjpe_root_relative;  ///< [B] mm
  PoseErrors mpjpe_2d;             ///< [B, V] crop pixels
  /// [B, V] over the joints seen in each view / hidden in it; undefined when the batch has no
  /// visibility labels.
  PoseErrors mpjpe_2d_visible, mpjpe_2d_hidden;
  /// [B] P-MPJPE, N-MPJPE (mm), PCK3D at 150 mm and AUC (%).
  PoseErrors mpjpe_procrustes, mpjpe_scaled, pck3d, auc3d;
  /// [B, V, J] crop pixels: each joint's 2D error in each view (invalid views included).
  torch::Tensor joint_errors_2d;
  /// [B, J] world mm: each joint's 3D error.
  torch::Tensor joint_errors_3d;
};

struct ErrorStat {
  /// Mean of the finite errors (NaN when there is none).
  double mean = 0.0;
  /// Number of finite errors in the mean.
  int64_t count = 0;
  /// Number of non-finite errors left out of the mean.
  int64_t non_finite = 0;
};

/// A running mean of errors: finite ones summed, non-finite ones counted apart.
struct ErrorSum {
  double sum = 0.0;
  int64_t count = 0;
  int64_t non_finite = 0;

  void add(double value);
  void add(const ErrorSum& other);
  /// No finite error: the mean is undefined (NaN, null in JSON), never a perfect 0.
  ErrorStat stat() const;
};

/// One metric broken down by group.
struct MetricBreakdown {
  ErrorStat overall;
  std::map<std::string, ErrorStat> per_action;
  std::map<std::string, ErrorStat> per_subject;
  /// "<subject>/<action>" -> stat: one entry per sequence, the unit a bootstrap over the test set
  /// resamples (frames of one sequence are not independent).
  std::map<std::string, ErrorStat> per_sequence;
  /// "seen" and "unseen" (subjects), when a set of seen subjects was given.
  std::map<std::string, ErrorStat> per_split;
  /// split -> action -> stat, for the TotalCapture tables.
  std::map<std::string, std::map<std::string, ErrorStat>> per_split_action;
  /// Camera name -> stat (2D errors only, one entry per view).
  std::map<std::string, ErrorStat> per_camera;
  /// Joint name -> stat (2D errors only): that joint's error over every view it was measured in
  /// (for the visible / hidden metrics: every view that sees / hides it). Comparing one joint
  /// seen and hidden keeps apart what the overall means mix: which joints tend to be hidden.
  std::map<std::string, ErrorStat> per_joint;
  /// The sequences behind per_split, per_camera and per_joint (split, camera or joint ->
  /// "<subject>/<action>" -> stat): what the tables' bootstrap intervals resample (bootstrap.h).
  /// Empty in results files written before they existed.
  using SequenceGroups = std::map<std::string, std::map<std::string, ErrorStat>>;
  SequenceGroups per_split_sequence, per_camera_sequence, per_joint_sequence;
};

/// A summary of one method's evaluation.
struct Results {
  /// The method's name, the row title in merged tables ("canonical fusion").
  std::string name;
  int64_t samples = 0;
  MetricBreakdown mpjpe;
  MetricBreakdown mpjpe_root_relative;
  MetricBreakdown mpjpe_2d;
  /// 2D-MPJPE over the joints seen in a view and over those hidden in it (their counts are 0
  /// when the dataset has no visibility labels).
  MetricBreakdown mpjpe_2d_visible, mpjpe_2d_hidden;
  /// P-MPJPE, N-MPJPE (mm), PCK3D at 150 mm and AUC over 0-150 mm (%): metrics.h. Absent from
  /// results files written before they existed (their counts are then 0).
  MetricBreakdown mpjpe_procrustes, mpjpe_scaled, pck3d, auc3d;
};

class ResultsAccumulator {
 public:
  void add(const data::SampleId& info, const SampleErrors& errors);

  // A batch of B samples, from losses.h (an undefined `mean` skips that metric):
  // mpjpe, root_relative: [B]; mpjpe_2d and its visible / hidden parts: [B, V];
  // infos.size() == B, cameras.size() == V.
  void add_batch(const std::vector<data::SampleId>& infos, const PoseErrors& mpjpe,
                 const PoseErrors& root_relative, const PoseErrors& mpjpe_2d,
                 const PoseErrors& mpjpe_2d_visible = {}, const PoseErrors& mpjpe_2d_hidden = {});

  /// Every metric of `errors` (add_batch above, add_joint_errors below with the batch's
  /// validity and visibility, and the per-joint 3D errors into mpjpe.per_joint).
  void add_batch(const std::vector<data::SampleId>& infos, const BatchErrors& errors,
                 const torch::Tensor& view_valid, const torch::Tensor& visibility,
                 const std::vector<std::string>& joint_names);

  // Per-joint 2D errors of a batch of samples `infos`: errors [B, V, J] px, measured [B, V, J]
  // bool (valid views), visibility [B, V, J] int8 (data::kJointVisible, ...; undefined: not
  // known). `joint_names` names the J joints ("joint <j>" where it is shorter).
  void add_joint_errors(const std::vector<data::SampleId>& infos, const torch::Tensor& errors,
                        const torch::Tensor& measured, const torch::Tensor& visibility,
                        const std::vector<std::string>& joint_names);

  size_t size() const { return samples_.size(); }

  /// The summary; subjects in `seen_subjects` form the "seen" split, the others "unseen" (no
  /// split when the set is empty).
  Results summarize(const std::string& name, const std::set<std::string>& seen_subjects = {}) const;

 private:
  std::vector<std::pair<data::SampleId, SampleErrors>> samples_;
  /// Running sums of add_joint_errors, per joint name and sequence: every measured view, and
  /// those that see / hide the joint.
  using JointSequenceTotals = std::map<std::string, std::map<std::string, ErrorSum>>;
  JointSequenceTotals joint_all_, joint_visible_, joint_hidden_;
  JointSequenceTotals joint_3d_;  ///< per-joint 3D errors (add_batch)
};

/// Results as a JSON object; several as {"results": [...]}. Read by any JSON parser.
std::string results_to_json(const Results& results);
std::string results_to_json(const std::vector<Results>& results);
/// Writes results_to_json atomically.
void write_results_json(const std::string& path, const std::vector<Results>& results);

enum class TableLayout {
  /// Table 1 (Human3.6M): one column per action, then Mean.
  kActions,
  /// Tables 2-3 (TotalCapture): actions of seen subjects, actions of unseen subjects, then Mean.
  kSplitActions,
  /// Seen mean, unseen mean, Mean.
  kSplits,
  /// 2D error per camera, then Mean.
  kCameras,
  /// 2D error per joint (sorted by name), then Mean.
  kJoints,
  /// The paper's Table 3 (Human3.6M): its 15 actions in its order and abbreviations (Dir. ...
  /// WalkT.), each the mean over the action's names in the results (Photo and TakingPhoto,
  /// WalkDog and WalkingDog, ...), then Mean.
  kPaperHuman36m,
  /// The paper's Tables 1 and 2 (TotalCapture, seen and unseen cameras): Walking, Freestyle,
  /// Acting of the seen subjects, the same of the unseen subjects, then Mean.
  kPaperTotalCapture,
};

constexpr core::EnumName<TableLayout> kTableLayoutNames[] = {
    {TableLayout::kActions, "actions"},
    {TableLayout::kSplitActions, "split_actions"},
    {TableLayout::kSplits, "splits"},
    {TableLayout::kCameras, "cameras"},
    {TableLayout::kJoints, "joints"},
    {TableLayout::kPaperHuman36m, "paper_h36m"},
    {TableLayout::kPaperTotalCapture, "paper_totalcapture"}};
constexpr const auto& enum_names(TableLayout) { return kTableLayoutNames; }

/// A metric of a results file; its name is its key in the file's JSON.
enum class TableMetric {
  kMpjpe,
  kMpjpeRootRelative,
  kMpjpe2d,
  kMpjpe2dVisible,
  kMpjpe2dHidden,
  kMpjpeProcrustes,
  kMpjpeScaled,
  kPck3d,
  kAuc3d
};
constexpr core::EnumName<TableMetric> kTableMetricNames[] = {
    {TableMetric::kMpjpe, "mpjpe"},
    {TableMetric::kMpjpeRootRelative, "mpjpe_root_relative"},
    {TableMetric::kMpjpe2d, "mpjpe_2d"},
    {TableMetric::kMpjpe2dVisible, "mpjpe_2d_visible"},
    {TableMetric::kMpjpe2dHidden, "mpjpe_2d_hidden"},
    {TableMetric::kMpjpeProcrustes, "mpjpe_procrustes"},
    {TableMetric::kMpjpeScaled, "mpjpe_scaled"},
    {TableMetric::kPck3d, "pck3d_150"},
    {TableMetric::kAuc3d, "auc3d"}};
constexpr const auto& enum_names(TableMetric) { return kTableMetricNames; }

/// Each metric of Results once: its table name, where it is, its unit, and whether a results file
/// may lack it (metrics added after the format was first written). The writer, the reader and the
/// tables all go through this list.
struct ResultsMetric {
  TableMetric metric;
  MetricBreakdown Results::*member;
  const char* unit;
  bool optional;
};
const std::vector<ResultsMetric>& results_metrics();

struct MarkdownOptions {
  TableLayout layout = TableLayout::kActions;
  TableMetric metric = TableMetric::kMpjpe;
  /// Column order (actions or cameras); empty: every one found in the results, sorted.
  std::vector<std::string> columns;
  /// Digits after the decimal point.
  int decimals = 1;
  /// Methods as columns and groups as rows instead (for narrow pages).
  bool transpose = false;
  /// Level of a bootstrap interval over sequences after every mean (0.95; 0: none).
  double interval = 0.0;
  /// Resamples of each interval, and the seed of every cell's draws.
  int64_t resamples = 2000;
  uint64_t seed = 1;
};

/// One markdown table of several named results, one row per method. A cell whose group had
/// non-finite errors is marked with `*` and explained under the table; a missing group is "-".
/// With options.interval, each mean is followed by its bootstrap interval over the group's
/// sequences, "[low, high]" (bootstrap.h), explained under the table.
std::string results_markdown(const std::vector<Results>& results, const MarkdownOptions& options);

}  // namespace mvpose::eval
