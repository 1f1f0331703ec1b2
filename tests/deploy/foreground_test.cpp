// The background a static camera sees and the box of what differs from it, on images drawn here.

#include "deploy/foreground.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace mvpose::deploy {
namespace {

// A textured background (seeded noise), 200x160.
cv::Mat background_texture() {
  cv::Mat image(160, 200, CV_8UC3);
  cv::RNG rng(7);
  rng.fill(image, cv::RNG::UNIFORM, 0, 200);
  return image;
}

// The background with a white "person" of 30x60 pixels at column `x`, in two parts (body and
// legs) 4 pixels apart, as a limb that matches the background splits a person.
cv::Mat with_person(const cv::Mat& background, int x) {
  cv::Mat image = background.clone();
  cv::rectangle(image, cv::Rect(x, 40, 30, 34), cv::Scalar::all(255), cv::FILLED);
  cv::rectangle(image, cv::Rect(x, 78, 30, 22), cv::Scalar::all(255), cv::FILLED);
  return image;
}

// Each side of `box` within `tolerance` pixels of the expected one.
void expect_box_near(const data::Box& box, const data::Box& expected, double tolerance) {
  EXPECT_NEAR(box.top, expected.top, tolerance);
  EXPECT_NEAR(box.left, expected.left, tolerance);
  EXPECT_NEAR(box.bottom, expected.bottom, tolerance);
  EXPECT_NEAR(box.right, expected.right, tolerance);
}

TEST(Foreground, TheMedianOfFramesOfAWalkingPersonIsTheBackground) {
  const cv::Mat background = background_texture();
  std::vector<cv::Mat> frames;
  for (int i = 0; i < 5; ++i) frames.push_back(with_person(background, 10 + 35 * i));
  const cv::Mat median = median_background(frames);
  EXPECT_EQ(cv::norm(median, background, cv::NORM_INF), 0.0);
}

TEST(Foreground, TheBoxHoldsThePersonsPartsAndNotTheSpecks) {
  const cv::Mat background = background_texture();
  cv::Mat image = with_person(background, 60);
  // A speck of two pixels elsewhere: noise, not a person.
  cv::rectangle(image, cv::Rect(170, 10, 2, 1), cv::Scalar::all(255), cv::FILLED);
  const data::Box box = foreground_box(image, background);
  EXPECT_EQ(box.top, 40);
  EXPECT_EQ(box.left, 60);
  EXPECT_EQ(box.bottom, 99);
  EXPECT_EQ(box.right, 89);
  EXPECT_TRUE(foreground_box(background, background).empty());
  // At five times the size the regions are found at a third of it: the box within the pixels
  // that scaling loses.
  cv::Mat large_image, large_background;
  cv::resize(image, large_image, cv::Size(), 5, 5, cv::INTER_NEAREST);
  cv::resize(background, large_background, cv::Size(), 5, 5, cv::INTER_NEAREST);
  expect_box_near(foreground_box(large_image, large_background), {200, 300, 499, 449}, 4);
  // At a coarser working size, as sequence prediction finds every frame's: within its pixels.
  ForegroundOptions coarser;
  coarser.max_side = 160;
  expect_box_near(foreground_box(large_image, large_background, coarser), {200, 300, 499, 449}, 8);
  ForegroundOptions too_coarse;
  too_coarse.max_side = 8;
  EXPECT_THROW(foreground_box(image, background, too_coarse), Error);
}

}  // namespace
}  // namespace mvpose::deploy
