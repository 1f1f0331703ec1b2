#include "core/config.h"

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "core/error.h"
#include "core/io.h"
#include "core/yaml_file.h"
#include "core/yaml_keys.h"

namespace mvpose::core {
namespace {

size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string where(const std::string& file, const YAML::Node& node) {
  if (file.empty()) return "";
  std::ostringstream out;
  out << file;
  if (node.Mark().line >= 0) out << ":" << node.Mark().line + 1;
  out << ": ";
  return out.str();
}

template <typename T>
bool scalar_is(const YAML::Node& node) {
  if (!node.IsScalar()) return false;
  T value;
  return YAML::convert<T>::decode(node, value);
}

bool is_int(const YAML::Node& node) { return scalar_is<int64_t>(node); }
bool is_float(const YAML::Node& node) { return scalar_is<double>(node); }

bool matches(const YAML::Node& node, ValueType type) {
  auto all = [&](auto predicate) {
    if (!node.IsSequence()) return false;
    for (const auto& item : node)
      if (!predicate(item)) return false;
    return true;
  };
  switch (type) {
    case ValueType::kBool:
      return scalar_is<bool>(node);
    case ValueType::kInt:
      return is_int(node);
    case ValueType::kFloat:
      return is_float(node);
    case ValueType::kString:
      return node.IsScalar();
    case ValueType::kIntList:
      return all(is_int);
    case ValueType::kFloatList:
      return all(is_float);
    case ValueType::kStringList:
      return all([](const YAML::Node& n) { return n.IsScalar(); });
  }
  return false;
}

}  // namespace

std::string to_string(ValueType type) {
  switch (type) {
    case ValueType::kBool:
      return "bool";
    case ValueType::kInt:
      return "int";
    case ValueType::kFloat:
      return "float";
    case ValueType::kString:
      return "string";
    case ValueType::kIntList:
      return "list of int";
    case ValueType::kFloatList:
      return "list of float";
    case ValueType::kStringList:
      return "list of string";
  }
  return "?";
}

Schema& Schema::add(OptionSpec spec) {
  if (index_.count(spec.path))
    throw Error("config schema: option '" + spec.path + "' declared twice");
  index_[spec.path] = options_.size();
  options_.push_back(std::move(spec));
  return *this;
}

Schema& Schema::add_bool(const std::string& path, bool value, const std::string& doc) {
  return add({path, ValueType::kBool, YAML::Node(value), doc, {}});
}
Schema& Schema::add_int(const std::string& path, int64_t value, const std::string& doc) {
  return add({path, ValueType::kInt, YAML::Node(value), doc, {}});
}
Schema& Schema::add_float(const std::string& path, double value, const std::string& doc) {
  return add({path, ValueType::kFloat, YAML::Node(value), doc, {}});
}
Schema& Schema::add_string(const std::string& path, const std::string& value,
                           const std::string& doc, std::vector<std::string> choices) {
  return add({path, ValueType::kString, YAML::Node(value), doc, std::move(choices)});
}
Schema& Schema::add_int_list(const std::string& path, const std::vector<int64_t>& value,
                             const std::string& doc) {
  YAML::Node node(YAML::NodeType::Sequence);
  for (auto v : value) node.push_back(v);
  return add({path, ValueType::kIntList, node, doc, {}});
}
Schema& Schema::add_float_list(const std::string& path, const std::vector<double>& value,
                               const std::string& doc) {
  YAML::Node node(YAML::NodeType::Sequence);
  for (auto v : value) node.push_back(v);
  return add({path, ValueType::kFloatList, node, doc, {}});
}
Schema& Schema::add_string_list(const std::string& path, const std::vector<std::string>& value,
                                const std::string& doc) {
  YAML::Node node(YAML::NodeType::Sequence);
  for (const auto& v : value) node.push_back(v);
  return add({path, ValueType::kStringList, node, doc, {}});
}

Schema& Schema::add_alias(const std::string& old_path, const std::string& path) {
  if (!find(path))
    throw Error("config schema: alias '" + old_path + "' names '" + path + "', not declared");
  if (find(old_path) || aliases_.count(old_path))
    throw Error("config schema: alias '" + old_path + "' is already a key");
  aliases_[old_path] = path;
  return *this;
}

Schema& Schema::add_saved_default(const std::string& path, const std::string& value) {
  const OptionSpec* option = find(path);
  if (!option || option->type != ValueType::kString)
    throw Error("config schema: saved default for '" + path + "', not a declared string option");
  if (!option->choices.empty() &&
      std::find(option->choices.begin(), option->choices.end(), value) == option->choices.end())
    throw Error("config schema: saved default '" + value + "' is not a choice of '" + path + "'");
  saved_defaults_[path] = YAML::Node(value);
  return *this;
}

const OptionSpec* Schema::find_alias(const std::string& old_path) const {
  auto it = aliases_.find(old_path);
  return it == aliases_.end() ? nullptr : find(it->second);
}

const OptionSpec* Schema::find(const std::string& path) const {
  auto it = index_.find(path);
  return it == index_.end() ? nullptr : &options_[it->second];
}

bool Schema::is_section(const std::string& path) const {
  const std::string prefix = path + ".";
  for (const auto& option : options_)
    if (option.path.compare(0, prefix.size(), prefix) == 0) return true;
  for (const auto& [old_path, path] : aliases_)
    if (old_path.compare(0, prefix.size(), prefix) == 0) return true;
  return false;
}

std::string Schema::nearest(const std::string& path) const {
  std::string best;
  size_t best_distance = std::string::npos;
  for (const auto& option : options_) {
    const size_t d = edit_distance(path, option.path);
    if (d < best_distance) best_distance = d, best = option.path;
  }
  return best;
}

Config Config::resolve(const Schema& schema, const std::string& file,
                       const std::vector<std::string>& overrides) {
  Config config(schema);
  for (const auto& option : schema.options())
    config.values_[option.path] = YAML::Clone(option.default_value);
  if (!file.empty()) config.merge_file(file, 0);
  config.apply_overrides(overrides);
  return config;
}

Config Config::from_yaml_text(const Schema& schema, const std::string& text,
                              const std::string& origin,
                              const std::vector<std::string>& overrides) {
  YAML::Node tree;
  try {
    tree = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(origin + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  }
  if (!tree.IsNull() && !tree.IsMap()) throw Error(origin + ": the saved config is not a mapping");
  Config config = resolve(schema);
  for (const auto& [path, value] : schema.saved_defaults())
    config.values_[path] = YAML::Clone(value);
  ++config.source_;
  if (!tree.IsNull()) config.merge_tree(tree, "", origin);
  config.apply_overrides(overrides);
  return config;
}

Override Override::parse(const std::string& text) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    throw Error("command-line override '" + text + "': expected key.sub=value");
  return {text.substr(0, eq), text.substr(eq + 1)};
}

void Config::apply_overrides(const std::vector<std::string>& overrides) {
  for (const auto& override_text : overrides) {
    const Override parsed = Override::parse(override_text);
    set(parsed.key, parsed.value, "command-line override '" + override_text + "'");
  }
}

void Config::merge_file(const std::string& file, int depth) {
  if (depth > 16) throw Error(file + ": _base_ chain deeper than 16 (a cycle?)");
  if (!std::filesystem::exists(file)) throw Error("config file not found: " + file);
  const YAML::Node tree = load_yaml_file(file, "config file");
  if (tree.IsNull()) return;
  if (!tree.IsMap()) throw Error(file + ": the top level of a config must be a mapping");
  if (const auto base = tree["_base_"]) {
    std::vector<YAML::Node> bases;  // the nodes themselves, whose marks give the line
    if (base.IsSequence())
      for (const auto& b : base) bases.push_back(b);
    else
      bases.push_back(base);
    for (const auto& b : bases) {
      if (!b.IsScalar())
        throw Error(where(file, b) + "_base_ must be a file name or a list of file names");
      const auto base_path =
          (std::filesystem::path(file).parent_path() / b.as<std::string>()).lexically_normal();
      if (!std::filesystem::exists(base_path))
        throw Error(where(file, b) + "_base_ '" + b.as<std::string>() + "' not found (" +
                    base_path.string() + ")");
      merge_file(base_path.string(), depth + 1);
    }
  }
  try {
    ++source_;
    merge_tree(tree, "", file);
  } catch (const YAML::Exception& e) {
    // A shape the checks above did not foresee: still an error naming the file and line.
    throw Error(file + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

void Config::merge_tree(const YAML::Node& tree, const std::string& prefix,
                        const std::string& file) {
  if (const auto bad = first_bad_key(tree)) {
    if (!bad->repeated)
      throw Error(where(file, bad->key) + "a key must be a name, not a list or a mapping");
    const std::string key = bad->key.Scalar();
    throw Error(where(file, bad->key) + "key '" + (prefix.empty() ? key : prefix + "." + key) +
                "' is given twice in this mapping");
  }
  for (const auto& entry : tree) {
    const std::string key = entry.first.as<std::string>();
    if (prefix.empty() && key == "_base_") continue;
    const std::string path = prefix.empty() ? key : prefix + "." + key;
    if (schema_.find(path) || schema_.find_alias(path)) {
      assign_named(path, entry.second, where(file, entry.first));
    } else if (schema_.is_section(path)) {
      if (!entry.second.IsMap())
        throw Error(where(file, entry.first) + "'" + path + "' is a section; expected a mapping");
      merge_tree(entry.second, path, file);
    } else {
      throw Error(where(file, entry.first) + "unknown key '" + path + "' (did you mean '" +
                  schema_.nearest(path) + "'?)");
    }
  }
}

void Config::set(const std::string& path, const std::string& yaml_value,
                 const std::string& origin) {
  if (!schema_.find(path) && !schema_.find_alias(path))
    throw Error(origin + ": unknown key '" + path + "' (did you mean '" + schema_.nearest(path) +
                "'?)");
  YAML::Node node;
  try {
    node = YAML::Load(yaml_value);
  } catch (const YAML::Exception& e) {
    throw Error(origin + ": cannot parse value '" + yaml_value + "': " + e.msg);
  }
  if (node.IsNull()) node = YAML::Node(yaml_value);  // an empty string stays a string
  ++source_;
  assign_named(path, node, origin + ": ");
}

void Config::assign_named(const std::string& key, const YAML::Node& node,
                          const std::string& origin) {
  const OptionSpec* alias_of = schema_.find_alias(key);
  const std::string path = alias_of ? alias_of->path : key;
  const auto given = given_.find(path);
  if (given != given_.end() && given->second.source == source_ && given->second.key != key &&
      YAML::Dump(values_.at(path)) != YAML::Dump(node))
    throw Error(origin + "key '" + key + "' is '" + YAML::Dump(node) + "' but " +
                given->second.origin + "key '" + given->second.key + "' is '" +
                YAML::Dump(values_.at(path)) + "'; '" + (alias_of ? key : given->second.key) +
                "' is an old name of '" + path + "': give one of them");
  assign(path, node, origin);
  given_[path] = {key, origin, source_};
}

void Config::assign(const std::string& path, const YAML::Node& node, const std::string& origin) {
  const OptionSpec& spec = *schema_.find(path);
  if (!matches(node, spec.type)) {
    std::ostringstream shown;
    shown << YAML::Dump(node);
    throw Error(origin + "key '" + path + "' expects " + to_string(spec.type) + ", got '" +
                shown.str() + "'");
  }
  if (!spec.choices.empty()) {
    const auto value = node.as<std::string>();
    if (std::find(spec.choices.begin(), spec.choices.end(), value) == spec.choices.end()) {
      std::string list;
      for (const auto& c : spec.choices) list += (list.empty() ? "" : "|") + c;
      throw Error(origin + "key '" + path + "' must be one of " + list + ", got '" + value + "'");
    }
  }
  values_[path] = YAML::Clone(node);
}

const YAML::Node& Config::value(const std::string& path, ValueType expected) const {
  const OptionSpec* spec = schema_.find(path);
  if (!spec) throw Error("config: option '" + path + "' is not declared for this command");
  if (spec->type != expected)
    throw Error("config: option '" + path + "' is " + to_string(spec->type) + ", read as " +
                to_string(expected));
  return values_.at(path);
}

bool Config::get_bool(const std::string& path) const {
  return value(path, ValueType::kBool).as<bool>();
}
int64_t Config::get_int(const std::string& path) const {
  return value(path, ValueType::kInt).as<int64_t>();
}
double Config::get_float(const std::string& path) const {
  return value(path, ValueType::kFloat).as<double>();
}
std::string Config::get_string(const std::string& path) const {
  return value(path, ValueType::kString).as<std::string>();
}
std::vector<int64_t> Config::get_int_list(const std::string& path) const {
  return value(path, ValueType::kIntList).as<std::vector<int64_t>>();
}
std::vector<double> Config::get_float_list(const std::string& path) const {
  return value(path, ValueType::kFloatList).as<std::vector<double>>();
}
std::vector<std::string> Config::get_string_list(const std::string& path) const {
  return value(path, ValueType::kStringList).as<std::vector<std::string>>();
}

std::string Config::to_yaml(bool with_docs) const {
  // Nested mappings in declaration order, a comment per key with its doc line.
  YAML::Emitter out;
  out << YAML::BeginMap;
  std::vector<std::string> open;  // currently open sections
  for (const auto& option : schema_.options()) {
    std::vector<std::string> parts;
    std::stringstream split(option.path);
    for (std::string part; std::getline(split, part, '.');) parts.push_back(part);
    size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common])
      ++common;
    while (open.size() > common) out << YAML::EndMap, open.pop_back();
    for (size_t i = common; i + 1 < parts.size(); ++i) {
      out << YAML::Key << parts[i] << YAML::Value << YAML::BeginMap;
      open.push_back(parts[i]);
    }
    out << YAML::Key << parts.back() << YAML::Value;
    const YAML::Node& v = values_.at(option.path);
    if (v.IsSequence()) {
      // Item by item: an empty node would leave the Flow manipulator pending, and the next
      // section would then be written as a flow mapping.
      out << YAML::Flow << YAML::BeginSeq;
      for (const auto& item : v) out << item;
      out << YAML::EndSeq;
    } else {
      out << v;
    }
    if (with_docs && !option.doc.empty()) out << YAML::Comment(option.doc);
  }
  while (!open.empty()) out << YAML::EndMap, open.pop_back();
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

void Config::save(const std::string& path) const { write_string_atomic(path, to_yaml()); }

}  // namespace mvpose::core
