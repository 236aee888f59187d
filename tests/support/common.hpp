#pragma once
// What many tests share, defined once: the checkout's files they read, the clock's unit, Table 1's
// control period and the dictionary entry the CANopen tests build their dictionaries from. (The
// test programs are unity builds: two files' private copies of one name would collide.)
// WTSIM_SOURCE_DIR is the checkout, defined by the test programs' targets.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "wtsim/canopen/object_dictionary.hpp"

namespace wtsim::test {

inline const std::string kSource = WTSIM_SOURCE_DIR;
inline const std::string kTable1 = kSource + "/config/scenarios/table1.yaml";
inline const std::string kAcme = kSource + "/config/can/acme-ax35.eds";

inline constexpr std::int64_t kMs = 1'000'000;  // one millisecond in nanoseconds
inline constexpr double kPeriod = 0.04;         // Table 1's control period T (s)

inline canopen::EntrySpec spec(std::string name, canopen::DataType t, canopen::Access a,
                               std::int64_t def = 0, bool mappable = false) {
  return canopen::entry_spec(std::move(name), t, a, def, mappable);
}

// A list of problems, one per line, for a failure message.
inline std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += "\n  " + x;
  return s;
}

}  // namespace wtsim::test
