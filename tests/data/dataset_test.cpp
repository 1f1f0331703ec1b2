#include "data/dataset.h"

#include <gtest/gtest.h>

#include "../test_support.h"
#include "core/error.h"
#include "core/options.h"

namespace mvpose::data {
namespace {

TEST(DatasetNames, ActionsSplitIntoNameAndTrial) {
  EXPECT_EQ(split_action_trial("Directions-1"), (std::pair<std::string, int>{"Directions", 1}));
  EXPECT_EQ(split_action_trial("acting3"), (std::pair<std::string, int>{"acting", 3}));
  EXPECT_EQ(split_action_trial("Walk"), (std::pair<std::string, int>{"Walk", 0}));
}

TEST(DatasetNames, SelectionByActionOrByTrial) {
  EXPECT_TRUE(action_selected({}, "Walking-1"));
  EXPECT_TRUE(action_selected({"Walking"}, "Walking-2"));
  EXPECT_TRUE(action_selected({"Walking-2"}, "Walking-2"));
  EXPECT_FALSE(action_selected({"Walking-1"}, "Walking-2"));
  EXPECT_FALSE(action_selected({"Walk"}, "WalkDog-1"));
}

TEST(DatasetOptions, ComeFromTheConfigAndAreChecked) {
  core::Schema schema;
  core::declare_options<data::DatasetOptions>(schema, "data");
  const auto o = core::read_options<data::DatasetOptions>(
      core::Config::resolve(
          schema, "",
          {"data.root=/x", "data.format=totalcapture", "data.cameras=['1','3']", "data.stride=64"}),
      "data");
  EXPECT_EQ(o.format, DatasetFormat::kTotalCapture);
  EXPECT_EQ(o.cameras, (std::vector<std::string>{"1", "3"}));
  EXPECT_EQ(o.stride, 64);
  EXPECT_TRUE(o.drop_damaged);
  EXPECT_FALSE(o.undistorted_images);
  EXPECT_THROW(core::read_options<data::DatasetOptions>(
                   core::Config::resolve(schema, "", {"data.root=/x", "data.stride=0"}), "data"),
               Error);
  EXPECT_THROW(core::read_options<data::DatasetOptions>(core::Config::resolve(schema), "data"),
               Error);  // no root
}

TEST(DatasetOptions, ThePlainFormatIsReadUnderItsOldNameTooAndErrorsNameTheKey) {
  core::Schema schema;
  core::declare_options<data::DatasetOptions>(schema, "data");
  EXPECT_EQ(core::Config::resolve(schema).get_string("data.format"), "plain");
  const auto old_name = core::read_options<data::DatasetOptions>(
      core::Config::resolve(schema, "", {"data.root=/x", "data.format=h36m"}), "data");
  EXPECT_EQ(old_name.format, DatasetFormat::kPlain);
  const std::string stride = mvpose::testing::error_of([&] {
    core::read_options<data::DatasetOptions>(
        core::Config::resolve(schema, "", {"data.root=/x", "data.stride=0"}), "data");
  });
  EXPECT_EQ(stride, "data.stride must be >= 1, got 0");
  EXPECT_NE(mvpose::testing::error_of([&] {
              core::Config::resolve(schema, "", {"data.format=coco"});
            }).find("plain|h36m|totalcapture"),
            std::string::npos);
}

}  // namespace
}  // namespace mvpose::data
