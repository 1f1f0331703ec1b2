#include "core/options.h"

#include <limits>

namespace mvpose::core {

std::string option_path(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

void OptionBinder::operator()(const std::string& key, bool& value, const std::string& doc) {
  bind_value(key, value, doc, &Schema::add_bool, &Config::get_bool);
}

void OptionBinder::operator()(const std::string& key, int64_t& value, const std::string& doc) {
  bind_value(key, value, doc, &Schema::add_int, &Config::get_int);
}

void OptionBinder::operator()(const std::string& key, double& value, const std::string& doc) {
  bind_value(key, value, doc, &Schema::add_float, &Config::get_float);
}

void OptionBinder::operator()(const std::string& key, std::vector<int64_t>& value,
                              const std::string& doc) {
  bind_value(key, value, doc, &Schema::add_int_list, &Config::get_int_list);
}

void OptionBinder::operator()(const std::string& key, std::vector<double>& value,
                              const std::string& doc) {
  bind_value(key, value, doc, &Schema::add_float_list, &Config::get_float_list);
}

void OptionBinder::operator()(const std::string& key, std::vector<std::string>& value,
                              const std::string& doc) {
  bind_value(key, value, doc, &Schema::add_string_list, &Config::get_string_list);
}

// The fields whose config value needs a range check or carries choices.

void OptionBinder::operator()(const std::string& key, int& value, const std::string& doc) {
  const std::string path = option_path(prefix_, key);
  if (schema_) {
    schema_->add_int(path, value, doc);
    return;
  }
  const int64_t wide = config_->get_int(path);
  if (wide < std::numeric_limits<int>::min() || wide > std::numeric_limits<int>::max())
    throw Error(path + " must fit in 32 bits, got " + std::to_string(wide));
  value = static_cast<int>(wide);
}

void OptionBinder::operator()(const std::string& key, uint64_t& value, const std::string& doc) {
  const std::string path = option_path(prefix_, key);
  if (schema_) {
    schema_->add_int(path, static_cast<int64_t>(value), doc);
    return;
  }
  const int64_t wide = config_->get_int(path);
  if (wide < 0) throw Error(path + " must be >= 0, got " + std::to_string(wide));
  value = static_cast<uint64_t>(wide);
}

void OptionBinder::operator()(const std::string& key, std::string& value, const std::string& doc,
                              std::vector<std::string> choices) {
  const std::string path = option_path(prefix_, key);
  if (schema_)
    schema_->add_string(path, value, doc, std::move(choices));
  else
    value = config_->get_string(path);
}

}  // namespace mvpose::core
