#pragma once

// A small JSON writer for result files and metric logs: objects, arrays, numbers, strings.
// Non-finite numbers have no JSON spelling and are written as null, so every file it writes is
// read by any JSON parser (Python's json.load included).

#include <cstdint>
#include <string>
#include <vector>

namespace mvpose::core {

class JsonWriter {
 public:
  /// `indent` > 0 pretty-prints with that many spaces; 0 writes one line (for JSON Lines).
  explicit JsonWriter(int indent = 2) : indent_(indent) {}

  JsonWriter& begin_object();
  JsonWriter& end_object();
  JsonWriter& begin_array();
  JsonWriter& end_array();
  /// The key of the next value; only inside an object.
  JsonWriter& key(const std::string& name);
  JsonWriter& value(double number);
  JsonWriter& value(int64_t number);
  JsonWriter& value(int number) { return value(static_cast<int64_t>(number)); }
  JsonWriter& value(bool flag);
  JsonWriter& value(const std::string& text);
  JsonWriter& value(const char* text) { return value(std::string(text)); }
  JsonWriter& null();

  /// The document; throws mvpose::Error when an object or array is still open.
  std::string str() const;

 private:
  void before_value();
  void newline();
  int indent_;
  std::string out_;
  /// Open containers: '{' or '['; and whether each has an element yet.
  std::vector<char> open_;
  std::vector<bool> has_element_;
  bool after_key_ = false;
};

/// `number` with the fewest of 15 or 17 significant digits that read back as the same double.
std::string format_number(double number);

/// `text` as a quoted JSON string, with control characters (DEL included), quotes and
/// backslashes escaped: also a YAML double-quoted scalar that reads back as `text`.
std::string json_quote(const std::string& text);

}  // namespace mvpose::core
