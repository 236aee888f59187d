// libFuzzer target: OpenFAST uniform wind and two-column CSV readers.
#include <cstdint>
#include <stdexcept>
#include <string>

#include "wtsim/model/wind.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto s = wtsim::model::parse_openfast_wind(text, "fuzz.hh");
    if (s.t.size() != s.v.size() || s.t.size() < 2) __builtin_trap();
  } catch (const std::runtime_error&) {
  }
  try {
    wtsim::model::parse_wind_csv(text, "fuzz.csv");
  } catch (const std::runtime_error&) {
  }
  return 0;
}
