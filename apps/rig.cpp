// mvpose rig import / rig show: a rig file (README, "Rig calibration files") from another tool's
// calibration, and what a rig file holds.

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "data/rig_import.h"
#include "data/totalcapture_dataset.h"
#include "geometry/camera.h"
#include "synth/rigs.h"

namespace mvpose::apps {
namespace {

namespace fs = std::filesystem;

enum class RigSource { kAnipose, kOpenCV, kPanoptic, kColmap, kH36m, kTotalCapture };
constexpr core::EnumName<RigSource> kRigSourceNames[] = {
    {RigSource::kAnipose, "anipose"},
    {RigSource::kOpenCV, "opencv"},
    {RigSource::kOpenCV, "easymocap"},
    {RigSource::kPanoptic, "panoptic"},
    {RigSource::kColmap, "colmap"},
    {RigSource::kH36m, "h36m"},
    {RigSource::kTotalCapture, "totalcapture"}};
constexpr const auto& enum_names(RigSource) { return kRigSourceNames; }

struct ImportArgs {
  std::string from;
  std::vector<std::string> inputs;
  std::string out;
  std::string unit;
  double scale = 0;
  std::vector<std::string> cameras;
  std::string type;
  std::string image_size;
  std::string subject;
};

// The two files of a two-file format: given as two paths, or as a folder holding both names.
std::pair<std::string, std::string> file_pair(const std::vector<std::string>& inputs,
                                              const std::string& first, const std::string& second,
                                              const std::string& format) {
  if (inputs.size() == 2) return {inputs[0], inputs[1]};
  if (inputs.size() == 1 && fs::is_directory(inputs[0]))
    return {(fs::path(inputs[0]) / first).string(), (fs::path(inputs[0]) / second).string()};
  throw Error("--from " + format + " takes " + first + " and " + second +
              ", or the folder holding them");
}

const std::string& one_file(const std::vector<std::string>& inputs, const std::string& format) {
  if (inputs.size() != 1) throw Error("--from " + format + " takes one file");
  return inputs[0];
}

data::LengthUnit required_unit(const ImportArgs& args, const std::string& format) {
  if (args.unit.empty())
    throw Error("--from " + format +
                ": give the unit of the file's translations with --unit mm|cm|m (the file does "
                "not state it)");
  return core::parse_enum<data::LengthUnit>(args.unit, "--unit");
}

// Formats whose unit is fixed: --unit may only repeat it.
void fixed_unit(const ImportArgs& args, const std::string& format, const std::string& unit) {
  if (!args.unit.empty() && args.unit != unit)
    throw Error("--from " + format + " files are in " + unit + ", not " + args.unit);
}

std::pair<int, int> parse_image_size(const std::string& text) {
  if (text.empty()) return {0, 0};
  const auto x = text.find('x');
  try {
    if (x != std::string::npos) {
      size_t used_w = 0, used_h = 0;
      const int w = std::stoi(text.substr(0, x), &used_w);
      const int h = std::stoi(text.substr(x + 1), &used_h);
      if (used_w == x && used_h == text.size() - x - 1 && w > 0 && h > 0) return {w, h};
    }
  } catch (const std::exception&) {
  }
  throw Error("--image-size: '" + text + "' is not WIDTHxHEIGHT (e.g. 1920x1080)");
}

// The cameras named in `names`, in that order (all when empty).
geometry::Rig select_cameras(const geometry::Rig& rig, const std::vector<std::string>& names) {
  if (names.empty()) return rig;
  geometry::Rig selected;
  selected.unit = rig.unit;
  for (const auto& name : names) selected.cameras.push_back(rig.cameras[rig.index_of(name)]);
  return selected;
}

void run_import(const ImportArgs& args) {
  const RigSource source = core::parse_enum<RigSource>(args.from, "--from");
  geometry::Rig rig;
  switch (source) {
    case RigSource::kAnipose:
      rig = data::import_anipose(one_file(args.inputs, args.from), required_unit(args, args.from));
      break;
    case RigSource::kOpenCV: {
      const auto [intri, extri] = file_pair(args.inputs, "intri.yml", "extri.yml", args.from);
      rig = data::import_opencv_intri_extri(intri, extri, required_unit(args, args.from),
                                            parse_image_size(args.image_size));
      break;
    }
    case RigSource::kPanoptic:
      fixed_unit(args, args.from, "cm");
      rig = data::import_panoptic(one_file(args.inputs, args.from), args.cameras, args.type);
      break;
    case RigSource::kColmap: {
      if (!(args.scale > 0))
        throw Error(
            "--from colmap: give --scale, the millimetres of one reconstruction unit "
            "(COLMAP's models have no metric scale)");
      if (!args.unit.empty()) throw Error("--from colmap takes --scale, not --unit");
      const auto [cameras, images] = file_pair(args.inputs, "cameras.txt", "images.txt", args.from);
      rig = data::import_colmap(cameras, images, args.scale);
      break;
    }
    case RigSource::kH36m:
      fixed_unit(args, args.from, "mm");
      if (args.subject.empty()) throw Error("--from h36m: give --subject (S1 .. S11)");
      rig = synth::h36m_rig_from_file(one_file(args.inputs, args.from), args.subject);
      rig.unit = "mm";
      break;
    case RigSource::kTotalCapture:
      fixed_unit(args, args.from, "m");
      rig = data::read_totalcapture_calibration(one_file(args.inputs, args.from));
      rig.unit = "mm";
      break;
  }
  if (source != RigSource::kPanoptic) rig = select_cameras(rig, args.cameras);
  geometry::write_rig_yaml(rig, args.out);
  spdlog::info("imported {} cameras from {} ({}) into {}", rig.cameras.size(), args.inputs.front(),
               args.from, args.out);
  std::cout << data::describe_rig(rig);
}

}  // namespace

void setup_rig(CLI::App& rig) {
  auto args = std::make_shared<ImportArgs>();
  auto* import = rig.add_subcommand(
      "import", "Write a rig file from another tool's calibration (units become millimetres)");
  import->footer(
      "Formats (README.md, \"Importing a rig from another tool\"):\n"
      "  anipose       calibration.toml of anipose / aniposelib (--unit required)\n"
      "  opencv        intri.yml and extri.yml (OpenCV FileStorage, as EasyMocap writes them;\n"
      "                alias easymocap; --unit required, --image-size when the file has none)\n"
      "  panoptic      CMU Panoptic calibration_<sequence>.json (cm); --cameras 00_03,00_06 or\n"
      "                --type hd\n"
      "  colmap        cameras.txt and images.txt of a COLMAP text model (--scale required)\n"
      "  h36m          Human3.6M camera-parameters.json (--subject)\n"
      "  totalcapture  TotalCapture calibration.cal");
  import->add_option("--from", args->from, "Source format")
      ->required()
      ->check(CLI::IsMember(core::enum_choices<RigSource>()));
  import->add_option("inputs", args->inputs, "The calibration file(s), or their folder")
      ->required()
      ->check(CLI::ExistingPath);
  import->add_option("--out", args->out, "Rig file to write")->required();
  import->add_option("--unit", args->unit, "Unit of the file's translations: mm, cm or m")
      ->check(CLI::IsMember(core::enum_choices<data::LengthUnit>()));
  import->add_option("--scale", args->scale, "colmap: millimetres per reconstruction unit");
  import->add_option("--cameras", args->cameras, "Cameras to keep, by name, in this order")
      ->delimiter(',');
  import->add_option("--type", args->type, "panoptic: camera type to keep (hd, vga, kinect-color)");
  import->add_option("--image-size", args->image_size,
                     "opencv: WIDTHxHEIGHT for cameras whose file gives no size");
  import->add_option("--subject", args->subject, "h36m: the subject's extrinsics (S1 .. S11)");
  import->callback([args] { run_import(*args);
});

auto path = std::make_shared<std::string>();
auto* show = rig.add_subcommand(
    "show",
    "Print a rig file's cameras: sizes, focal lengths, centres, baselines, and where "
    "the point the cameras look at lands in each image");
show->add_option("rig", *path, "Rig file")->required()->check(CLI::ExistingFile);
show->callback([path] { std::cout << data::describe_rig(geometry::read_rig_yaml(*path)); });
}  // namespace mvpose::apps

}  // namespace mvpose::apps
