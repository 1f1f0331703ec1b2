// The tables' bootstrap intervals over sequences, checked against what can be known without the
// code: the exact distribution of a two-sequence resample, and the large-sample normal
// approximation of a many-sequence one.

#include "eval/bootstrap.h"

#include <gtest/gtest.h>

#include <cmath>

#include "../test_support.h"
#include "core/error.h"
#include "eval/results_reader.h"

namespace mvpose::eval {
namespace {

using mvpose::testing::error_of;

TEST(Bootstrap, TwoSequencesGiveTheirOwnMeansAsTheEnds) {
  // Draws of two sequences: (a, a) a quarter of the time, (b, b) a quarter, (a, b) or (b, a) half:
  // 10, 20 and the frame-weighted (10 x 10 + 20 x 30) / 40 = 17.5. The 2.5th percentile is then
  // 10 and the 97.5th 20 for any reasonable number of draws.
  const auto interval = bootstrap_interval({{10.0, 10, 0}, {20.0, 30, 0}}, 0.95, 2000, 7);
  ASSERT_TRUE(interval);
  EXPECT_DOUBLE_EQ(interval->low, 10.0);
  EXPECT_DOUBLE_EQ(interval->high, 20.0);
  EXPECT_EQ(interval->sequences, 2u);
  // A 40% interval (30th to 70th percentile) lies inside the mixed draws.
  const auto narrow = bootstrap_interval({{10.0, 10, 0}, {20.0, 30, 0}}, 0.4, 2000, 7);
  EXPECT_DOUBLE_EQ(narrow->low, 17.5);
  EXPECT_DOUBLE_EQ(narrow->high, 17.5);
}

TEST(Bootstrap, ManySequencesAgreeWithTheNormalApproximation) {
  // 60 sequences of 50 frames with means 30 + 10 sin(i): the bootstrap's spread of their mean is
  // the population SD over sqrt(n), so the 95% interval is the mean +- 1.96 SD / sqrt(n).
  std::vector<ErrorStat> sequences;
  double sum = 0.0, squares = 0.0;
  const int n = 60;
  for (int i = 0; i < n; ++i) {
    const double mean = 30.0 + 10.0 * std::sin(static_cast<double>(i));
    sequences.push_back({mean, 50, 0});
    sum += mean;
    squares += mean * mean;
  }
  const double mean = sum / n;
  const double half = 1.96 * std::sqrt(squares / n - mean * mean) / std::sqrt(n);
  const auto interval = bootstrap_interval(sequences, 0.95, 20000, 3);
  ASSERT_TRUE(interval);
  EXPECT_NEAR(interval->low, mean - half, 0.1 * half);
  EXPECT_NEAR(interval->high, mean + half, 0.1 * half);
  // Deterministic in the seed, different across seeds.
  EXPECT_EQ(bootstrap_interval(sequences, 0.95, 500, 3)->low,
            bootstrap_interval(sequences, 0.95, 500, 3)->low);
  EXPECT_NE(bootstrap_interval(sequences, 0.95, 500, 3)->low,
            bootstrap_interval(sequences, 0.95, 500, 4)->low);
}

TEST(Bootstrap, SequencesWithoutErrorsAreLeftOutAndOneSequenceHasNoInterval) {
  const double nan = std::nan("");
  EXPECT_FALSE(bootstrap_interval({{12.0, 5, 0}, {nan, 0, 3}}, 0.95, 100, 1));
  const auto interval = bootstrap_interval({{12.0, 5, 0}, {nan, 0, 3}, {14.0, 5, 1}}, 0.95, 100, 1);
  ASSERT_TRUE(interval);
  EXPECT_EQ(interval->sequences, 2u);
  EXPECT_NE(error_of([] { bootstrap_interval({}, 1.5, 100, 1); }).find("level"), std::string::npos);
  EXPECT_NE(error_of([] { bootstrap_interval({}, 0.9, 3, 1); }).find("resamples"),
            std::string::npos);
}

data::SampleId sample(const std::string& subject, const std::string& action, int frame) {
  return {"h36m", subject, action, 1, frame, {"c1", "c2"}};
}

SampleErrors errors_of(double mpjpe, double view1, double view2) {
  SampleErrors e;
  e.mpjpe = mpjpe;
  e.mpjpe_root_relative = mpjpe;
  e.mpjpe_2d = {view1, view2};
  return e;
}

// Two subjects: S9 (unseen) and S1 (seen), each Walking and TakingPhoto, two frames each.
Results example() {
  ResultsAccumulator accumulator;
  int frame = 0;
  for (const auto& [subject, base] : {std::pair<std::string, double>{"S1", 10.0}, {"S9", 30.0}})
    for (const auto& [action, offset] :
         {std::pair<std::string, double>{"Walking", 0.0}, {"TakingPhoto", 4.0}, {"rom", 100.0}})
      for (int i = 0; i < 2; ++i)
        accumulator.add(sample(subject, action, frame++),
                        errors_of(base + offset + i, base + i, base + 2 * i));
  return accumulator.summarize("canonical fusion", {"S1"});
}

TEST(Bootstrap, EveryTableLayoutGivesItsMeansIntervals) {
  const Results r = example();
  MarkdownOptions options;
  options.interval = 0.95;
  options.resamples = 400;
  // Mean over the two S1 Walking frames (10, 11) and the two S9 ones (30, 31): 20.5; the
  // interval's ends are the two sequences' means.
  options.layout = TableLayout::kActions;
  std::string table = results_markdown({r}, options);
  EXPECT_NE(table.find("| 20.5 [10.5, 30.5] |"), std::string::npos) << table;
  EXPECT_NE(table.find("95% bootstrap interval of the mean over sequences"), std::string::npos);
  options.layout = TableLayout::kSplitActions;
  table = results_markdown({r}, options);
  // One sequence per split and action: a mean without an interval, and a note saying why.
  EXPECT_NE(table.find("| 10.5 |"), std::string::npos) << table;
  EXPECT_NE(table.find("comes from a single sequence"), std::string::npos) << table;
  options.layout = TableLayout::kSplits;
  table = results_markdown({r}, options);
  // Seen: S1's three sequences, 10.5, 14.5 and 110.5.
  EXPECT_NE(table.find("| 45.2 [10.5, 110.5] |"), std::string::npos) << table;
  options.layout = TableLayout::kCameras;
  options.metric = TableMetric::kMpjpe2d;
  table = results_markdown({r}, options);
  // Camera c1 sees 10, 11 in each of S1's three sequences and 30, 31 in each of S9's: a draw of
  // six sequences with k of S9's has the mean 10.5 + 20 k / 6, k ~ Binomial(6, 1/2). P(k = 0) =
  // 1/64 < 2.5% < P(k <= 1) = 7/64, so the interval runs from k = 1 to k = 5: 13.8 to 27.2.
  EXPECT_NE(table.find("| 20.5 [13.8, 27.2] |"), std::string::npos) << table;

  // Read back from JSON, the intervals are the same.
  const std::string dir = mvpose::testing::fresh_dir("bootstrap_tables");
  write_results_json(dir + "/r.json", {r});
  const auto read = read_results_json(dir + "/r.json");
  for (const auto layout :
       {TableLayout::kActions, TableLayout::kSplits, TableLayout::kCameras, TableLayout::kJoints}) {
    options.layout = layout;
    EXPECT_EQ(results_markdown(read, options), results_markdown({r}, options));
  }
}

TEST(Bootstrap, PaperLayoutsGatherTheActionsUnderThePapersColumns) {
  const Results r = example();
  MarkdownOptions options;
  options.layout = TableLayout::kPaperHuman36m;
  std::string table = results_markdown({r}, options);
  EXPECT_NE(table.find("| Method | Dir. | Disc. | Eat | Greet | Phone | Photo | Pose | Purch. | "
                       "Sit | SitD. | Smoke | Wait | WalkD. | Walk | WalkT. | Mean |"),
            std::string::npos)
      << table;
  // TakingPhoto under Photo: (14 + 15 + 34 + 35) / 4; Walk: 20.5; rom is in Mean only.
  EXPECT_NE(
      table.find("| canonical fusion | - | - | - | - | - | 24.5 | - | - | - | - | - | - | - | "
                 "20.5 | - | 55.2 |"),
      std::string::npos)
      << table;
  EXPECT_NE(table.find("has no column for (in Mean only): rom."), std::string::npos) << table;

  options.layout = TableLayout::kPaperTotalCapture;
  table = results_markdown({r}, options);
  EXPECT_NE(table.find("| Method | seen Walking | seen Freestyle | seen Acting | unseen Walking | "
                       "unseen Freestyle | unseen Acting | Mean |"),
            std::string::npos)
      << table;
  EXPECT_NE(table.find("| canonical fusion | 10.5 | - | - | 30.5 | - | - |"), std::string::npos)
      << table;
}

}  // namespace
}  // namespace mvpose::eval
