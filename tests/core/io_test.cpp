#include "core/io.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "../test_support.h"
#include "core/error.h"

namespace mvpose::core {
namespace {

namespace fs = std::filesystem;

std::string fresh_dir(const std::string& name) {
  return mvpose::testing::empty_temp_dir("mvpose_core_test", name);
}

using mvpose::testing::read_bytes;

void write_text_atomic(const std::string& path, const std::string& text) {
  write_file_atomic(path, [&](std::ostream& out) { out << text; });
}

// The files in `dir` other than `except`: what a write left behind.
std::vector<std::string> leftovers(const std::string& dir, const std::string& except) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.path().filename() != except) names.push_back(entry.path().filename().string());
  return names;
}

TEST(WriteFileAtomic, ReplacesARegularFileAndLeavesNoTemporary) {
  const auto dir = fresh_dir("regular");
  const std::string path = dir + "/out.txt";
  write_text_atomic(path, "old");
  write_text_atomic(path, "new");
  EXPECT_EQ(read_bytes(path), "new");
  EXPECT_TRUE(leftovers(dir, "out.txt").empty());
}

TEST(WriteFileAtomic, AFailedWriteLeavesTheOldContent) {
  const auto dir = fresh_dir("failed");
  const std::string path = dir + "/out.txt";
  write_text_atomic(path, "old");
  EXPECT_THROW(write_file_atomic(path,
                                 [](std::ostream& out) {
                                   out << "half";
                                   throw Error("the writer failed");
                                 }),
               Error);
  EXPECT_EQ(read_bytes(path), "old");
  EXPECT_TRUE(leftovers(dir, "out.txt").empty());
}

// Renaming over a symlink would replace the link by a regular file and leave its target stale.
TEST(WriteFileAtomic, WritesThroughSymlinksToTheirTarget) {
  const auto dir = fresh_dir("symlink");
  fs::create_directories(dir + "/results");
  write_text_atomic(dir + "/results/eval.json", "old");
  fs::create_symlink("results/eval.json", dir + "/latest.json");  // relative link
  fs::create_symlink(dir + "/latest.json", dir + "/chain.json");  // a link to a link
  write_text_atomic(dir + "/chain.json", "new");
  EXPECT_TRUE(fs::is_symlink(dir + "/chain.json"));
  EXPECT_TRUE(fs::is_symlink(dir + "/latest.json"));
  EXPECT_EQ(read_bytes(dir + "/results/eval.json"), "new");
  EXPECT_EQ(leftovers(dir + "/results", "eval.json").size(), 0u);

  // A dangling link gets its target created.
  fs::create_symlink("results/fresh.json", dir + "/dangling.json");
  write_text_atomic(dir + "/dangling.json", "created");
  EXPECT_TRUE(fs::is_symlink(dir + "/dangling.json"));
  EXPECT_EQ(read_bytes(dir + "/results/fresh.json"), "created");
}

TEST(WriteFileAtomic, WritesDevicesAndPipesDirectly) {
  // /dev/null stays a character device (renaming over it would make it a regular file).
  write_text_atomic("/dev/null", "discarded");
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  write_path_atomic("/dev/null", [](const std::string& temporary) {
    std::ofstream(temporary) << "written by a writer that needs a file name";
  });
  EXPECT_TRUE(fs::is_character_file("/dev/null"));

  const auto dir = fresh_dir("fifo");
  const std::string fifo = dir + "/pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const pid_t reader = ::fork();
  if (reader == 0) {
    std::ifstream in(fifo, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    std::ofstream(dir + "/received") << text.str();
    ::_exit(0);
  }
  write_text_atomic(fifo, "through the pipe");
  int status = 0;
  ::waitpid(reader, &status, 0);
  EXPECT_TRUE(fs::is_fifo(fifo));
  EXPECT_EQ(read_bytes(dir + "/received"), "through the pipe");
}

// A full disk is reported with its reason: /dev/full answers every write with ENOSPC.
TEST(WriteFileAtomic, AFullDiskIsAnErrorWithItsReason) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full on this system";
  const std::string message =
      mvpose::testing::error_of([] { write_text_atomic("/dev/full", std::string(1 << 20, 'x')); });
  EXPECT_NE(message.find("error while writing /dev/full: " + std::string(std::strerror(ENOSPC))),
            std::string::npos)
      << message;
  EXPECT_TRUE(fs::is_character_file("/dev/full"));
}

TEST(WriteFileAtomic, AFolderIsRefusedAndKept) {
  const auto dir = fresh_dir("folder");
  fs::create_directories(dir + "/target");
  try {
    write_text_atomic(dir + "/target", "x");
    FAIL() << "a folder was written over";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("is a folder"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::is_directory(dir + "/target"));
}

TEST(ReadFile, GivesEveryByteOfAFileAndOfADevice) {
  const std::string dir = fresh_dir("read_file");
  std::string bytes = "line 1\r\n";
  bytes += std::string("\0\xff\x80", 3);
  for (int i = 0; i < 70000; ++i) bytes += static_cast<char>(i * 7);  // past any one buffer
  {
    std::ofstream out(dir + "/data.bin", std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  EXPECT_EQ(read_file(dir + "/data.bin"), bytes);
  std::ofstream(dir + "/empty.txt").close();
  EXPECT_EQ(read_file(dir + "/empty.txt"), "");
  EXPECT_EQ(read_file("/dev/null"), "");  // not a regular file: read as it comes
}

TEST(ReadFile, ReadsAPipeToItsEndAndAFailedReadIsAnErrorWithItsReason) {
  const std::string dir = fresh_dir("read_file_pipe");
  const std::string fifo = dir + "/fifo";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0) << std::strerror(errno);
  const std::string sent(200000, 'x');  // more than the first buffer of a stream
  const pid_t writer = fork();
  ASSERT_GE(writer, 0);
  if (writer == 0) {
    std::ofstream out(fifo, std::ios::binary);
    out << sent;
    _exit(out ? 0 : 1);
  }
  EXPECT_EQ(read_file(fifo), sent);
  int status = 0;
  waitpid(writer, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  // A file that opens but whose read fails: /proc/self/mem has no page at address 0.
  EXPECT_EQ(mvpose::testing::error_of([] { read_file("/proc/self/mem", "memory"); }),
            std::string("cannot read memory /proc/self/mem: the read failed midway (") +
                std::strerror(EIO) + ")");
}

TEST(ReadFile, AMissingFileOrAFolderIsAnErrorNamingItAndWhy) {
  const std::string dir = fresh_dir("read_file_errors");
  try {
    read_file(dir + "/absent.ckpt", "checkpoint");
    FAIL() << "a missing file was read";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "cannot read checkpoint " + dir + "/absent.ckpt: " + std::strerror(ENOENT));
  }
  try {
    read_file(dir, "config");
    FAIL() << "a folder was read";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "cannot read config " + dir + ": it is a folder, not a file");
  }
}

TEST(RemoveStaleTemporaries, RemovesThoseOfDeadWritersOnly) {
  const auto dir = fresh_dir("stale");
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ::waitpid(child, nullptr, 0);
  const std::string dead = dir + "/best.ckpt.tmp." + std::to_string(child);
  const std::string alive = dir + "/best.ckpt.tmp." + std::to_string(::getpid());
  for (const auto& path : {dead, alive, dir + "/notes.tmp.txt", dir + "/step.ckpt"})
    std::ofstream(path) << "x";
  EXPECT_EQ(remove_stale_temporaries(dir), std::vector<std::string>{dead});
  EXPECT_FALSE(fs::exists(dead));
  for (const auto& path : {alive, dir + "/notes.tmp.txt", dir + "/step.ckpt"})
    EXPECT_TRUE(fs::exists(path)) << path;
}

// Spreadsheet programs write a UTF-8 byte order mark before the header.
TEST(CsvTable, AByteOrderMarkIsNotPartOfTheFirstColumnName) {
  const auto dir = fresh_dir("bom");
  const std::string path = dir + "/observations.csv";
  std::ofstream(path, std::ios::binary) << "\xEF\xBB\xBF"
                                        << "frame,joint\n3,7\n";
  const CsvTable table = CsvTable::read(path, {"frame", "joint"});
  ASSERT_EQ(table.rows(), 1u);
  EXPECT_EQ(table.integer(0, "frame"), 3);
}

}  // namespace
}  // namespace mvpose::core
