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
  const auto projections = projection_tensor(rig.cameras).unsqueeze(0);
  torch::Tensor world = torch::empty({n, 3}, torch::kFloat64);
  for (int64_t begin = 0; begin < n; begin += options.points_per_solve) {
    const int64_t count = std::min(options.points_per_solve, n - begin);
    const auto chunk_points = points.narrow(0, begin, count);
    const auto chunk_confidences = confidences.narrow(0, begin, count);
    const auto chunk_projections = projections.expand({count, views, 3, 4});
    world.narrow(0, begin, count)
        .copy_(
            dlt(options.method, chunk_points, chunk_projections, chunk_confidences, options.dlt));
  }
  const auto view_counts = (confidences > 0).sum(1).to(torch::kInt64);
  auto x = world.accessor<double, 2>();
  auto counts = view_counts.accessor<int64_t, 1>();

  std::vector<TriangulatedPoint> out;
  out.reserve(slots.size());
  int64_t underdetermined = 0, failed = 0;
  std::string first_failed;
  for (const auto& [key, i] : slots) {
    TriangulatedPoint point;
    point.frame = key.first;
    point.joint = key.second;
    point.views = static_cast<int>(counts[i]);
    if (point.views >= 2) {
      point.world = Eigen::Vector3d(x[i][0], x[i][1], x[i][2]);
      if (!point.world.allFinite()) {
        point.world.setConstant(std::numeric_limits<double>::quiet_NaN());
        if (failed++ == 0) first_failed = fmt::format("frame {}, joint {}", key.first, key.second);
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
  return out;
}

void write_points_csv(const std::string& path, const std::vector<TriangulatedPoint>& points) {
  core::write_file_atomic(path, [&](std::ostream& out) {
    out << "frame,joint,x,y,z,views\n";
    // fmt's shortest round-trip form: exact in float64, and `nan` for missing points.
    for (const auto& p : points)
      out << fmt::format("{},{},{},{},{},{}\n", p.frame, p.joint, p.world.x(), p.world.y(),
                         p.world.z(), p.views);
  });
}

}  // namespace mvpose::geometry
