// `mvpose prepare totalcapture`: frames out of TotalCapture's videos, in the layout its loader
// reads (lib/data/totalcapture_dataset.h).

#include <spdlog/spdlog.h>

#include "command.h"
#include "commands.h"
#include "data/totalcapture_dataset.h"

namespace mvpose::apps {
namespace {

struct PrepareTotalCaptureArgs {
  std::string videos;
  std::string out;
  int stride = 1;
};

}  // namespace

void setup_prepare_totalcapture(CLI::App& prepare) {
  auto args = std::make_shared<PrepareTotalCaptureArgs>();
  auto* command = prepare.add_subcommand(
      "totalcapture", "Extract TotalCapture video frames to <out>/frames/<subject>/<seq>/cam<k>/");
  command->add_option("--videos", args->videos, "folder with TC_<S>_<seq>_cam<k>.mp4 videos")
      ->required();
  command->add_option("--out", args->out, "dataset root to write frames/ into")->required();
  command->add_option("--stride", args->stride, "keep every stride-th frame")
      ->capture_default_str();
  command->callback([args] {
    const auto done = data::extract_totalcapture_frames(args->videos, args->out, args->stride);
    spdlog::info("extracted {} frames from {} videos into {}/frames", done.frames, done.videos,
                 args->out);
  });
}

}  // namespace mvpose::apps
