#pragma once

// Every parser of user files, each with a valid input to start mutating from: the table that both
// the deterministic mutation test (mutated_inputs_test.cpp) and the libFuzzer targets (fuzz/) feed.

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace mvpose::fuzzing {

/// One parser of user files.
struct ParserInput {
  /// What it reads, as named in messages and in the fuzz target (mvpose_fuzz_<name>).
  std::string name;
  /// The file name an input is written under in the prepared folder (side files sit beside it).
  std::string file_name;
  /// Writes the files the parser reads beside its input (a config's _base_) into a folder and
  /// returns the seed's bytes; nullopt when a fixture it needs is absent (../shared on a user's
  /// machine).
  std::function<std::optional<std::string>(const std::string& folder)> prepare;
  /// Parses the file at a path: returns, or throws mvpose::Error.
  std::function<void(const std::string& path)> parse;
  /// How many mutations the deterministic test feeds (fewer where one parse costs milliseconds).
  int mutations = 1500;
};

/// All of them, in a fixed order.
const std::vector<ParserInput>& parser_inputs();

/// The one named `name`; throws mvpose::Error listing the names when there is none.
const ParserInput& parser_input(const std::string& name);

}  // namespace mvpose::fuzzing
