// The receive filters of the session's two sides: a master hears its nodes' TPDO1, SDO answers,
// EMCY and heartbeats; drives hear NMT, SYNC, the master's heartbeat, their RPDOs and SDO
// requests.
#include "wtsim/canopen/receive_ids.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>

namespace wtsim::canopen {
namespace {

using ::testing::ElementsAre;

TEST(ReceiveIds, TheMasterHearsItsNodes) {
  MasterConfig c;
  c.nodes.resize(2);
  c.nodes[0].node_id = 1;
  c.nodes[1].node_id = 9;
  c.nodes[1].commanded = false;
  c.nodes[1].pdo_mapping.configure = false;
  const Master m(c);
  EXPECT_THAT(master_receive_ids(m),
              ElementsAre(0x181, 0x581, 0x081, 0x701, 0x189, 0x589, 0x089, 0x709));
}

TEST(ReceiveIds, TheDrivesHearTheMasterAndTheirOwnObjects) {
  DriveDeviceConfig dc;
  dc.node_id = 2;
  dc.rated_torque_mnm = 20'000;
  const DriveDevice d(dc);
  const std::array<const DriveDevice*, 2> devices{&d, nullptr};
  EXPECT_THAT(device_receive_ids(16, devices),
              ElementsAre(0x000, 0x080, 0x710, 0x202, 0x302, 0x402, 0x502, 0x602));
}

}  // namespace
}  // namespace wtsim::canopen
