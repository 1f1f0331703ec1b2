// Runs scripts/sequence_errors.py on an eval result file written here, with hand-computed numbers.

#include <gtest/gtest.h>

#include <string>

#include "../test_support.h"

namespace mvpose {
namespace {

using testing::kPython;
using testing::run_command;

// An `mvpose eval --json` file, reduced to what the script reads: one method whose four
// sequences have 3D errors 10, 20, 30 and 100 mm.
std::string eval_json() {
  const auto seq = [](const char* name, const char* mean) {
    return std::string("\"") + name + "\": {\"mean\": " + mean + ", \"count\": 5}";
  };
  return std::string("{\"results\": [") +
         "{\"name\": \"canonical\", \"metrics\": {\"mpjpe\": {\"per_sequence\": {" +
         seq("S9/Walking", "20.0") + ", " + seq("S9/Waving", "100.0") + ", " +
         seq("S11/Walking", "10.0") + ", " + seq("S11/Waving", "30.0") + "}}}}]}";
}

std::string run_script(const std::string& arguments) {
  const auto result = run_command(std::string(kPython) +
                                  " " MVPOSE_SOURCE_DIR "/scripts/sequence_errors.py " + arguments);
  return std::to_string(result.status == 0 ? 0 : 1) + " " + result.output;
}

TEST(SequenceErrors, MeanMedianWorstSequencesAndTheMeanWithoutThem) {
  if (!testing::python_available()) GTEST_SKIP() << kPython << " not found";
  const std::string dir = testing::empty_temp_dir("mvpose_scripts_test", "sequence_errors");
  testing::write_bytes(dir + "/eval.json", eval_json());
  // Mean (10 + 20 + 30 + 100) / 4 = 40, median (20 + 30) / 2 = 25; without the worst (100):
  // (10 + 20 + 30) / 3 = 20; without the two worst: (10 + 20) / 2 = 15.
  EXPECT_EQ(run_script(dir + "/eval.json --worst 1"),
            "0 canonical: 4 sequences, mean 40.0, median 25.0; worst: S9/Waving 100.0; "
            "mean without them 20.0\n");
  EXPECT_EQ(run_script(dir + "/eval.json"),
            "0 canonical: 4 sequences, mean 40.0, median 25.0; worst: S9/Waving 100.0, "
            "S11/Waving 30.0; mean without them 15.0\n");
}

TEST(SequenceErrors, AFileThatIsNotAnEvalResultIsRefusedByName) {
  if (!testing::python_available()) GTEST_SKIP() << kPython << " not found";
  const std::string dir = testing::empty_temp_dir("mvpose_scripts_test", "sequence_errors_bad");
  testing::write_bytes(dir + "/notes.json", "{\"rows\": []}");
  const std::string output = run_script(dir + "/notes.json");
  EXPECT_EQ(output.substr(0, 2), "1 ");
  EXPECT_NE(output.find("notes.json: not an `mvpose eval --json` file"), std::string::npos)
      << output;
}

}  // namespace
}  // namespace mvpose
