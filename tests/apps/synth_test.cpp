#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/npy.h"

namespace {

namespace fs = std::filesystem;

int run(const std::string& arguments) {
  const std::string command = std::string(MVPOSE_CLI_PATH) + " " + arguments + " > /dev/null 2>&1";
  return std::system(command.c_str());
}

TEST(SynthCommand, GeneratesATinyDatasetFromAPresetWithOverrides) {
  const std::string out =
      (fs::temp_directory_path() / ("mvpose_synth_cli_" + std::to_string(::getpid()))).string();
  fs::remove_all(out);
  const std::string config = std::string(MVPOSE_SOURCE_DIR) + "/configs/data/small.yaml";
  ASSERT_EQ(run("synth --config " + config + " --out " + out +
                " data.train_subjects=[S1] data.test_subjects=[] data.actions=[waving]"
                " data.frames=2 data.train_frame_step=1 rig.preset=random rig.width=96 "
                "rig.height=64 rig.min_focal=100"
                " rig.max_focal=120 threads=2"),
            0);
  const auto joints = mvpose::core::read_npy(out + "/labels/joints_3d.npy");
  EXPECT_EQ(joints.shape, (std::vector<int64_t>{2, 17, 3}));
  EXPECT_TRUE(fs::exists(out + "/labels/cameras/S1.yaml"));
  // A second run onto the same folder fails and leaves it as it was.
  EXPECT_NE(run("synth --config " + config + " --out " + out + " data.frames=2"), 0);
  EXPECT_TRUE(fs::exists(out + "/labels/meta.yaml"));
  fs::remove_all(out);
}

TEST(SynthCommand, BadConfigsExitNonZero) {
  const std::string out =
      (fs::temp_directory_path() / ("mvpose_synth_cli_bad_" + std::to_string(::getpid()))).string();
  fs::remove_all(out);
  EXPECT_NE(run("synth --out " + out + " data.frames=0"), 0);
  EXPECT_NE(run("synth --out " + out + " data.framez=3"), 0);
  EXPECT_NE(run("synth --config /nonexistent.yaml --out " + out), 0);
  EXPECT_NE(run("synth data.frames=2"), 0);  // no --out
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
