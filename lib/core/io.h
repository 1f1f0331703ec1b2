#pragma once

// File helpers every reader and writer uses: whole-file reads and atomic writes (nothing
// half-written on failure) whose errors name the file, and a CSV reader whose errors name the
// file, line and column.

#include <functional>
#include <map>
#include <ostream>
#include <string>
#include <vector>

namespace mvpose::core {

/// Writes through `write` into a temporary file beside `path` (`<path>.tmp.<pid>`), fsyncs, then
/// renames it onto `path`. If `write` throws or the stream fails, the temporary file is removed and
/// `path` is untouched. A symlink is written through: its final target gets the content and the
/// link stays. A device, pipe or socket (/dev/null, /dev/stdout) is written directly, once the
/// whole content was written to a temporary file. A folder is refused.
void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& write);

/// Same, with `contents` (text or bytes) as the whole file.
void write_string_atomic(const std::string& path, const std::string& contents);

/// Same, for writers that need a file name (OpenCV, torch::save): `write` gets the temporary path.
void write_path_atomic(const std::string& path,
                       const std::function<void(const std::string&)>& write);

/// The whole of a file, as bytes. Throws mvpose::Error "cannot read <what> <path>: <why>" where
/// the file is missing, a folder or unreadable (the system's reason), or a read fails midway.
std::string read_file(const std::string& path, const std::string& what = "file");

/// Writes `size` bytes to `path` directly: no temporary file and no fsync. Only for files inside
/// a folder that is itself built under a temporary name, made durable once with sync_filesystem
/// and then renamed into place. Throws mvpose::Error naming the file on failure.
void write_file_plain(const std::string& path, const void* data, size_t size);

/// Flushes everything written to the filesystem that holds `path` to disk (one syncfs instead of
/// an fsync per file); throws mvpose::Error on failure.
void sync_filesystem(const std::string& path);

/// Removes the temporary files (`<name>.tmp.<pid>`) in `dir` that processes no longer alive left
/// behind when they were killed mid-write; returns their paths.
std::vector<std::string> remove_stale_temporaries(const std::string& dir);

/// Renames `from` to `to` and fsyncs `to`'s parent folder so the rename itself is durable.
void rename_durably(const std::string& from, const std::string& to);

/// Creates `dir` and its parents; throws mvpose::Error on failure.
void make_directories(const std::string& dir);

/// `text` as a CSV field: quoted (RFC 4180) when it holds a comma, a quote or a line break.
std::string csv_field(const std::string& text);

/// A CSV file with a header line. Fields are looked up by column name. They are kept as one buffer
/// of text with their end offsets, 8 bytes per field beside its text (a string per field took 32
/// and a heap block for long ones), in buffers sized once from the file: a file of a million
/// observations holds about 80 MB, not 230.
class CsvTable {
 public:
  /// Reads the whole file; `required` columns must be in the header.
  static CsvTable read(const std::string& path, const std::vector<std::string>& required);

  size_t rows() const { return lines_.size(); }
  bool has_column(const std::string& name) const { return columns_.count(name) > 0; }
  std::string text(size_t row, const std::string& column) const;
  double number(size_t row, const std::string& column) const;
  int64_t integer(size_t row, const std::string& column) const;
  /// "file:line" of a data row, for error messages.
  std::string where(size_t row) const;
  /// The line number (from 1) of a data row in the file.
  size_t line(size_t row) const { return lines_.at(row); }

 private:
  std::string path_;
  std::map<std::string, size_t> columns_;
  size_t width_ = 0;          // fields per row (the header's)
  std::string text_;          // every field, trimmed, one after another, row by row
  std::vector<size_t> ends_;  // where each field ends in text_
  std::vector<size_t> lines_;
};

}  // namespace mvpose::core
