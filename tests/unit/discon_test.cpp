// The DISCON interface against the project's own test controller (support/discon_test_controller
// .cpp), whose law is documented there: its demands follow in closed form from the record's
// inputs, so a wrong record number shows.
#include "wtsim/discon/discon.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace wtsim::discon {
namespace {

using ::testing::HasSubstr;

std::string infile(const std::string& name, const std::string& extra = "") {
  const std::string path = (std::filesystem::path(::testing::TempDir()) / name).string();
  std::ofstream(path) << "# the test controller's parameters\n"
                      << "k 2.0\nrated_torque 1000.0\nref_speed 20.0\n"
                      << "kp 0.1\nki 0.05\nkk 0.5\n"
                      << extra;
  return path;
}

model::ControllerInputs inputs(double t, double speed, double pitch = 0.0) {
  model::ControllerInputs in;
  in.time_s = t;
  in.step_s = 0.04;
  in.generator_speed_radps = speed;
  in.rotor_speed_radps = speed / 10.0;
  in.pitch_rad = pitch;
  in.wind_mps = 12.0;
  in.generator_torque_nm = 100.0;
  in.electrical_power_w = 2000.0;
  return in;
}

TEST(Discon, DemandsFollowTheRecordsInputs) {
  Discon d({WTSIM_DISCON_TEST_LIB, infile("law.in"), 3});
  EXPECT_EQ(d.name(), std::filesystem::path(WTSIM_DISCON_TEST_LIB).filename().string());
  model::ControllerDemands out;
  ASSERT_TRUE(d.start(inputs(0.0, 10.0), out)) << d.message();
  EXPECT_FLOAT_EQ(static_cast<float>(out.generator_torque_nm), 200.0f);  // k w^2 = 2 x 100
  EXPECT_FLOAT_EQ(static_cast<float>(out.pitch_rad), 0.0f);              // below ref: min
  // Above the reference: I = e dt = 10 x 0.04 = 0.4, pitch = GK (kp e + ki I), GK at the last
  // demand (0): 0.1 x 10 + 0.05 x 0.4 = 1.02 rad. Torque at the rated cap.
  ASSERT_TRUE(d.step(inputs(0.04, 30.0), out)) << d.message();
  EXPECT_NEAR(out.generator_torque_nm, 1000.0, 1e-3);
  EXPECT_NEAR(out.pitch_rad, 1.02, 1e-6);
  // GK = 1 / (1 + 1.02 / 0.5); I = 0.4 + 0.4 = 0.8: pitch = GK (1 + 0.04).
  ASSERT_TRUE(d.step(inputs(0.08, 30.0, 1.02), out)) << d.message();
  EXPECT_NEAR(out.pitch_rad, (1.0 + 0.04) / (1.0 + 1.02 / 0.5), 1e-6);
  EXPECT_EQ(d.fail_flag(), 0);
}

TEST(Discon, EachInstanceHasItsOwnState) {
  // The library's state is global: two instances of one file must not share it.
  Discon a({WTSIM_DISCON_TEST_LIB, infile("a.in"), 3}),
      b({WTSIM_DISCON_TEST_LIB, infile("b.in"), 3});
  model::ControllerDemands out_a, out_b;
  ASSERT_TRUE(a.start(inputs(0.0, 30.0), out_a));
  ASSERT_TRUE(b.start(inputs(0.0, 30.0), out_b));
  for (int n = 1; n <= 20; ++n) ASSERT_TRUE(a.step(inputs(0.04 * n, 30.0), out_a));
  ASSERT_TRUE(b.step(inputs(0.04, 30.0), out_b));
  // b's own history only: started above the reference (pitch kp e = 1 rad, I = 0), one step
  // (I = 0.4): GK (kp e + ki I) with GK = 1 / (1 + 1 / 0.5).
  EXPECT_NEAR(out_b.pitch_rad, (1.0 + 0.05 * 0.4) / 3.0, 1e-6);
}

TEST(Discon, MissingLibraryNamesIt) {
  try {
    Discon d({"/nonexistent/libdiscon.so", infile("x.in"), 3});
    FAIL() << "loaded a library that is not there";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/libdiscon.so"));
    EXPECT_THAT(e.what(), HasSubstr("no such file"));
  }
}

TEST(Discon, LibraryWithoutTheEntryPointIsRefused) {
  try {
    Discon d({WTSIM_NO_DISCON_LIB, infile("x.in"), 3});
    FAIL() << "took a library without DISCON";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr(WTSIM_NO_DISCON_LIB));
    EXPECT_THAT(e.what(), HasSubstr("no symbol DISCON"));
  }
}

TEST(Discon, FailureAtInitialisationGivesItsMessage) {
  Discon d({WTSIM_DISCON_TEST_LIB, infile("fail.in", "fail_init 1\n"), 3});
  model::ControllerDemands out;
  EXPECT_FALSE(d.start(inputs(0.0, 10.0), out));
  EXPECT_LT(d.fail_flag(), 0);
  EXPECT_THAT(std::string(d.message()), HasSubstr("fail at initialisation"));
  Discon unreadable({WTSIM_DISCON_TEST_LIB, "/nonexistent/DISCON.IN", 3});
  EXPECT_FALSE(unreadable.start(inputs(0.0, 10.0), out));
  EXPECT_THAT(std::string(unreadable.message()), HasSubstr("/nonexistent/DISCON.IN"));
}

TEST(Discon, FailureDuringTheRunAndWarnings) {
  Discon d({WTSIM_DISCON_TEST_LIB, infile("later.in", "fail_after 0.1\n"), 3});
  model::ControllerDemands out;
  ASSERT_TRUE(d.start(inputs(0.0, 10.0), out));
  EXPECT_TRUE(d.step(inputs(0.04, 10.0), out));
  EXPECT_TRUE(d.step(inputs(0.08, 10.0), out));
  EXPECT_FALSE(d.step(inputs(0.12, 10.0), out));
  EXPECT_THAT(std::string(d.message()), HasSubstr("fail from t = 0.1 s"));
  Discon w({WTSIM_DISCON_TEST_LIB, infile("warn.in", "warn 1\n"), 3});
  EXPECT_TRUE(w.start(inputs(0.0, 10.0), out));  // a warning is not a failure
  EXPECT_EQ(w.fail_flag(), 1);
  EXPECT_THAT(std::string(w.message()), HasSubstr("a warning"));
}

TEST(Discon, RecordChecksOfTheTestController) {
  // The test controller refuses a record that is not the manual's: the blade count is record 61.
  Discon d({WTSIM_DISCON_TEST_LIB, infile("blades.in"), 2});
  model::ControllerDemands out;
  EXPECT_FALSE(d.start(inputs(0.0, 10.0), out));
  EXPECT_THAT(std::string(d.message()), HasSubstr("not as the Bladed manual defines it"));
}

}  // namespace
}  // namespace wtsim::discon
