// Runs scripts/seed_summary.py on eval result files written here, with hand-computed numbers.

#include <gtest/gtest.h>

#include <initializer_list>
#include <optional>
#include <string>
#include <utility>

#include "../test_support.h"

namespace mvpose::train {
namespace {

bool has_numpy() {
  return testing::python_available() &&
         testing::run_command(std::string(testing::kPython) + " -c 'import numpy'").status == 0;
}

std::string stat(double mean, int count) {
  return "{\"mean\": " + std::to_string(mean) + ", \"count\": " + std::to_string(count) +
         ", \"non_finite\": 0}";
}

// An `mvpose eval --json` file of one method with two sequences of 10 frames each (S9/Walking,
// S9/Waving), both unseen, and a third (S9/Reaching) where `reaching` is given.
std::string result_json(const std::string& name, double walking, double waving,
                        std::optional<double> reaching = std::nullopt) {
  const int frames = reaching ? 30 : 20;
  const double overall = (walking + waving + reaching.value_or(0.0)) / (reaching ? 3.0 : 2.0);
  const std::string third_action = reaching ? ", \"Reaching\": " + stat(*reaching, 10) : "";
  const std::string third_sequence = reaching ? ", \"S9/Reaching\": " + stat(*reaching, 10) : "";
  const std::string breakdown =
      "{\"unit\": \"mm\", \"overall\": " + stat(overall, frames) +
      ", \"per_action\": {\"Walking\": " + stat(walking, 10) + ", \"Waving\": " + stat(waving, 10) +
      third_action + "}, \"per_subject\": {\"S9\": " + stat(overall, frames) +
      "}, \"per_sequence\": {\"S9/Walking\": " + stat(walking, 10) +
      ", \"S9/Waving\": " + stat(waving, 10) + third_sequence +
      "}, \"per_split\": {\"unseen\": " + stat(overall, frames) +
      "}, \"per_split_action\": {}, \"per_camera\": {}, \"per_joint\": {}}";
  return "{\"results\": [{\"name\": \"" + name + "\", \"samples\": " + std::to_string(frames) +
         ", \"metrics\": {\"mpjpe\": " + breakdown + ", \"mpjpe_root_relative\": " + breakdown +
         ", \"mpjpe_2d\": " + breakdown + "}}]}";
}

// Fails the test, showing the whole output, unless `text` stands in it.
void expect_in_output(const testing::CommandResult& result, const std::string& text) {
  EXPECT_NE(result.output.find(text), std::string::npos) << result.output;
}

class SeedSummary : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!has_numpy()) GTEST_SKIP() << "numpy is not available to " << testing::kPython;
    // One folder per test: ctest runs the tests of this suite in parallel processes.
    dir_ = testing::fresh_dir(std::string("seed_summary_") +
                              ::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  std::string write(const std::string& file, const std::string& text) {
    testing::write_bytes(dir_ + "/" + file, text);
    return dir_ + "/" + file;
  }
  // "NAME=F0,F1": one file per seed, each seed's (Walking, Waving) errors, named PREFIX0.json...
  std::string method(const std::string& name, const std::string& prefix,
                     std::initializer_list<std::pair<double, double>> seeds) {
    std::string files;
    int seed = 0;
    for (const auto& [walking, waving] : seeds) {
      const std::string file = prefix + std::to_string(seed) + ".json";
      files += (seed++ ? "," : "") + write(file, result_json(name, walking, waving));
    }
    return name + "=" + files;
  }
  testing::CommandResult summarise(const std::string& arguments) {
    return testing::run_command(std::string(testing::kPython) +
                                " " MVPOSE_SOURCE_DIR "/scripts/seed_summary.py " + arguments);
  }
  std::string dir_;
};

TEST_F(SeedSummary, MeansSpreadsIntervalsAndWhichDifferencesExceedTheSpread) {
  // a: seeds at 10 and 14 mm (per sequence 8/12 and 12/16); b: 30 and 31 (28/32 and 29/33).
  const auto result = summarise("--train " + method("a", "t", {{4, 6}, {6, 8}}) + " " +
                                method("a", "a", {{8, 12}, {12, 16}}) + " " +
                                method("b", "b", {{28, 32}, {29, 33}}));
  ASSERT_EQ(result.status, 0) << result.output;
  // mean 12, sample std sqrt(8) = 2.83 (23.6% of the mean); the sequences average 10 and 14 over
  // the seeds, so resampling them spans 10 to 14; the training set 5 and 7 mm.
  expect_in_output(result, "| a | 2 | 12.0 ± 2.8 | 23.6% | 10.0-14.0 |");
  expect_in_output(result, "| 6.0 ± 1.4 |");
  expect_in_output(result, "| b | 2 | 30.5 ± 0.7 | 2.3% | 28.5-32.5 |");
  // Per action: Walking 8 and 12 -> 10.0 ± 2.8.
  expect_in_output(result, "| a | 10.0 ± 2.8 | 14.0 ± 2.8 |");
  // d = 18.5; Welch: standard error sqrt(8/2 + 0.5/2) = 2.06 on (4.25^2) / (4^2 + 0.25^2) = 1.12
  // degrees of freedom, whose 97.5% t quantile is 9.82 (scipy.stats.t.ppf): bound 20.2, so two
  // seeds a side cannot tell even this apart. Every sequence differs by 18.5.
  expect_in_output(result,
                   "- b − a: +18.5 mm (+154.2%), within the seed spread "
                   "(bound 20.2, Welch, 1.1 degrees of freedom); sequences +18.5 to +18.5");
}

TEST_F(SeedSummary, ForkedMethodsAreComparedSeedBySeed) {
  // Seed means a: 10, 14, 12; b: 11, 15.2, 12.9 (per sequence the mean -+2 mm).
  const std::string a = method("a", "a", {{8, 12}, {12, 16}, {10, 14}});
  const std::string b = method("b", "b", {{9, 13}, {13.2, 17.2}, {10.9, 14.9}});
  // Trained apart (Welch): standard error sqrt(4/3 + 4.423/3) = 1.68 on 3.99 degrees of freedom,
  // t quantile 2.78: bound 4.66 > d = 1.03.
  const auto apart = summarise(a + " " + b);
  ASSERT_EQ(apart.status, 0) << apart.output;
  expect_in_output(apart,
                   "- b − a: +1.0 mm (+8.6%), within the seed spread "
                   "(bound 4.7, Welch, 4.0 degrees of freedom)");
  // Forked per seed: the differences 1, 1.2, 0.9 have std 0.153; 4.303 (t quantile on 2 degrees
  // of freedom) x 0.153 / sqrt(3) = 0.38 < 1.03.
  const auto forked = summarise("--paired a,b,c " + a + " " + b);
  ASSERT_EQ(forked.status, 0) << forked.output;
  expect_in_output(forked,
                   "- b − a: +1.0 mm (+8.6%), **exceeds** the seed spread "
                   "(bound 0.4, paired, 2.0 degrees of freedom)");
  // Only the paired differences, beside a method trained apart, and no breakdown table.
  const auto only = summarise("--paired a,b --only-paired --layout none " + a + " " + b + " " +
                              method("c", "c", {{20, 24}, {22, 26}, {21, 25}}));
  ASSERT_EQ(only.status, 0) << only.output;
  expect_in_output(only, "- b − a: +1.0 mm (+8.6%), **exceeds** the seed spread");
  expect_in_output(only, "| c | 3 | 23.0 ± 1.0 |");
  EXPECT_EQ(only.output.find("- c − a"), std::string::npos) << only.output;
  EXPECT_EQ(only.output.find("- c − b"), std::string::npos) << only.output;
  EXPECT_EQ(only.output.find("per action"), std::string::npos) << only.output;
  // --only-paired without --paired: rows that are neither apart nor forked (they share a run)
  // get no differences, nor the heading of a list of them.
  const auto none = summarise("--only-paired --layout none " + a + " " + b);
  ASSERT_EQ(none.status, 0) << none.output;
  expect_in_output(none, "| b | 3 |");
  EXPECT_EQ(none.output.find("Differences"), std::string::npos) << none.output;
  // Paired seeds need as many of each.
  const auto uneven = summarise("--paired a,b " + a + " " + method("b", "c", {{9, 13}, {13, 17}}));
  EXPECT_NE(uneven.status, 0);
  expect_in_output(uneven, "--paired a,b: a has 3 seeds and b 2");
}

TEST_F(SeedSummary, ADifferenceWithinTheSpreadIsSaidToBe) {
  const auto result = summarise(method("a", "a", {{8, 12}, {12, 16}}) + " " +
                                method("b", "b", {{10, 12}, {12, 14}}));
  ASSERT_EQ(result.status, 0) << result.output;
  // d = 12 - 12 = 0; Welch: sqrt(8/2 + 2/2) = 2.24 on 25 / (16 + 1) = 1.47 degrees of freedom,
  // t quantile 6.19 (scipy.stats.t.ppf): bound 13.8.
  expect_in_output(result,
                   "- b − a: +0.0 mm (+0.0%), within the seed spread "
                   "(bound 13.8, Welch, 1.5 degrees of freedom)");
}

TEST_F(SeedSummary, SplitsTheSeedSpreadIntoPerSequenceAndCommonParts) {
  // a: seeds 8/12 and 10/16 (means 10 and 13: variance 4.5). Residuals after the sequence means
  // (9, 14) and the seed means: +-0.5 in every cell, sum of squares 1 over (2 - 1)(2 - 2 + 2 * 0.5)
  // = 1 degree of freedom, times sum w^2 = 0.5: 0.5 of the 4.5 (11%) is per sequence, and
  // sqrt(4.5 - 0.5) = 2.0 mm is common to every sequence.
  // b: the seeds differ by 4 mm on both sequences alike: nothing per sequence.
  const auto result = summarise(method("a", "a", {{8, 12}, {10, 16}}) + " " +
                                method("b", "b", {{8, 12}, {12, 16}}));
  ASSERT_EQ(result.status, 0) << result.output;
  expect_in_output(result,
                   "- a: 11% of the seed variance (2.1 mm std) is seeds differing "
                   "sequence by sequence; seeds differing on every sequence alike "
                   "leave 2.0 mm std");
  expect_in_output(result,
                   "- b: 0% of the seed variance (2.8 mm std) is seeds differing "
                   "sequence by sequence; seeds differing on every sequence alike "
                   "leave 2.8 mm std");
  expect_in_output(result, "Where the seed spread comes from (2 test sequences):");
}

TEST_F(SeedSummary, SaysHowManySequencesEachMethodWasTestedOn) {
  // b on a third sequence as well.
  const std::string b = "b=" + write("b0.json", result_json("b", 8, 12, 9)) + "," +
                        write("b1.json", result_json("b", 12, 16, 14));
  const auto mixed = summarise(method("a", "a", {{8, 12}, {10, 16}}) + " " + b);
  ASSERT_EQ(mixed.status, 0) << mixed.output;
  expect_in_output(mixed, "Where the seed spread comes from (methods tested on 2, 3 sequences):");
}

TEST_F(SeedSummary, APerSequencePartAboveTheWholeIsSaidToBeAnEstimate) {
  // Seeds 8/12 and 12/10: means 10 and 11 (variance 0.5). Residuals after the sequence means
  // (10, 11) and the seed means: +-1.5, sum of squares 9 over 1 degree of freedom, times
  // sum w^2 = 0.5: 4.5, nine times the whole.
  const auto result = summarise(method("a", "a", {{8, 12}, {12, 10}}));
  ASSERT_EQ(result.status, 0) << result.output;
  expect_in_output(result,
                   "- a: all of the seed variance (0.7 mm std) is seeds differing "
                   "sequence by sequence (that part is estimated at 900% of it); "
                   "nothing is left to seeds differing on every sequence alike");
}

TEST_F(SeedSummary, AFileWithoutSequencesOrAMissingFileIsAnErrorNamingIt) {
  std::string old = result_json("a", 8, 12);
  const auto at = old.find(", \"per_sequence\"");
  old.erase(at, old.find("}, \"per_split\"", at) + 1 - at);
  const std::string path = write("old.json", old);
  const auto result = summarise("a=" + path);
  EXPECT_NE(result.status, 0);
  expect_in_output(result, path + ": no per_sequence breakdown");
  const auto missing = summarise("a=" + dir_ + "/none.json");
  EXPECT_NE(missing.status, 0);
  expect_in_output(missing, dir_ + "/none.json");
}

}  // namespace
}  // namespace mvpose::train
