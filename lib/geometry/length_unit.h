#pragma once

// The world units of length a rig file may state (`unit: m`) and the rig importers accept
// (`--unit`): inside mvpose the world is in millimetres, and these say how far from it a file is.

#include "core/enum_names.h"

namespace mvpose::geometry {

enum class LengthUnit { kMillimetre, kCentimetre, kMetre };
constexpr core::EnumName<LengthUnit> kLengthUnitNames[] = {
    {LengthUnit::kMillimetre, "mm"}, {LengthUnit::kCentimetre, "cm"}, {LengthUnit::kMetre, "m"}};
constexpr const auto& enum_names(LengthUnit) { return kLengthUnitNames; }

/// Millimetres per `unit`.
constexpr double millimetres_per(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kMillimetre:
      return 1.0;
    case LengthUnit::kCentimetre:
      return 10.0;
    case LengthUnit::kMetre:
      return 1000.0;
  }
  return 1.0;
}

}  // namespace mvpose::geometry
