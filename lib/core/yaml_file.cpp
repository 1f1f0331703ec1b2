#include "core/yaml_file.h"

#include "core/error.h"
#include "core/io.h"

namespace mvpose::core {

YAML::Node load_yaml_file(const std::string& path, const std::string& what,
                          const std::string& syntax) {
  const std::string text = read_file(path, what);
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(path + ":" + std::to_string(e.mark.line + 1) + ": not valid " + syntax + ": " +
                e.msg);
  }
}

}  // namespace mvpose::core
