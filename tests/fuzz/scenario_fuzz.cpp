// libFuzzer target: hostile YAML through the scenario and campaign-override loader. The only
// acceptable failure is a ConfigError (which names file, line and key); anything else escaping,
// or a crash, is a finding.
#include <cstdint>
#include <string>

#include "wtsim/config/scenario.hpp"
#include "wtsim/config/yaml_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception&) {
    return 0;  // load_yaml_file turns this into a ConfigError with the position
  }
  if (!root.IsMap()) return 0;
  try {
    wtsim::config::read_scenario(root, "fuzz.yaml", {});
  } catch (const wtsim::config::ConfigError&) {
  }
  return 0;
}
