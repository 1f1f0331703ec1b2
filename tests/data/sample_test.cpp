#include "data/sample.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace mvpose::data {
namespace {

Sample sample_of(int views, int size, int joints, int frame) {
  Sample s;
  s.images = torch::full({views, 3, size, size}, float(frame));
  s.K = torch::eye(3).repeat({views, 1, 1});
  s.R = torch::eye(3).repeat({views, 1, 1});
  s.t = torch::zeros({views, 3});
  s.proj = torch::zeros({views, 3, 4});
  s.joints_2d = torch::zeros({views, joints, 2});
  s.joints_3d = torch::zeros({joints, 3});
  s.valid = torch::ones({views}, torch::kBool);
  s.joints_visible = torch::full({views, joints}, kJointVisible, torch::kInt8);
  s.id = {"test", "S1", "Walk", 1, frame, {}};
  return s;
}

TEST(Collate, StacksWithALeadingBatchDimensionInOrder) {
  const Batch b = collate({sample_of(4, 8, 17, 0), sample_of(4, 8, 17, 1)});
  EXPECT_EQ(b.images.sizes(), (torch::IntArrayRef{2, 4, 3, 8, 8}));
  EXPECT_EQ(b.proj.sizes(), (torch::IntArrayRef{2, 4, 3, 4}));
  EXPECT_EQ(b.t.sizes(), (torch::IntArrayRef{2, 4, 3}));
  EXPECT_EQ(b.joints_3d.sizes(), (torch::IntArrayRef{2, 17, 3}));
  EXPECT_EQ(b.images[1].max().item<float>(), 1.0f);
  EXPECT_EQ(b.ids[1].frame, 1);
}

TEST(Collate, DifferentViewCountsAreAnError) {
  try {
    collate({sample_of(4, 8, 17, 0), sample_of(3, 8, 17, 1)});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("test:S1/Walk-1/frame 000001 has 3 views"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace mvpose::data
