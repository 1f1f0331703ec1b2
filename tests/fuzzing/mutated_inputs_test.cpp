// Every parser of user files, fed deterministically mutated copies of a valid input: each must
// either parse or throw mvpose::Error (a message naming the file), never crash, hang or let
// another exception out. Mutations: bit flips, bytes replaced by ones parsers treat specially,
// ranges deleted or repeated, truncation, and numbers inserted that overflow or are negative.
// A failing input is kept under the system temporary folder, named in the failure. The parsers
// and their seeds are the fuzz targets' (parser_inputs.h).

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "../test_support.h"
#include "core/error.h"
#include "parser_inputs.h"

namespace mvpose {
namespace {

namespace fs = std::filesystem;

using mvpose::testing::write_bytes;

// Mutations drawn from a fixed-seed mt19937_64 by plain modulo (its output is the same on every
// standard library; its distributions are not).
class Mutator {
 public:
  explicit Mutator(uint64_t seed) : random_(seed) {}

  std::string mutate(std::string bytes) {
    const int count = 1 + static_cast<int>(below(3));
    for (int i = 0; i < count; ++i) mutate_once(&bytes);
    return bytes;
  }

 private:
  uint64_t below(uint64_t n) { return n == 0 ? 0 : random_() % n; }

  void mutate_once(std::string* bytes) {
    static const std::array<char, 14> special = {'\0', '\n', '\r', '-', '9', 'e', '[',
                                                 ']',  '{',  ':',  ',', ' ', '"', '\xFF'};
    static const std::array<const char*, 6> numbers = {"1e308", "-1", "99999999999999999999",
                                                       "nan",   "-0", "4294967296"};
    const size_t size = bytes->size();
    const size_t at = static_cast<size_t>(below(size + 1));
    switch (below(6)) {
      case 0:
        if (size) (*bytes)[at % size] ^= static_cast<char>(1 << below(8));
        break;
      case 1:
        if (size) (*bytes)[at % size] = special[below(special.size())];
        break;
      case 2:
        bytes->erase(at, 1 + below(16));
        break;
      case 3:
        bytes->insert(at, bytes->substr(at, 1 + below(32)));
        break;
      case 4:
        bytes->resize(at);
        break;
      default:
        bytes->insert(at, numbers[below(numbers.size())]);
        break;
    }
  }

  std::mt19937_64 random_;
};

// Feeds the parser's mutations, written to its file in a prepared folder.
void expect_parse_or_error(const fuzzing::ParserInput& parser) {
  const std::string folder = mvpose::testing::empty_temp_dir("mvpose_mutated_inputs", parser.name);
  const std::optional<std::string> seed = parser.prepare(folder);
  if (!seed) GTEST_SKIP() << parser.name << ": its seed fixture is absent (no ../shared)";
  const std::string path = folder + "/" + parser.file_name;
  // The seed itself parses: otherwise the mutations test nothing but the first check.
  write_bytes(path, *seed);
  ASSERT_NO_THROW(parser.parse(path)) << parser.name << ": the seed input does not parse";
  Mutator mutator(0x6d76706f7365ULL ^ std::hash<std::string>{}(parser.name));
  int parsed = 0, refused = 0;
  for (int i = 0; i < parser.mutations; ++i) {
    const std::string input = mutator.mutate(*seed);
    write_bytes(path, input);
    try {
      parser.parse(path);
      ++parsed;
    } catch (const Error&) {
      ++refused;
    } catch (const std::exception& e) {
      const std::string kept = path + ".failure." + std::to_string(i);
      write_bytes(kept, input);
      ADD_FAILURE() << parser.name << ": mutation " << i
                    << " threw a non-mvpose exception: " << e.what() << " (input kept as " << kept
                    << ")";
    }
  }
  // Both outcomes occur, so the mutations reach past the first check.
  EXPECT_GT(refused, 0) << parser.name;
  ::testing::Test::RecordProperty(parser.name + " parsed", parsed);
}

// The inputs libFuzzer found failing (scripts/fuzz.sh), kept in regressions/<parser>/ once fixed:
// each must now parse or be refused with an mvpose::Error.
void expect_regressions_parse_or_error(const fuzzing::ParserInput& parser) {
  const fs::path kept = fs::path(MVPOSE_SOURCE_DIR) / "tests/fuzzing/regressions" / parser.name;
  if (!fs::is_directory(kept)) return;
  const std::string folder =
      mvpose::testing::empty_temp_dir("mvpose_fuzz_regressions", parser.name);
  if (!parser.prepare(folder)) GTEST_SKIP() << parser.name << ": its seed fixture is absent";
  const std::string path = folder + "/" + parser.file_name;
  for (const auto& entry : fs::directory_iterator(kept)) {
    fs::copy_file(entry.path(), path, fs::copy_options::overwrite_existing);
    try {
      parser.parse(path);
    } catch (const Error&) {
    } catch (const std::exception& e) {
      ADD_FAILURE() << parser.name << ": " << entry.path()
                    << " threw a non-mvpose exception: " << e.what();
    }
  }
}

class MutatedInputs : public ::testing::TestWithParam<std::string> {};

TEST_P(MutatedInputs, ParseOrRaiseAnMvposeError) {
  const fuzzing::ParserInput& parser = fuzzing::parser_input(GetParam());
  expect_regressions_parse_or_error(parser);
  expect_parse_or_error(parser);
}

std::vector<std::string> parser_names() {
  std::vector<std::string> names;
  for (const auto& parser : fuzzing::parser_inputs()) names.push_back(parser.name);
  return names;
}

INSTANTIATE_TEST_SUITE_P(EveryParser, MutatedInputs, ::testing::ValuesIn(parser_names()),
                         [](const auto& info) { return info.param; });

}  // namespace
}  // namespace mvpose
