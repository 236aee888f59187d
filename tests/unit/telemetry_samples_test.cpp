// The telemetry CSV as the identification's samples: by the header's column names (any order,
// any other columns), the flags into the sample's, the torques rounded to the wire's quantum when
// asked; a field that cannot be read is refused with its line, column and name.
#include "wtsim/control/telemetry_samples.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "wtsim/control/controller_core.hpp"
#include "wtsim/control/telemetry.hpp"

namespace wtsim::control {
namespace {

using ::testing::HasSubstr;

std::vector<ident::CycleSample> read(const std::string& text, double quantum = 0.0,
                                     bool use_applied = true) {
  std::istringstream in(text);
  return read_cycle_samples(in, "run.csv", quantum, use_applied);
}

std::string error_of(const std::string& text, double quantum = 0.0) {
  try {
    read(text, quantum);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(TelemetrySamples, ReadsTheRecordsColumnsByName) {
  ControlRecord r;
  r.time_s = 0.04;
  r.speed_radps = 50.5;
  r.command_nm = 1.25;
  r.applied_torque_nm = 1.5;
  r.flags = kRecordFeedbackHeld | kRecordLimited;
  char line[512];
  format_control_record(r, line, sizeof line);
  const auto s = read(std::string(control_record_csv_header()) + ",extra\r\n" + line + ",7\r\n\n");
  ASSERT_EQ(s.size(), 1u);
  EXPECT_DOUBLE_EQ(s[0].time_s, 0.04);
  EXPECT_DOUBLE_EQ(s[0].speed_radps, 50.5);
  EXPECT_DOUBLE_EQ(s[0].command_nm, 1.25);
  EXPECT_DOUBLE_EQ(s[0].applied_nm, 1.5);
  EXPECT_TRUE(s[0].feedback_held);
  EXPECT_TRUE(s[0].limited);
  EXPECT_FALSE(s[0].faulted);
  EXPECT_FALSE(s[0].late);
  // The same as the record's own conversion.
  const ident::CycleSample c = cycle_sample(r);
  EXPECT_EQ(c.feedback_held, s[0].feedback_held);
  EXPECT_EQ(c.limited, s[0].limited);
}

// A cycle the loop marked off its time (kRecordLate): wtsim identify leaves out what it touches, as
// the loop's own estimator does.
TEST(TelemetrySamples, ReadsTheLateMark) {
  ControlRecord r;
  r.time_s = 0.04;
  r.flags = kRecordLate;
  char line[512];
  format_control_record(r, line, sizeof line);
  const auto s = read(std::string(control_record_csv_header()) + "\n" + line + "\n");
  ASSERT_EQ(s.size(), 1u);
  EXPECT_TRUE(s[0].late);
  EXPECT_FALSE(s[0].feedback_held);
  EXPECT_EQ(cycle_sample(r).late, s[0].late);
}

TEST(TelemetrySamples, AnyOrderAndTheQuantum) {
  const std::string csv =
      "flags,speed_radps,time_s,drive_torque_nm,generator_torque_nm,command_nm\n"
      "4,10,0,1.26,0.04,1.22\n"
      "0,10.1,0.04,0.94,-0.06,1.0\n";
  auto s = read(csv);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_TRUE(s[0].faulted);
  EXPECT_DOUBLE_EQ(s[0].command_nm, 1.22);
  EXPECT_TRUE(std::isnan(s[0].applied_nm));  // no applied_torque_nm column
  s = read(csv, 0.1);
  EXPECT_NEAR(s[0].command_nm, 1.3, 1e-12);  // 1.26 -> 1.3, 0.04 -> 0
  EXPECT_NEAR(s[1].command_nm, 1.0, 1e-12);  // 0.94 -> 0.9, -0.06 -> -0.1
  EXPECT_THAT(error_of("time_s,speed_radps,flags,command_nm\n0,1,0,1\n", 0.1),
              HasSubstr("run.csv:1: no column 'drive_torque_nm' in the header"));
}

TEST(TelemetrySamples, UseAppliedFalseLeavesItOut) {
  const auto s =
      read("time_s,speed_radps,flags,command_nm,applied_torque_nm\n0,1,0,2,3\n", 0.0, false);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_TRUE(std::isnan(s[0].applied_nm));
}

TEST(TelemetrySamples, RefusesWhatItCannotRead) {
  const std::string h = "time_s,speed_radps,flags,command_nm\n";
  EXPECT_EQ(error_of(""), "run.csv: is empty, expected a header");
  EXPECT_THAT(error_of("time_s,speed,flags,command_nm\n"),
              HasSubstr("run.csv:1: no column 'speed_radps' in the header"));
  EXPECT_EQ(error_of(h + "0,1,0,1\n0.04,fast,0,1\n"),
            "run.csv:3:6: column 'speed_radps': 'fast' is not a number");
  EXPECT_EQ(error_of(h + "0,inf,0,1\n"),
            "run.csv:2:3: column 'speed_radps': 'inf' is not a finite number");
  EXPECT_EQ(error_of(h + "0,1,256,1\n"),
            "run.csv:2:5: column 'flags': '256' is not a flags byte (an integer 0..255)");
  EXPECT_EQ(error_of(h + "0,1,0\n"), "run.csv:2: 3 fields, the header has 4");
  EXPECT_EQ(error_of(h + "0.04,1,0,1\n0.04,1,0,1\n"),
            "run.csv:3:1: column 'time_s': 0.04 s, not after the line before's");
  EXPECT_EQ(error_of(h + "\n"), "run.csv: no cycles after the header");
}

}  // namespace
}  // namespace wtsim::control
