// The bus log's line (candump -L): what the real-time programs write reads back as the frame,
// candump's other forms (extended ids, remote frames, CAN FD) are read, and every malformed line
// is refused with what was expected.
#include "wtsim/canopen/candump.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

namespace wtsim::canopen {
namespace {

using ::testing::HasSubstr;

TEST(Candump, WritesTheFrameAsCandumpDoes) {
  can::Frame f;
  f.id = 0x181;
  f.len = 8;
  const std::uint8_t bytes[8] = {0x27, 0x00, 0xE8, 0x03, 0x00, 0x00, 0xFE, 0xFF};
  for (int i = 0; i < 8; ++i) f.data[i] = bytes[i];
  char buf[128];
  const int n = format_candump_line(buf, sizeof buf, 1'700'000'000'123'456'789, "vcan0", f);
  EXPECT_EQ(std::string(buf, static_cast<std::size_t>(n)),
            "(1700000000.123456) vcan0 181#2700E8030000FEFF");
  can::Frame sync;
  sync.id = 0x080;
  EXPECT_EQ(std::string(buf, static_cast<std::size_t>(format_candump_line(
                                 buf, sizeof buf, 5'000'001'000, "can0", sync))),
            "(5.000001) can0 080#");
}

TEST(Candump, ReadsBackWhatItWrites) {
  can::Frame f;
  f.id = 0x201;
  f.len = 4;
  f.data[0] = 0x0F;
  f.data[2] = 0x9C;
  f.data[3] = 0xFF;
  char buf[128];
  const int n = format_candump_line(buf, sizeof buf, 1'700'000'000'250'000'000, "vcan0", f);
  CandumpLine l;
  ASSERT_EQ(parse_candump_line(std::string(buf, static_cast<std::size_t>(n)), l), "");
  EXPECT_EQ(l.sec, 1'700'000'000);
  EXPECT_DOUBLE_EQ(l.frac, 0.25);
  EXPECT_EQ(l.id, 0x201u);
  EXPECT_FALSE(l.extended);
  EXPECT_FALSE(l.rtr);
  ASSERT_EQ(l.len, 4);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(l.data[i], f.data[i]) << i;
}

TEST(Candump, ReadsCandumpsOtherForms) {
  CandumpLine l;
  ASSERT_EQ(parse_candump_line("  (12.5)\tcan1 18FF0102#0102  trailing", l), "");
  EXPECT_TRUE(l.extended);
  EXPECT_EQ(l.id, 0x18FF0102u);
  EXPECT_EQ(l.len, 2);
  ASSERT_EQ(parse_candump_line("(1.0) vcan0 701#R", l), "");
  EXPECT_TRUE(l.rtr);
  EXPECT_EQ(l.len, 0);
  std::string fd = "(1.0) vcan0 123##1";
  for (int i = 0; i < 64; ++i) fd += "AB";
  ASSERT_EQ(parse_candump_line(fd, l), "");
  EXPECT_EQ(l.len, 64);
  EXPECT_EQ(l.data[63], 0xAB);
}

TEST(Candump, RefusesWhatIsNotAFrame) {
  CandumpLine l;
  EXPECT_THAT(parse_candump_line("181#00", l), HasSubstr("expected a candump -L line"));
  EXPECT_THAT(parse_candump_line("(17) vcan0 181#00", l), HasSubstr("expected (seconds.fraction)"));
  EXPECT_THAT(parse_candump_line("(1.2x) vcan0 181#00", l), HasSubstr("expected digits"));
  EXPECT_EQ(parse_candump_line("(1.2)", l), "no interface after the timestamp");
  EXPECT_THAT(parse_candump_line("(1.2) vcan0 18100", l), HasSubstr("expected ID#DATA"));
  EXPECT_THAT(parse_candump_line("(1.2) vcan0 18#00", l), HasSubstr("hex digit id"));
  EXPECT_EQ(parse_candump_line("(1.2) vcan0 18G#00", l), "frame '18G#00': the id is not hex");
  EXPECT_THAT(parse_candump_line("(1.2) vcan0 800#00", l), HasSubstr("id above 0x7FF"));
  EXPECT_THAT(parse_candump_line("(1.2) vcan0 181#000", l), HasSubstr("odd number"));
  EXPECT_THAT(parse_candump_line("(1.2) vcan0 181#0G", l), HasSubstr("the data is not hex"));
  EXPECT_THAT(parse_candump_line("(1.2) vcan0 181#000102030405060708", l),
              HasSubstr("more than 8 data bytes"));
  EXPECT_THAT(parse_candump_line("(1.2) vcan0 181##", l), HasSubstr("expected ID##<flags>DATA"));
  // Not hex and too long: the hex is what is said.
  EXPECT_THAT(parse_candump_line("(1.2) vcan0 181#00010203040506070G", l),
              HasSubstr("the data is not hex"));
}

}  // namespace
}  // namespace wtsim::canopen
