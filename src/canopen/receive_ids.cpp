#include "wtsim/canopen/receive_ids.hpp"

#include "wtsim/canopen/emcy.hpp"
#include "wtsim/canopen/heartbeat.hpp"
#include "wtsim/canopen/sdo.hpp"

namespace wtsim::canopen {

std::vector<std::uint32_t> master_receive_ids(const Master& master) {
  std::vector<std::uint32_t> ids;
  for (std::size_t i = 0; i < master.node_count(); ++i) {
    const std::uint8_t n = master.plan(i).node_id;
    ids.insert(ids.end(),
               {0x180u + n, sdo_response_id(n), kEmcyCobIdBase + n, kHeartbeatCobIdBase + n});
  }
  return ids;
}

std::vector<std::uint32_t> device_receive_ids(std::uint8_t master_node,
                                              std::span<const DriveDevice* const> devices) {
  std::vector<std::uint32_t> ids{0x000, kSyncCobId, kHeartbeatCobIdBase + master_node};
  for (const DriveDevice* d : devices) {
    if (d == nullptr) continue;
    const std::uint8_t n = d->config().node_id;
    ids.insert(ids.end(), {0x200u + n, 0x300u + n, 0x400u + n, 0x500u + n, sdo_request_id(n)});
  }
  return ids;
}

}  // namespace wtsim::canopen
