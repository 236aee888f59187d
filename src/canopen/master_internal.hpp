#pragma once
// What the files of canopen::Master (master.cpp and master_*.cpp, one job each) share; private to
// this layer's sources, not part of its interface (include/wtsim/canopen/master.hpp).
//
//   master.cpp              construction, the frame and event queues, the failure record, start()
//                           and the frames in (on_frame(): to the jobs below)
//   master_config.cpp       the mapping checks, the drive's units, the configuration's validation
//   master_describe.cpp     the names and describe(): the error in words
//   master_startup.cpp      the start-up's plan (the SDO transfers of each node) and its transfers
//   master_supervision.cpp  heartbeats, EMCY, timeouts (poll())
//   master_cycle.cpp        the cycle: SYNC, TPDO1 in, RPDO1 out, the CiA 402 walk, the stop
//   master_speed.cpp        the speed phases: the spin-up and the ramp stop in the drive's speed
//   loop

#include <cstdint>
#include <optional>

#include "wtsim/canopen/master.hpp"

namespace wtsim::canopen::master_detail {

// A mapping entry's object index and its length in bits.
constexpr std::uint16_t entry_index(std::uint32_t e) {
  return static_cast<std::uint16_t>(e >> 16);
}
constexpr std::uint8_t entry_bits(std::uint32_t e) {
  return static_cast<std::uint8_t>(e);
}

// 0x60A9 for the unit; 0 when it is no power of ten.
inline std::uint32_t velocity_unit_object(double rpm) {
  const std::optional<std::int8_t> e = velocity_unit_exponent(rpm);
  return e ? si_unit_velocity_rpm(*e) : 0u;
}

}  // namespace wtsim::canopen::master_detail
