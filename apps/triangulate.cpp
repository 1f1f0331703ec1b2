// mvpose triangulate: 3D points from 2D observations in a calibrated rig (DLT, §3.3).

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "command.h"
#include "commands.h"
#include "core/enum_names.h"
#include "geometry/camera.h"
#include "geometry/triangulate_observations.h"

namespace mvpose::apps {
namespace {

struct TriangulateArgs {
  std::string cameras;
  std::string points;
  std::string out;
  std::string method = "sii";
  geometry::DltOptions dlt;
  double ransac_px = 0;
};

void run_triangulate(const TriangulateArgs& args) {
  const auto rig = geometry::read_rig_yaml(args.cameras);
  const auto observations = geometry::read_observations_csv(args.points, rig);
  geometry::TriangulateOptions options;
  options.method = core::parse_enum<geometry::DltMethod>(args.method, "--method");
  options.dlt = args.dlt;
  options.ransac_threshold_px = args.ransac_px;
  const auto points = geometry::triangulate_observations(rig, observations, options);
  geometry::write_points_csv(args.out, points, rig);
  spdlog::info("triangulated {} points from {} observations in {} cameras -> {}", points.size(),
               observations.size(), rig.cameras.size(), args.out);
}

}  // namespace

void setup_triangulate(CLI::App& app) {
  auto args = std::make_shared<TriangulateArgs>();
  auto* command = app.add_subcommand(
      "triangulate",
      "Triangulate 2D joint observations from a calibrated rig into 3D points (DLT)");
  command->footer(
      "Input: CSV with header frame,joint,camera,u,v[,confidence]; u, v are distorted pixels,\n"
      "camera is a name in the rig, confidence 0 leaves a view out (default 1).\n"
      "Output: CSV frame,joint,x,y,z,views,reprojection_px,cameras sorted by frame then joint, in\n"
      "the rig's world units; reprojection_px is the mean distance between the used views'\n"
      "observations and the point reprojected with distortion, cameras the views used (joined\n"
      "by ';'); points seen in fewer than 2 views are written as nan.");
  command->add_option("--cameras", args->cameras, "Rig calibration YAML")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--points", args->points, "Observations CSV")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--out", args->out, "Output CSV of 3D points")->required();
  command->add_option("--method", args->method, "DLT solver: sii (Algorithm 1) or svd")
      ->check(CLI::IsMember(core::enum_choices<geometry::DltMethod>()))
      ->capture_default_str();
  command->add_option("--iterations", args->dlt.iterations, "Shifted inverse iterations (sii)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  command->add_option("--sigma", args->dlt.sigma, "Shift added to the conditioned AᵀA (sii)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  command
      ->add_option("--ransac", args->ransac_px,
                   "RANSAC over views: threshold in pixels (0: off); points seen in 3 or more "
                   "views keep the largest set of views that agree within it")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  command->callback([args] { run_triangulate(*args); });
}

}  // namespace mvpose::apps
