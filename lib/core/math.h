#pragma once

// Constants every layer uses. M_PI is POSIX, not C++17, so mvpose defines its own.

namespace mvpose::core {

constexpr double kPi = 3.14159265358979323846;

}  // namespace mvpose::core
