#pragma once

// core::Config and core::Schema by name, for headers that only pass them by reference (or return
// them): core/config.h, and with it yaml-cpp, stays out of their includers.

namespace mvpose::core {

class Config;
class Schema;

}  // namespace mvpose::core
