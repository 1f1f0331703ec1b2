#pragma once

// core::Config: defaults declared in code (a Schema), a YAML file on top (with `_base_`
// inheritance), `key.sub=value` overrides last. Unknown keys and wrong types fail with the key
// path, the file and line, and the nearest valid key.

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace mvpose::core {

enum class ValueType { kBool, kInt, kFloat, kString, kIntList, kFloatList, kStringList };

std::string to_string(ValueType type);

/// One declared option: its dotted path, type, default and a one-line doc.
struct OptionSpec {
  std::string path;
  ValueType type;
  YAML::Node default_value;
  std::string doc;
  /// For strings: the accepted values (empty: any).
  std::vector<std::string> choices;
};

/// Every option of a command, declared once. Components add their own section
/// (`core::declare_options<geometry::DltOptions>(schema, "dlt")`, core/options.h), so a
/// command's schema is the union of the components it wires together.
class Schema {
 public:
  Schema& add_bool(const std::string& path, bool value, const std::string& doc);
  Schema& add_int(const std::string& path, int64_t value, const std::string& doc);
  Schema& add_float(const std::string& path, double value, const std::string& doc);
  Schema& add_string(const std::string& path, const std::string& value, const std::string& doc,
                     std::vector<std::string> choices = {});
  Schema& add_int_list(const std::string& path, const std::vector<int64_t>& value,
                       const std::string& doc);
  Schema& add_float_list(const std::string& path, const std::vector<double>& value,
                         const std::string& doc);
  Schema& add_string_list(const std::string& path, const std::vector<std::string>& value,
                          const std::string& doc);

  /// An old name of the declared option `path`, still read wherever a key is (a user's config, a
  /// saved run's config, an override) and never written: a value given under it is the option's.
  /// One file or override giving both names different values is an error.
  Schema& add_alias(const std::string& old_path, const std::string& path);

  /// What a saved config (a run's, a checkpoint's or an export's, read by
  /// Config::from_yaml_text) that does not name the declared string option `path` meant: the
  /// behaviour of the version that wrote it, from before `path` existed, where that is not the
  /// option's default. A user's config without `path` gets the default.
  Schema& add_saved_default(const std::string& path, const std::string& value);
  const std::map<std::string, YAML::Node>& saved_defaults() const { return saved_defaults_; }

  const OptionSpec* find(const std::string& path) const;
  /// The option that `old_path` is an old name of, or nullptr.
  const OptionSpec* find_alias(const std::string& old_path) const;
  /// True when `path` is a declared option or a prefix (section) of one.
  bool is_section(const std::string& path) const;
  /// The declared path closest to `path` by edit distance (for "did you mean").
  std::string nearest(const std::string& path) const;
  const std::vector<OptionSpec>& options() const { return options_; }

 private:
  Schema& add(OptionSpec spec);
  std::vector<OptionSpec> options_;
  std::map<std::string, size_t> index_;
  std::map<std::string, std::string> aliases_;  // old name -> option path
  std::map<std::string, YAML::Node> saved_defaults_;
};

/// A command-line override "key.sub=value" split into its key and its value (YAML text); throws
/// mvpose::Error for text that is not of that form.
struct Override {
  std::string key;
  std::string value;
  static Override parse(const std::string& text);
};

/// A resolved configuration: every declared option has a value of its declared type.
class Config {
 public:
  /// Defaults from `schema`, then `file` (skipped when empty), then `overrides` ("a.b=value",
  /// the value parsed as YAML). Throws mvpose::Error naming the key, file and line.
  static Config resolve(const Schema& schema, const std::string& file = "",
                        const std::vector<std::string>& overrides = {});

  /// As resolve(), from YAML text that was saved by to_yaml() (a checkpoint's or an export's
  /// copy of a run's config; no `_base_`), where an option the text does not name takes its
  /// saved default (Schema::add_saved_default) if it has one. `origin` names the text in errors.
  static Config from_yaml_text(const Schema& schema, const std::string& text,
                               const std::string& origin,
                               const std::vector<std::string>& overrides = {});

  bool get_bool(const std::string& path) const;
  int64_t get_int(const std::string& path) const;
  double get_float(const std::string& path) const;
  std::string get_string(const std::string& path) const;
  std::vector<int64_t> get_int_list(const std::string& path) const;
  std::vector<double> get_float_list(const std::string& path) const;
  std::vector<std::string> get_string_list(const std::string& path) const;

  /// Sets one value after resolution (checked like an override); `origin` names who set it.
  void set(const std::string& path, const std::string& yaml_value, const std::string& origin);

  /// The resolved config as YAML, each key with its doc line as a comment.
  std::string to_yaml(bool with_docs = true) const;
  /// Writes to_yaml() atomically to `path`.
  void save(const std::string& path) const;

  const Schema& schema() const { return schema_; }

 private:
  explicit Config(Schema schema) : schema_(std::move(schema)) {}
  const YAML::Node& value(const std::string& path, ValueType expected) const;
  void assign(const std::string& path, const YAML::Node& node, const std::string& origin);
  // assign() under the name `key` (the option's path or an old name of it), refusing a value
  // that disagrees with the other name's in the same source.
  void assign_named(const std::string& key, const YAML::Node& node, const std::string& origin);
  void apply_overrides(const std::vector<std::string>& overrides);
  void merge_file(const std::string& file, int depth);
  void merge_tree(const YAML::Node& tree, const std::string& prefix, const std::string& file);

  // A value given for an option that has an old name: under which name, from where.
  struct Given {
    std::string key;
    std::string origin;
    int source;
  };

  Schema schema_;
  std::map<std::string, YAML::Node> values_;
  std::map<std::string, Given> given_;  // by option path, the last time it was given
  int source_ = 0;                      // the file, saved text or override being read
};

}  // namespace mvpose::core
