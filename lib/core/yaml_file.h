#pragma once

// Reading a YAML (or JSON: JSON is YAML too) file into its tree, with errors that name the file,
// and the line where it does not parse: for every reader of user YAML (configs, rigs, dataset
// labels, results, calibrations).

#include <yaml-cpp/yaml.h>

#include <string>

namespace mvpose::core {

/// The tree of the file at `path`. Throws mvpose::Error "cannot read <what> <path>: <why>" where
/// it cannot be read (read_file), "<path>:<line>: not valid <syntax>: <message>" where it does not
/// parse.
YAML::Node load_yaml_file(const std::string& path, const std::string& what,
                          const std::string& syntax = "YAML");

}  // namespace mvpose::core
