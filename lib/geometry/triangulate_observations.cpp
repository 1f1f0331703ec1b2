#include "geometry/triangulate_observations.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

#include "core/error.h"
#include "core/io.h"
#include "core/options.h"
#include "geometry/camera_tensors.h"

namespace mvpose::geometry {

std::string SourceLine::str() const {
  const std::string name = file ? *file : std::string("(observation)");
  return line > 0 ? name + ":" + std::to_string(line) : name;
}

std::vector<Observation> read_observations_csv(const std::string& path, const Rig& rig) {
  const auto table = core::CsvTable::read(path, {"frame", "joint", "camera", "u", "v"});
  const bool has_confidence = table.has_column("confidence");
  const auto file = std::make_shared<const std::string>(path);
  std::vector<Observation> observations;
  observations.reserve(table.rows());
  for (size_t row = 0; row < table.rows(); ++row) {
    Observation o;
    o.where = SourceLine(file, static_cast<int64_t>(table.line(row)));
    o.frame = table.integer(row, "frame");
    o.joint = table.integer(row, "joint");
    try {
      o.camera = rig.index_of(table.text(row, "camera"));
    } catch (const Error& e) {
      throw Error(o.where.str() + ": " + e.what());
    }
    o.pixel = Eigen::Vector2d(table.number(row, "u"), table.number(row, "v"));
    if (has_confidence) o.confidence = table.number(row, "confidence");
    if (!o.pixel.allFinite() || !std::isfinite(o.confidence))
      throw Error(o.where.str() + ": u, v and confidence must be finite numbers");
    if (o.confidence < 0.0)
      throw Error(o.where.str() + ": confidence must be >= 0 (0 leaves the view out)");
    observations.push_back(std::move(o));
  }
  return observations;
}

namespace {

// Two cameras at one centre see every point along the same ray: a point seen by them alone has
// no depth. Said once per pair, before the points that need it come out NaN.
void warn_about_shared_centres(const Rig& rig) {
  std::vector<Eigen::Vector3d> centres;
  for (const auto& camera : rig.cameras) centres.push_back(camera.centre());
  for (size_t a = 0; a < centres.size(); ++a)
    for (size_t b = a + 1; b < centres.size(); ++b) {
      const double scale = std::max({centres[a].norm(), centres[b].norm(), 1.0});
      if ((centres[a] - centres[b]).norm() <= 1e-9 * scale)
        spdlog::warn(
            "cameras '{}' and '{}' share their centre: a point seen by these two alone "
            "cannot be triangulated",
            rig.cameras[a].name, rig.cameras[b].name);
    }
}

// The observed (distorted) pixel of each (point, view) that has one, row-major [n * views]; NaN
// where the view did not observe the point.
std::vector<Eigen::Vector2d> observed_pixels(const std::vector<const Observation*>& seen, int64_t n,
                                             int64_t views) {
  std::vector<Eigen::Vector2d> pixels(static_cast<size_t>(n * views),
                                      Eigen::Vector2d::Constant(std::nan("")));
  for (size_t k = 0; k < seen.size(); ++k)
    if (seen[k]) pixels[k] = seen[k]->pixel;
  return pixels;
}

// [R, V]: the distance in pixels between the observed pixel of (row, view) and the row's world
// point reprojected through the view's camera with its distortion, where `evaluate` [R, V] is
// true; NaN elsewhere. `point_of_row` maps a row to the point whose observations it uses
// (identity when empty).
Eigen::MatrixXd reprojection_errors(const Rig& rig, const std::vector<Eigen::Vector2d>& observed,
                                    const torch::Tensor& world, const torch::Tensor& evaluate,
                                    const std::vector<int64_t>& point_of_row = {}) {
  const int64_t rows = world.size(0), views = static_cast<int64_t>(rig.cameras.size());
  Eigen::MatrixXd errors = Eigen::MatrixXd::Constant(rows, views, std::nan(""));
  const auto x = world.accessor<double, 2>();
  const auto e = evaluate.accessor<bool, 2>();
  for (int64_t v = 0; v < views; ++v) {
    std::vector<int64_t> chosen;
    for (int64_t r = 0; r < rows; ++r)
      if (e[r][v]) chosen.push_back(r);
    Eigen::Matrix3Xd points(3, static_cast<Eigen::Index>(chosen.size()));
    for (size_t k = 0; k < chosen.size(); ++k)
      points.col(static_cast<Eigen::Index>(k)) << x[chosen[k]][0], x[chosen[k]][1], x[chosen[k]][2];
    const Eigen::Matrix2Xd pixels = rig.cameras[static_cast<size_t>(v)].project(points);
    for (size_t k = 0; k < chosen.size(); ++k) {
      const int64_t r = chosen[k], i = point_of_row.empty() ? r : point_of_row[r];
      errors(r, v) =
          (pixels.col(static_cast<Eigen::Index>(k)) - observed[static_cast<size_t>(i * views + v)])
              .norm();
    }
  }
  return errors;
}

// RANSAC over views, exhaustive since a point has few views: for every point seen in 3 or more
// views, each pair of its views is a hypothesis, triangulated by `solve`; its inliers are the
// views whose reprojection error is below `threshold` pixels. The hypothesis with the most
// inliers wins (on a tie, the smaller sum of their errors). Returns [n, V] bool: the views kept
// (every view of a point with fewer than 3, or whose hypotheses all failed).
template <typename Solve>
torch::Tensor ransac_views(const Rig& rig, const std::vector<Eigen::Vector2d>& observed,
                           const torch::Tensor& points, const torch::Tensor& confidences,
                           double threshold, const Solve& solve) {
  const int64_t n = points.size(0), views = points.size(1);
  const auto has = confidences > 0;
  const auto h = has.accessor<bool, 2>();
  const auto c = confidences.accessor<double, 2>();
  torch::Tensor kept = has.clone();
  auto k = kept.accessor<bool, 2>();
  // Hypotheses are gathered point by point and solved in chunks of about kRowsPerChunk, so that
  // memory stays bounded however many views and points there are (31 views give 465 pairs).
  constexpr size_t kRowsPerChunk = 1 << 14;
  std::vector<int64_t> point_of_row;
  std::vector<std::pair<int64_t, int64_t>> pair_of_row;
  const auto decide = [&] {
    if (point_of_row.empty()) return;
    const int64_t rows = static_cast<int64_t>(point_of_row.size());
    const auto index = torch::tensor(point_of_row, torch::kInt64);
    torch::Tensor row_weights = torch::zeros({rows, views}, torch::kFloat64);
    auto weight = row_weights.accessor<double, 2>();
    for (int64_t r = 0; r < rows; ++r)
      for (const int64_t v : {pair_of_row[r].first, pair_of_row[r].second})
        weight[r][v] = c[point_of_row[r]][v];
    const torch::Tensor hypotheses = solve(points.index_select(0, index), row_weights);
    const Eigen::MatrixXd errors =
        reprojection_errors(rig, observed, hypotheses, has.index_select(0, index), point_of_row);
    // Per point of the chunk: the row with the most inliers (then the smallest inlier error).
    std::map<int64_t, std::pair<int, double>> best_score;
    std::map<int64_t, int64_t> best_row;
    for (int64_t r = 0; r < rows; ++r) {
      int inliers = 0;
      double error = 0;
      for (int64_t v = 0; v < views; ++v)
        if (errors(r, v) < threshold) ++inliers, error += errors(r, v);  // NaN is never one
      const int64_t i = point_of_row[r];
      const auto score = best_score.find(i);
      if (inliers >= 2 && (score == best_score.end() || inliers > score->second.first ||
                           (inliers == score->second.first && error < score->second.second))) {
        best_score[i] = {inliers, error};
        best_row[i] = r;
      }
    }
    for (const auto& [i, r] : best_row)
      for (int64_t v = 0; v < views; ++v) k[i][v] = errors(r, v) < threshold;
    point_of_row.clear();
    pair_of_row.clear();
  };
  for (int64_t i = 0; i < n; ++i) {
    std::vector<int64_t> own;
    for (int64_t v = 0; v < views; ++v)
      if (h[i][v]) own.push_back(v);
    if (own.size() < 3) continue;
    for (size_t a = 0; a < own.size(); ++a)
      for (size_t b = a + 1; b < own.size(); ++b) {
        point_of_row.push_back(i);
        pair_of_row.emplace_back(own[a], own[b]);
      }
    if (point_of_row.size() >= kRowsPerChunk) decide();
  }
  decide();
  return kept;
}

}  // namespace

std::vector<TriangulatedPoint> triangulate_observations(
    const Rig& rig, const std::vector<Observation>& observations,
    const TriangulateOptions& options) {
  core::check_options(options.dlt, "dlt");
  for (const auto& camera : rig.cameras) camera.check();
  warn_about_shared_centres(rig);
  // One slot per (frame, joint); the map keeps them sorted by frame, then joint.
  std::map<std::pair<int64_t, int64_t>, int64_t> slots;
  for (const auto& o : observations) slots.emplace(std::make_pair(o.frame, o.joint), 0);
  int64_t next = 0;
  for (auto& slot : slots) slot.second = next++;

  const int64_t n = static_cast<int64_t>(slots.size());
  const int64_t views = static_cast<int64_t>(rig.cameras.size());
  auto points = torch::zeros({n, views, 2}, torch::kFloat64);
  auto confidences = torch::zeros({n, views}, torch::kFloat64);
  auto p = points.accessor<double, 3>();
  auto w = confidences.accessor<double, 2>();
  std::vector<const Observation*> seen(static_cast<size_t>(n * views), nullptr);
  for (const auto& o : observations) {
    if (o.camera >= rig.cameras.size())
      throw Error(o.where.str() + ": camera index " + std::to_string(o.camera) +
                  " is not in the rig");
    const int64_t i = slots.at({o.frame, o.joint});
    const int64_t v = static_cast<int64_t>(o.camera);
    const Observation*& first = seen[static_cast<size_t>(i * views + v)];
    if (first)
      throw Error(o.where.str() + ": camera '" + rig.cameras[o.camera].name + "' observes frame " +
                  std::to_string(o.frame) + ", joint " + std::to_string(o.joint) +
                  " a second time (first at " + first->where.str() + ")");
    first = &o;
    // A view with confidence 0 is left out, so its pixel need not be undistortable.
    if (o.confidence <= 0.0) continue;
    Eigen::Vector2d undistorted;
    try {
      undistorted = rig.cameras[o.camera].undistort_pixels(o.pixel);
    } catch (const Error& e) {
      throw Error(o.where.str() + ": " + e.what());
    }
    p[i][v][0] = undistorted.x();
    p[i][v][1] = undistorted.y();
    w[i][v] = o.confidence;
  }

  if (options.points_per_solve < 1)
    throw Error("points_per_solve must be positive, got " +
                std::to_string(options.points_per_solve));
  if (!(options.ransac_threshold_px >= 0))
    throw Error("the RANSAC threshold must be >= 0 pixels (0: no RANSAC)");
  const auto projections = projection_tensor(rig.cameras).unsqueeze(0);
  // Every row of `rows_points` / `rows_weights` ([R, V, 2] / [R, V]) solved, in chunks.
  const auto solve = [&](const torch::Tensor& rows_points, const torch::Tensor& rows_weights) {
    const int64_t rows = rows_points.size(0);
    torch::Tensor world = torch::empty({rows, 3}, torch::kFloat64);
    for (int64_t begin = 0; begin < rows; begin += options.points_per_solve) {
      const int64_t count = std::min(options.points_per_solve, rows - begin);
      world.narrow(0, begin, count)
          .copy_(dlt(options.method, rows_points.narrow(0, begin, count),
                     projections.expand({count, views, 3, 4}), rows_weights.narrow(0, begin, count),
                     options.dlt));
    }
    return world;
  };
  torch::Tensor world = solve(points, confidences);
  if (options.ransac_threshold_px > 0) {
    const auto kept = ransac_views(rig, observed_pixels(seen, n, views), points, confidences,
                                   options.ransac_threshold_px, solve);
    confidences = confidences * kept.to(torch::kFloat64);
    world = solve(points, confidences);
  }
  const auto used = confidences > 0;
  const auto view_counts = used.sum(1).to(torch::kInt64);
  auto x = world.accessor<double, 2>();
  auto counts = view_counts.accessor<int64_t, 1>();
  auto use = used.accessor<bool, 2>();
  const Eigen::MatrixXd errors =
      reprojection_errors(rig, observed_pixels(seen, n, views), world, used);

  std::vector<TriangulatedPoint> out;
  out.reserve(slots.size());
  int64_t underdetermined = 0, failed = 0, behind = 0;
  std::string first_failed, first_behind;
  for (const auto& [key, i] : slots) {
    TriangulatedPoint point;
    point.frame = key.first;
    point.joint = key.second;
    point.views = static_cast<int>(counts[i]);
    for (int64_t v = 0; v < views; ++v)
      if (use[i][v]) point.cameras.push_back(static_cast<size_t>(v));
    if (point.views >= 2) {
      point.world = Eigen::Vector3d(x[i][0], x[i][1], x[i][2]);
      // The DLT meets the views' lines, not their rays: observations that disagree (an outlier,
      // a swapped joint) can put the solution behind a camera that saw the point, where it
      // cannot be.
      const auto in_front = [&](size_t v) {
        return rig.cameras[v].cam_from_world(point.world).z() > 0.0;
      };
      if (!point.world.allFinite()) {
        point.world.setConstant(std::numeric_limits<double>::quiet_NaN());
        if (failed++ == 0) first_failed = fmt::format("frame {}, joint {}", key.first, key.second);
      } else if (!std::all_of(point.cameras.begin(), point.cameras.end(), in_front)) {
        point.world.setConstant(std::numeric_limits<double>::quiet_NaN());
        if (behind++ == 0) first_behind = fmt::format("frame {}, joint {}", key.first, key.second);
      } else {
        double sum = 0;
        for (const size_t v : point.cameras) sum += errors(i, static_cast<int64_t>(v));
        point.reprojection_px = sum / static_cast<double>(point.cameras.size());
      }
    } else {
      point.world.setConstant(std::numeric_limits<double>::quiet_NaN());
      ++underdetermined;
    }
    out.push_back(point);
  }
  if (underdetermined > 0)
    spdlog::warn("{} of {} points have fewer than 2 views with positive confidence: written as NaN",
                 underdetermined, n);
  if (failed > 0)
    spdlog::warn(
        "{} of {} points seen in 2 or more views have no finite solution (first: {}): "
        "their views' centres coincide, the point lies at infinity, or the rig's or the "
        "pixels' values overflow double precision; written as NaN",
        failed, n, first_failed);
  if (behind > 0)
    spdlog::warn(
        "{} of {} points seen in 2 or more views are solved behind a camera that saw them "
        "(first: {}): their views' observations disagree; written as NaN",
        behind, n, first_behind);
  return out;
}

void write_points_csv(const std::string& path, const std::vector<TriangulatedPoint>& points,
                      const Rig& rig) {
  core::write_file_atomic(path, [&](std::ostream& out) {
    out << "frame,joint,x,y,z,views,reprojection_px,cameras\n";
    // fmt's shortest round-trip form: exact in float64, and `nan` for missing points.
    for (const auto& p : points) {
      std::string names;
      for (const size_t c : p.cameras) names += (names.empty() ? "" : ";") + rig.cameras[c].name;
      out << fmt::format("{},{},{},{},{},{},{},{}\n", p.frame, p.joint, p.world.x(), p.world.y(),
                         p.world.z(), p.views, p.reprojection_px, core::csv_field(names));
    }
  });
}

}  // namespace mvpose::geometry
