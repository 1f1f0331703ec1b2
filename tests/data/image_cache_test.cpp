#include "data/image_cache.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <thread>
#include <vector>

#include "../test_support.h"
#include "core/error.h"

namespace mvpose::data {
namespace {

namespace fs = std::filesystem;

// A JPEG of `width` x `height` with a pattern that differs per image, and its decoded size.
std::string write_jpeg(const std::string& dir, const std::string& name, int width, int height) {
  cv::Mat image(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      image.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(x * 7 + width),
                                            static_cast<uchar>(y * 5), static_cast<uchar>(x + y));
  const std::string path = (fs::path(dir) / name).string();
  EXPECT_TRUE(cv::imwrite(path, image, {cv::IMWRITE_JPEG_QUALITY, 90}));
  return path;
}

int64_t pixel_bytes(int width, int height) { return int64_t{width} * height * 3; }

// The cached image against OpenCV's own decoder of the file, read apart.
void expect_same_pixels(const cv::Mat& cached, const std::string& path) {
  const cv::Mat decoded = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_EQ(cached.type(), CV_8UC3);
  ASSERT_EQ(cached.size(), decoded.size());
  EXPECT_EQ(cv::norm(cached, decoded, cv::NORM_INF), 0.0) << path;
}

TEST(ImageCache, GivesTheFilesPixelsAndKeepsWhatFitsItsBudgetFromThenOnInMemory) {
  const std::string dir = testing::empty_temp_dir("mvpose_image_cache_test", "budget");
  const std::string a = write_jpeg(dir, "a.jpg", 40, 30), b = write_jpeg(dir, "b.jpg", 24, 20),
                    c = write_jpeg(dir, "c.jpg", 32, 32);
  // Room for a and b; c comes last and does not fit.
  ImageCache cache(pixel_bytes(40, 30) + pixel_bytes(24, 20));
  for (const auto& path : {a, b, c}) expect_same_pixels(cache.get(path), path);
  EXPECT_EQ(cache.images(), 2u);
  EXPECT_EQ(cache.bytes(), pixel_bytes(40, 30) + pixel_bytes(24, 20));
  EXPECT_EQ(cache.misses(), 3);
  EXPECT_EQ(cache.hits(), 0);

  const cv::Mat a_before = cache.get(a).clone();
  fs::remove(a);
  fs::remove(c);
  // a is answered from memory, the same pixels; c was not kept, so its missing file is the error
  // read_image gives, naming it.
  const cv::Mat a_after = cache.get(a);
  EXPECT_EQ(cv::norm(a_after, a_before, cv::NORM_INF), 0.0);
  try {
    cache.get(c);
    FAIL() << "a file that is gone and was not kept must be an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(c), std::string::npos) << e.what();
  }
  EXPECT_EQ(cache.hits(), 2);
  EXPECT_EQ(cache.misses(), 4);
  EXPECT_EQ(cache.images(), 2u);
}

TEST(ImageCache, ThreadsThatAskForTheSameImagesGetTheSamePixelsAndEachIsKeptOnce) {
  const std::string dir = testing::empty_temp_dir("mvpose_image_cache_test", "threads");
  std::vector<std::string> paths;
  for (int i = 0; i < 6; ++i)
    paths.push_back(write_jpeg(dir, "image" + std::to_string(i) + ".jpg", 16 + 4 * i, 12));
  ImageCache cache(int64_t{1} << 20);
  std::vector<std::vector<cv::Mat>> seen(4);
  std::vector<std::thread> threads;
  for (size_t t = 0; t < seen.size(); ++t)
    threads.emplace_back([&, t] {
      for (int round = 0; round < 3; ++round)
        for (size_t i = 0; i < paths.size(); ++i)
          seen[t].push_back(cache.get(paths[(i + t) % paths.size()]));
    });
  for (auto& thread : threads) thread.join();
  for (size_t t = 0; t < seen.size(); ++t)
    for (size_t k = 0; k < seen[t].size(); ++k)
      expect_same_pixels(seen[t][k], paths[(k % paths.size() + t) % paths.size()]);
  EXPECT_EQ(cache.images(), paths.size());
  int64_t bytes = 0;
  for (int i = 0; i < 6; ++i) bytes += pixel_bytes(16 + 4 * i, 12);
  EXPECT_EQ(cache.bytes(), bytes);
  EXPECT_EQ(cache.hits() + cache.misses(), 4 * 3 * 6);
}

TEST(ImageCache, ABudgetOfNothingIsAnError) {
  EXPECT_THROW(ImageCache(0), Error);
  EXPECT_THROW(ImageCache(-5), Error);
}

}  // namespace
}  // namespace mvpose::data
