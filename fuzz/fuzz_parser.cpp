// A libFuzzer target for one parser of user files (MVPOSE_FUZZ_PARSER names it; the table is
// tests/fuzzing/parser_inputs.h). Each input is written to the parser's file in a folder of this
// process and parsed: returning or throwing mvpose::Error is fine, any other exception escapes
// and libFuzzer reports it, as the sanitizers report memory and undefined-behaviour errors.
//
// With MVPOSE_FUZZ_SEED_DIR set, the target writes its seed there and exits instead
// (scripts/fuzz.sh starts each corpus from it).

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "../tests/fuzzing/parser_inputs.h"
#include "core/error.h"

namespace {

namespace fs = std::filesystem;

const mvpose::fuzzing::ParserInput* parser = nullptr;
std::string input_path;

void write_file(const std::string& path, const char* data, size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(data, static_cast<std::streamsize>(size));
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", path.c_str());
    std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  // Warnings (a rotation made orthonormal, a box clipped) would flood the output at this rate.
  spdlog::set_level(spdlog::level::off);
  parser = &mvpose::fuzzing::parser_input(MVPOSE_FUZZ_PARSER);
  static const std::string folder =
      (fs::temp_directory_path() / ("mvpose_fuzz_" + parser->name + "_" + std::to_string(getpid())))
          .string();
  fs::remove_all(folder);
  fs::create_directories(folder);
  std::atexit([] { fs::remove_all(folder); });
  const std::optional<std::string> seed = parser->prepare(folder);
  if (!seed) {
    std::fprintf(stderr, "fuzz: %s needs a fixture from ../shared that is absent\n",
                 parser->name.c_str());
    std::exit(2);
  }
  if (const char* seed_dir = std::getenv("MVPOSE_FUZZ_SEED_DIR")) {
    fs::create_directories(seed_dir);
    write_file((fs::path(seed_dir) / ("seed_" + parser->file_name)).string(), seed->data(),
               seed->size());
    std::exit(0);
  }
  input_path = folder + "/" + parser->file_name;
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  write_file(input_path, reinterpret_cast<const char*>(data), size);
  try {
    parser->parse(input_path);
  } catch (const mvpose::Error&) {
    // A refusal that names the file: what a bad input should get.
  }
  return 0;
}
