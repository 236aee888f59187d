#pragma once
// The COB-IDs each side of the CANopen session receives, for a transport's receive filter
// (SocketCAN's CAN_RAW_FILTER in the real-time programs): the rest of the bus is never read.
// Setup code (allocates).

#include <cstdint>
#include <span>
#include <vector>

#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/canopen/master.hpp"

namespace wtsim::canopen {

// A master, from each of its nodes: TPDO1 (0x180 + id), SDO responses (0x580 + id), EMCY
// (0x080 + id), heartbeat and boot-up (0x700 + id).
std::vector<std::uint32_t> master_receive_ids(const Master& master);

// Drives on one bus: NMT (0x000), SYNC (0x080), the master's heartbeat (0x700 + master_node), and
// each device's RPDO1..4 (0x200..0x500 + id) and SDO requests (0x600 + id); null devices skipped.
std::vector<std::uint32_t> device_receive_ids(std::uint8_t master_node,
                                              std::span<const DriveDevice* const> devices);

}  // namespace wtsim::canopen
