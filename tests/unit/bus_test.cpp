#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "wtsim/can/in_process_bus.hpp"
#include "wtsim/can/socketcan.hpp"

namespace wtsim::can {
namespace {

using ::testing::AnyOf;
using ::testing::HasSubstr;

TEST(InProcessBus, FramesThroughTheCodec) {
  InProcessFrameBus bus;
  const Codec codec(CodecConfig{});
  FrameLink ctl(bus.controller(), codec), drv(bus.drive(), codec);
  ASSERT_EQ(ctl.send(CommandMsg{12.3456, 1.5, kControlEnable, 9}), SendStatus::kOk);
  Message m;
  ASSERT_EQ(drv.receive(m, 0), RecvStatus::kMessage);
  const auto& c = std::get<CommandMsg>(m);
  EXPECT_NEAR(c.drive_torque_nm, 12.3456, 1e-12);
  EXPECT_EQ(c.counter, 9);
  EXPECT_EQ(drv.receive(m, 0), RecvStatus::kTimeout);
  // A frame that is not ours is rejected and counted, never delivered.
  Frame junk;
  junk.id = 0x555;
  junk.len = 2;
  bus.controller().send(junk);
  ctl.send(SyncMsg{3});
  ASSERT_EQ(drv.receive(m, 0), RecvStatus::kMessage);
  EXPECT_EQ(std::get<SyncMsg>(m).counter, 3);
  EXPECT_EQ(drv.stats().rejected, 1u);
  // Refused and clamped commands are counted.
  EXPECT_EQ(ctl.send(CommandMsg{NAN, 0, 1, 1}), SendStatus::kRefused);
  EXPECT_EQ(ctl.stats().refused, 1u);
  ctl.send(CommandMsg{5000.0, 0, 1, 1});
  EXPECT_EQ(ctl.stats().clamped, 1u);
}

TEST(InProcessBus, FullQueueIsCountedNotBlocking) {
  InProcessMessageBus bus;
  std::size_t ok = 0;
  for (int i = 0; i < 100; ++i) {
    if (bus.controller().send(SyncMsg{1}) == SendStatus::kOk) ++ok;
  }
  EXPECT_EQ(ok, BoundedQueue<Message>::kCapacity);
  EXPECT_EQ(bus.controller().stats().send_buffer_full, 100 - ok);
}

TEST(SocketCan, ErrorWithoutInterfaceOrKernelSupportIsClear) {
  // On this kernel either CAN is missing altogether (EAFNOSUPPORT) or the interface does not
  // exist; both must say what to do.
  try {
    SocketCanTransport t("wtsimnope0", {0x80});
    FAIL() << "opened a CAN interface that does not exist";
  } catch (const CanSetupError& e) {
    const std::string msg = e.what();
    EXPECT_THAT(msg, HasSubstr("'wtsimnope0'"));
    EXPECT_THAT(msg, AnyOf(HasSubstr("no SocketCAN support"), HasSubstr("No such interface")));
    EXPECT_THAT(msg, HasSubstr("vcan-setup"));
  }
  EXPECT_THROW(SocketCanTransport("this-name-is-far-too-long", {}), CanSetupError);
}

}  // namespace
}  // namespace wtsim::can
