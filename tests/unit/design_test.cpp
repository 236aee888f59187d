#include "wtsim/model/design.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

#include "wtsim/control/strategy.hpp"

namespace wtsim::model {
namespace {

using ::testing::HasSubstr;

void expect_refused(const std::function<void(CompensationDesign&)>& mutate, const char* name,
                    const char* value, const char* range) {
  CompensationDesign d;
  d.multiple = 2.0;
  mutate(d);
  try {
    control::Strategy s(control::StrategyKind::kSuppressor, d);
    FAIL() << "accepted " << name;
  } catch (const ParameterError& e) {
    EXPECT_THAT(e.what(), HasSubstr(name));
    EXPECT_THAT(e.what(), HasSubstr(value));
    EXPECT_THAT(e.what(), HasSubstr(range));
  }
}

TEST(CompensationDesign, DefaultsAreTable1AndValid) {
  CompensationDesign d;
  EXPECT_EQ(d.period_s, 0.04);
  EXPECT_EQ(d.shaft_inertia_kgm2, 0.72);
  EXPECT_EQ(d.delay_cycles, 4);
  EXPECT_EQ(d.delay_fraction, 0.5);
  EXPECT_NO_THROW(validate(d));
  EXPECT_NEAR(d.delay_s(), 0.18, 1e-15);
}

TEST(CompensationDesign, InvalidParametersAreNamed) {
  expect_refused([](auto& d) { d.multiple = 0.5; }, "M (multiple)", "0.5", ">= 1");
  expect_refused([](auto& d) { d.delay_cycles = -1; }, "k0", "-1", "[0, 62]");
  expect_refused([](auto& d) { d.delay_fraction = 1.0; }, "lambda0", "1", "[0, 1)");
  expect_refused([](auto& d) { d.delay_fraction = -0.1; }, "lambda0", "-0.1", "[0, 1)");
  expect_refused([](auto& d) { d.shaft_inertia_kgm2 = 0.0; }, "J_s", "0", "> 0");
  expect_refused([](auto& d) { d.period_s = -0.04; }, "T (period_s)", "-0.04", "> 0");
  expect_refused([](auto& d) { d.multiple = std::numeric_limits<double>::quiet_NaN(); },
                 "M (multiple)", "nan", "finite");
  expect_refused([](auto& d) { d.period_s = std::numeric_limits<double>::infinity(); },
                 "T (period_s)", "inf", "finite");
}

}  // namespace
}  // namespace wtsim::model
