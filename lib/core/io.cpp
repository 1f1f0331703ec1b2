#include "core/io.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace mvpose::core {
namespace {

std::string temporary_path_for(const std::string& path) {
  return path + ".tmp." + std::to_string(::getpid());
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
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) make_directories(parent.string());
  const std::string temporary = temporary_path_for(path);
  try {
    write(temporary);
    if (!std::filesystem::exists(temporary)) throw Error("nothing was written to " + path);
    fsync_path(temporary);
    std::filesystem::rename(temporary, path);
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw;
  }
  if (!parent.empty()) fsync_path(parent.string());
}

void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& write) {
  write_path_atomic(path, [&](const std::string& temporary) {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw Error("cannot write " + path + ": " + std::strerror(errno));
    write(out);
    out.flush();
    if (!out) throw Error("error while writing " + path);
  });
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
  const auto header = split_csv_line(line);
  for (size_t i = 0; i < header.size(); ++i) table.columns_[header[i]] = i;
  for (const auto& name : required)
    if (!table.columns_.count(name))
      throw Error(path + ":" + std::to_string(line_number) + ": missing column '" + name + "'");
  while (std::getline(in, line)) {
    ++line_number;
    if (trim(line).empty()) continue;
    auto fields = split_csv_line(line);
    if (fields.size() != header.size())
      throw Error(path + ":" + std::to_string(line_number) + ": expected " +
                  std::to_string(header.size()) + " fields, found " +
                  std::to_string(fields.size()));
    table.rows_.push_back(std::move(fields));
    table.lines_.push_back(line_number);
  }
  return table;
}

std::string CsvTable::where(size_t row) const {
  return path_ + ":" + std::to_string(lines_.at(row));
}

const std::string& CsvTable::text(size_t row, const std::string& column) const {
  auto it = columns_.find(column);
  if (it == columns_.end()) throw Error(path_ + ": no column '" + column + "'");
  return rows_.at(row)[it->second];
}

double CsvTable::number(size_t row, const std::string& column) const {
  const std::string& field = text(row, column);
  try {
    size_t used = 0;
    const double value = std::stod(field, &used);
    if (used == field.size()) return value;
  } catch (const std::exception&) {
  }
  throw Error(where(row) + ": column '" + column + "': not a number: '" + field + "'");
}

int64_t CsvTable::integer(size_t row, const std::string& column) const {
  const std::string& field = text(row, column);
  try {
    size_t used = 0;
    const long long value = std::stoll(field, &used);
    if (used == field.size()) return value;
  } catch (const std::exception&) {
  }
  throw Error(where(row) + ": column '" + column + "': not an integer: '" + field + "'");
}

}  // namespace mvpose::core
