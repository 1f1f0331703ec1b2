#include "core/options.h"

#include <limits>

namespace mvpose::core {

std::string option_path(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

void SchemaBinder::operator()(const std::string& key, bool& value, const std::string& doc) {
  schema_.add_bool(option_path(prefix_, key), value, doc);
}

void SchemaBinder::operator()(const std::string& key, int& value, const std::string& doc) {
  schema_.add_int(option_path(prefix_, key), value, doc);
}

void SchemaBinder::operator()(const std::string& key, int64_t& value, const std::string& doc) {
  schema_.add_int(option_path(prefix_, key), value, doc);
}

void SchemaBinder::operator()(const std::string& key, uint64_t& value, const std::string& doc) {
  schema_.add_int(option_path(prefix_, key), static_cast<int64_t>(value), doc);
}

void SchemaBinder::operator()(const std::string& key, double& value, const std::string& doc) {
  schema_.add_float(option_path(prefix_, key), value, doc);
}

void SchemaBinder::operator()(const std::string& key, std::string& value, const std::string& doc,
                              std::vector<std::string> choices) {
  schema_.add_string(option_path(prefix_, key), value, doc, std::move(choices));
}

void SchemaBinder::operator()(const std::string& key, std::vector<int64_t>& value,
                              const std::string& doc) {
  schema_.add_int_list(option_path(prefix_, key), value, doc);
}

void SchemaBinder::operator()(const std::string& key, std::vector<double>& value,
                              const std::string& doc) {
  schema_.add_float_list(option_path(prefix_, key), value, doc);
}

void SchemaBinder::operator()(const std::string& key, std::vector<std::string>& value,
                              const std::string& doc) {
  schema_.add_string_list(option_path(prefix_, key), value, doc);
}

void ConfigReader::operator()(const std::string& key, bool& value, const std::string&) {
  value = config_.get_bool(option_path(prefix_, key));
}

void ConfigReader::operator()(const std::string& key, int& value, const std::string&) {
  const std::string path = option_path(prefix_, key);
  const int64_t read = config_.get_int(path);
  if (read < std::numeric_limits<int>::min() || read > std::numeric_limits<int>::max())
    throw Error(path + " must fit in 32 bits, got " + std::to_string(read));
  value = static_cast<int>(read);
}

void ConfigReader::operator()(const std::string& key, int64_t& value, const std::string&) {
  value = config_.get_int(option_path(prefix_, key));
}

void ConfigReader::operator()(const std::string& key, uint64_t& value, const std::string&) {
  const std::string path = option_path(prefix_, key);
  const int64_t read = config_.get_int(path);
  if (read < 0) throw Error(path + " must be >= 0, got " + std::to_string(read));
  value = static_cast<uint64_t>(read);
}

void ConfigReader::operator()(const std::string& key, double& value, const std::string&) {
  value = config_.get_float(option_path(prefix_, key));
}

void ConfigReader::operator()(const std::string& key, std::string& value, const std::string&,
                              const std::vector<std::string>&) {
  value = config_.get_string(option_path(prefix_, key));
}

void ConfigReader::operator()(const std::string& key, std::vector<int64_t>& value,
                              const std::string&) {
  value = config_.get_int_list(option_path(prefix_, key));
}

void ConfigReader::operator()(const std::string& key, std::vector<double>& value,
                              const std::string&) {
  value = config_.get_float_list(option_path(prefix_, key));
}

void ConfigReader::operator()(const std::string& key, std::vector<std::string>& value,
                              const std::string&) {
  value = config_.get_string_list(option_path(prefix_, key));
}

}  // namespace mvpose::core
