// Precompiled header for the library, the CLI and the tests: torch/torch.h alone costs seconds per
// translation unit, so every target compiles it once. Include what you use in each file all the
// same; this header only makes it cheap.
#pragma once

#include <spdlog/spdlog.h>
#include <torch/torch.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>
