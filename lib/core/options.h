#pragma once

// Options bound once. An options struct lists each of its config keys in one line of a `bind`
// member template, with the field it fills and a doc line; the struct's own initialiser is the
// default (COLMAP's OptionManager binds fields the same way):
//
//   struct DltOptions {
//     int64_t iterations = 2;
//     ...
//     template <typename Binder>
//     void bind(Binder& b) {
//       b("iterations", iterations, "shifted inverse iterations T (Algorithm 1)");
//       ...
//     }
//     void check() const;  // throws mvpose::Error("<key> ...") for a bad value
//   };
//
// core::declare_options<DltOptions>(schema, "model.dlt") then declares model.dlt.iterations
// with the default 2, and core::read_options<DltOptions>(config, "model.dlt") reads it back and
// runs check(), whose message gets the section's prefix ("model.dlt.iterations must be ...").
// `b.section("backbone", backbone)` binds a nested options struct under a sub-key; an enum field
// is a string option whose choices come from its name table (core/enum_names.h).

#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/config.h"
#include "core/enum_names.h"
#include "core/error.h"

namespace mvpose::core {

/// `prefix.key`, or `key` when the prefix is empty.
std::string option_path(const std::string& prefix, const std::string& key);

/// True for an options struct with a `check() const`.
template <typename T, typename = void>
struct HasCheck : std::false_type {};
template <typename T>
struct HasCheck<T, std::void_t<decltype(std::declval<const T&>().check())>> : std::true_type {};

/// Runs options.check() (when the struct has one); its message, which starts with the key
/// relative to the section, gets the section's prefix.
template <typename Options>
void check_options(const Options& options, const std::string& prefix) {
  if constexpr (HasCheck<Options>::value) {
    try {
      options.check();
    } catch (const Error& e) {
      throw Error(option_path(prefix, e.what()));
    }
  }
}

/// Binds each field to its key under a prefix: declares it in a Schema (the field's value is the
/// default) or fills it from a resolved Config. An options struct's `bind` is written once for
/// both.
class OptionBinder {
 public:
  /// Declares the fields it is given in `schema`.
  OptionBinder(Schema& schema, std::string prefix) : schema_(&schema), prefix_(std::move(prefix)) {}
  /// Reads the fields it is given from `config`.
  OptionBinder(const Config& config, std::string prefix)
      : config_(&config), prefix_(std::move(prefix)) {}

  void operator()(const std::string& key, bool& value, const std::string& doc);
  /// Reading throws mvpose::Error naming the key when the value does not fit an int (a default,
  /// being the field's own value, always fits).
  void operator()(const std::string& key, int& value, const std::string& doc);
  void operator()(const std::string& key, int64_t& value, const std::string& doc);
  /// Reading throws mvpose::Error naming the key for a negative value.
  void operator()(const std::string& key, uint64_t& value, const std::string& doc);
  void operator()(const std::string& key, double& value, const std::string& doc);
  /// `choices` (empty: any string) are checked when the config is resolved.
  void operator()(const std::string& key, std::string& value, const std::string& doc,
                  std::vector<std::string> choices = {});
  void operator()(const std::string& key, std::vector<int64_t>& value, const std::string& doc);
  void operator()(const std::string& key, std::vector<double>& value, const std::string& doc);
  void operator()(const std::string& key, std::vector<std::string>& value, const std::string& doc);
  /// An enum is a string option whose choices are its names.
  template <typename E, typename = std::enable_if_t<HasEnumNames<E>::value>>
  void operator()(const std::string& key, E& value, const std::string& doc) {
    const std::string path = option_path(prefix_, key);
    if (schema_)
      schema_->add_string(path, enum_name(value), doc, enum_choices<E>());
    else
      value = parse_enum<E>(config_->get_string(path), path);
  }

  /// A nested options struct under `key`. Its check() is the enclosing struct's to run, as
  /// check_options(section, key), so that a struct built in code is checked the same way and its
  /// errors name the full key.
  template <typename Section>
  void section(const std::string& key, Section& section) {
    OptionBinder inner = *this;
    inner.prefix_ = option_path(prefix_, key);
    section.bind(inner);
  }

 private:
  // Declares `value` with `declare` or reads it with `read`, under prefix.key.
  template <typename T, typename Declared, typename Read>
  void bind_value(const std::string& key, T& value, const std::string& doc,
                  Schema& (Schema::*declare)(const std::string&, Declared, const std::string&),
                  Read (Config::*read)(const std::string&) const) {
    const std::string path = option_path(prefix_, key);
    if (schema_)
      (schema_->*declare)(path, value, doc);
    else
      value = (config_->*read)(path);
  }

  Schema* schema_ = nullptr;
  const Config* config_ = nullptr;
  std::string prefix_;
};

/// Declares the options of `Options` under `prefix` ("": at the top level), with `defaults`'
/// values as the defaults.
template <typename Options>
void declare_options(Schema& schema, const std::string& prefix = "", Options defaults = Options{}) {
  OptionBinder binder(schema, prefix);
  defaults.bind(binder);
}

/// Reads the options of `Options` under `prefix` (fields that are not bound keep their value in
/// `options`) and checks them; throws mvpose::Error naming the key.
template <typename Options>
Options read_options(const Config& config, const std::string& prefix = "",
                     Options options = Options{}) {
  OptionBinder binder(config, prefix);
  options.bind(binder);
  check_options(options, prefix);
  return options;
}

}  // namespace mvpose::core
