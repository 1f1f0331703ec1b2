#pragma once

// One name table per enum gives its parse, its to-string and the choices a config schema lists
// (COLMAP's MAKE_ENUM_CLASS does the same with a macro). An enum E opts in with a table and a
// function that returns it, both in E's own namespace so that argument-dependent lookup finds
// them:
//
//   enum class FusionKind { kBaseline, kFusion, kCanonical };
//   constexpr core::EnumName<FusionKind> kFusionKindNames[] = {
//       {FusionKind::kBaseline, "baseline"}, {FusionKind::kFusion, "fusion"}, ...};
//   constexpr const auto& enum_names(FusionKind) { return kFusionKindNames; }
//
// A value may have several names (an alias kept for old files): enum_name() gives the first.

#include <string>
#include <type_traits>
#include <vector>

#include "core/error.h"

namespace mvpose::core {

template <typename E>
struct EnumName {
  E value;
  const char* name;
};

/// True for an enum with a name table.
template <typename E, typename = void>
struct HasEnumNames : std::false_type {};
template <typename E>
struct HasEnumNames<E, std::void_t<decltype(enum_names(E{}))>> : std::is_enum<E> {};

/// Every accepted name of E, in table order.
template <typename E>
std::vector<std::string> enum_choices() {
  std::vector<std::string> names;
  for (const auto& entry : enum_names(E{})) names.emplace_back(entry.name);
  return names;
}

/// The (first) name of `value`.
template <typename E>
std::string enum_name(E value) {
  for (const auto& entry : enum_names(E{}))
    if (entry.value == value) return entry.name;
  throw Error("enum value " + std::to_string(static_cast<long long>(value)) +
              " has no name in its table");
}

/// The value named `name`; throws mvpose::Error "<what>: unknown value 'x' (a|b|c)".
template <typename E>
E parse_enum(const std::string& name, const std::string& what) {
  for (const auto& entry : enum_names(E{}))
    if (name == entry.name) return entry.value;
  std::string list;
  for (const auto& choice : enum_choices<E>()) list += (list.empty() ? "" : "|") + choice;
  throw Error(what + ": unknown value '" + name + "' (" + list + ")");
}

}  // namespace mvpose::core
