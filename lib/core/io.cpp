#include "core/io.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace mvpose::core {
namespace {

namespace fs = std::filesystem;

const char* const kTemporaryMarker = ".tmp.";

std::string temporary_path_for(const std::string& path) {
  return path + kTemporaryMarker + std::to_string(::getpid());
}

// Where a write to `path` lands. A symlink is followed to its final target, so the link stays and
// its target gets the new content (renaming over the link would replace it by a regular file and
// leave the target stale). A path that exists and is not a regular file (a device such as
// /dev/null, a pipe, a socket) cannot be renamed over: it is written directly.
struct WriteTarget {
  std::string path;
  bool direct = false;
};

WriteTarget resolve_write_target(const std::string& path) {
  fs::path target = path;
  for (int links = 0;; ++links) {
    std::error_code error;
    const auto status = fs::symlink_status(target, error);
    if (error || status.type() == fs::file_type::not_found) return {target.string(), false};
    if (status.type() == fs::file_type::directory)
      throw Error("cannot write " + path + ": it is a folder, not a file");
    if (status.type() != fs::file_type::symlink)
      return {target.string(), status.type() != fs::file_type::regular};
    if (links == 40) throw Error("cannot write " + path + ": too many levels of symbolic links");
    const fs::path link = fs::read_symlink(target, error);
    if (error) throw Error("cannot write " + path + ": " + error.message());
    target = link.is_absolute() ? link : target.parent_path() / link;
  }
}

// Copies the file `from` into the existing non-regular file `to` (device, pipe).
void copy_into(const std::string& from, const std::string& to, const std::string& shown) {
  std::ifstream in(from, std::ios::binary);
  std::ofstream out(to, std::ios::binary);
  if (!in || !out) throw Error("cannot write " + shown + ": " + std::strerror(errno));
  out << in.rdbuf();
  out.flush();
  if (!out) throw Error("error while writing " + shown + ": " + std::strerror(errno));
}

bool process_is_alive(long pid) {
  return pid > 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH);
}

void fsync_path(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

std::string trim(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t\r");
  if (begin == std::string::npos) return "";
  return s.substr(begin, s.find_last_not_of(" \t\r") - begin + 1);
}

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream stream(line);
  for (std::string field; std::getline(stream, field, ',');) fields.push_back(trim(field));
  if (!line.empty() && line.back() == ',') fields.push_back("");
  return fields;
}

}  // namespace

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (const char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

void make_directories(const std::string& dir) {
  if (dir.empty()) return;
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) throw Error("cannot create directory " + dir + ": " + error.message());
}

void write_file_plain(const std::string& path, const void* data, size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw Error("cannot write " + path + ": " + std::strerror(errno));
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) throw Error("error while writing " + path + ": " + std::strerror(errno));
}

void sync_filesystem(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) throw Error("cannot open " + path + " to flush it to disk: " + std::strerror(errno));
  const int result = ::syncfs(fd);
  const int error = errno;
  ::close(fd);
  if (result != 0) throw Error("cannot flush " + path + " to disk: " + std::strerror(error));
}

void rename_durably(const std::string& from, const std::string& to) {
  std::error_code error;
  std::filesystem::rename(from, to, error);
  if (error) throw Error("cannot rename " + from + " to " + to + ": " + error.message());
  const auto parent = std::filesystem::absolute(to).parent_path();
  fsync_path(parent.string());
}

void write_path_atomic(const std::string& path,
                       const std::function<void(const std::string&)>& write) {
  const WriteTarget target = resolve_write_target(path);
  if (target.direct) {
    // Written to a temporary file first all the same, so a writer that fails half-way sends
    // nothing, and writers that need a real file name (OpenCV, torch::save) work.
    const std::string temporary =
        temporary_path_for((fs::temp_directory_path() / fs::path(path).filename()).string());
    try {
      write(temporary);
      copy_into(temporary, target.path, path);
    } catch (...) {
      std::error_code ignored;
      fs::remove(temporary, ignored);
      throw;
    }
    std::error_code ignored;
    fs::remove(temporary, ignored);
    return;
  }
  const auto parent = fs::path(target.path).parent_path();
  if (!parent.empty()) make_directories(parent.string());
  const std::string temporary = temporary_path_for(target.path);
  try {
    write(temporary);
    if (!fs::exists(temporary)) throw Error("nothing was written to " + path);
    fsync_path(temporary);
    std::error_code error;
    fs::rename(temporary, target.path, error);
    if (error) throw Error("cannot write " + path + ": " + error.message());
  } catch (...) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw;
  }
  if (!parent.empty()) fsync_path(parent.string());
}

void write_string_atomic(const std::string& path, const std::string& contents) {
  write_file_atomic(path, [&](std::ostream& out) {
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
  });
}

void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& write) {
  write_path_atomic(path, [&](const std::string& temporary) {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw Error("cannot write " + path + ": " + std::strerror(errno));
    write(out);
    out.flush();
    if (!out) throw Error("error while writing " + path + ": " + std::strerror(errno));
  });
}

std::vector<std::string> remove_stale_temporaries(const std::string& dir) {
  std::vector<std::string> removed;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(dir, error)) {
    const std::string name = entry.path().filename().string();
    const auto marker = name.rfind(kTemporaryMarker);
    if (marker == std::string::npos || marker == 0) continue;
    const std::string digits = name.substr(marker + std::strlen(kTemporaryMarker));
    if (digits.empty() || digits.size() > 9 ||
        digits.find_first_not_of("0123456789") != std::string::npos)
      continue;
    if (process_is_alive(std::stol(digits)) || !entry.is_regular_file()) continue;
    std::error_code ignored;
    if (fs::remove(entry.path(), ignored)) removed.push_back(entry.path().string());
  }
  std::sort(removed.begin(), removed.end());
  return removed;
}

std::string read_file(const std::string& path, const std::string& what) {
  // The message is built only on failure: images are read this way at every training step.
  const auto failure = [&](const std::string& why) {
    return Error("cannot read " + what + " " + path + ": " + why);
  };
  // POSIX calls rather than a stream: each failure keeps its own errno, and the folder test and
  // the size are of the file opened, not of whatever the path names a moment later.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw failure(std::strerror(errno));
  const struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat info {};
  if (::fstat(fd, &info) != 0) throw failure(std::strerror(errno));
  if (S_ISDIR(info.st_mode)) throw failure("it is a folder, not a file");
  // A regular file fills a buffer of its size (one more byte, so that the read that finds its
  // end needs no larger one); anything else (a pipe, a device) grows the buffer as it comes.
  std::string bytes(S_ISREG(info.st_mode) ? static_cast<size_t>(info.st_size) + 1 : 1 << 16, '\0');
  size_t filled = 0;
  for (;;) {
    if (filled == bytes.size()) bytes.resize(2 * bytes.size());
    const ssize_t count = ::read(fd, bytes.data() + filled, bytes.size() - filled);
    if (count == 0) break;
    if (count < 0) {
      if (errno == EINTR) continue;
      throw failure(std::string("the read failed midway (") + std::strerror(errno) + ")");
    }
    filled += static_cast<size_t>(count);
  }
  bytes.resize(filled);
  return bytes;
}

CsvTable CsvTable::read(const std::string& path, const std::vector<std::string>& required) {
  std::ifstream in(path);
  if (!in) throw Error("cannot read " + path + ": " + std::strerror(errno));
  CsvTable table;
  table.path_ = path;
  std::string line;
  size_t line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (!trim(line).empty()) break;
  }
  if (trim(line).empty()) throw Error(path + ": empty file, expected a header line");
  // A UTF-8 byte order mark (spreadsheet exports write one) is not part of the first name.
  if (line_number == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
  const auto header = split_csv_line(line);
  for (size_t i = 0; i < header.size(); ++i) table.columns_[header[i]] = i;
  for (const auto& name : required)
    if (!table.columns_.count(name))
      throw Error(path + ":" + std::to_string(line_number) + ": missing column '" + name + "'");
  table.width_ = header.size();
  // Sized once from the file (its bytes and lines), so no buffer grows by doubling: with freed
  // memory kept for reuse (core/device.h), every outgrown copy would stay resident.
  {
    const std::streampos data_start = in.tellg();
    size_t bytes = 0, lines = 0;
    char chunk[1 << 16];
    while (in.read(chunk, sizeof(chunk)) || in.gcount() > 0) {
      bytes += static_cast<size_t>(in.gcount());
      lines += static_cast<size_t>(std::count(chunk, chunk + in.gcount(), '\n'));
    }
    in.clear();
    in.seekg(data_start);
    table.text_.reserve(bytes);
    table.ends_.reserve((lines + 1) * table.width_);
    table.lines_.reserve(lines + 1);
  }
  while (std::getline(in, line)) {
    ++line_number;
    if (trim(line).empty()) continue;
    const auto fields = split_csv_line(line);
    if (fields.size() != header.size())
      throw Error(path + ":" + std::to_string(line_number) + ": expected " +
                  std::to_string(header.size()) + " fields, found " +
                  std::to_string(fields.size()));
    for (const auto& field : fields) {
      table.text_ += field;
      table.ends_.push_back(table.text_.size());
    }
    table.lines_.push_back(line_number);
  }
  return table;
}

std::string CsvTable::where(size_t row) const {
  return path_ + ":" + std::to_string(lines_.at(row));
}

std::string CsvTable::text(size_t row, const std::string& column) const {
  auto it = columns_.find(column);
  if (it == columns_.end()) throw Error(path_ + ": no column '" + column + "'");
  const size_t field = row * width_ + it->second;
  const size_t begin = field == 0 ? 0 : ends_.at(field - 1);
  return text_.substr(begin, ends_.at(field) - begin);
}

double CsvTable::number(size_t row, const std::string& column) const {
  const std::string field = text(row, column);
  try {
    size_t used = 0;
    const double value = std::stod(field, &used);
    if (used == field.size()) return value;
  } catch (const std::exception&) {
  }
  throw Error(where(row) + ": column '" + column + "': not a number: '" + field + "'");
}

int64_t CsvTable::integer(size_t row, const std::string& column) const {
  const std::string field = text(row, column);
  try {
    size_t used = 0;
    const long long value = std::stoll(field, &used);
    if (used == field.size()) return value;
  } catch (const std::exception&) {
  }
  throw Error(where(row) + ": column '" + column + "': not an integer: '" + field + "'");
}

}  // namespace mvpose::core
