#include "data/dataset.h"

#include <gtest/gtest.h>

#include "core/error.h"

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
  declare_dataset_options(schema, "data");
  const auto o = dataset_options_from(
      core::Config::resolve(
          schema, "",
          {"data.root=/x", "data.format=totalcapture", "data.cameras=['1','3']", "data.stride=64"}),
      "data");
  EXPECT_EQ(o.format, "totalcapture");
  EXPECT_EQ(o.cameras, (std::vector<std::string>{"1", "3"}));
  EXPECT_EQ(o.stride, 64);
  EXPECT_TRUE(o.drop_damaged);
  EXPECT_FALSE(o.undistorted_images);
  EXPECT_THROW(dataset_options_from(
                   core::Config::resolve(schema, "", {"data.root=/x", "data.stride=0"}), "data"),
               Error);
  EXPECT_THROW(dataset_options_from(core::Config::resolve(schema), "data"), Error);  // no root
}

}  // namespace
}  // namespace mvpose::data
