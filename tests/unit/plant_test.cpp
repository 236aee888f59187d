#include "wtsim/model/plant.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "wtsim/model/delay_schedule.hpp"

#include "../support/alloc_counter.hpp"
#include "../support/reference.hpp"

namespace wtsim::model {
namespace {

struct Delay {
  int k0;
  double lambda0;
};
void PrintTo(const Delay& d, std::ostream* os) {
  *os << "k0=" << d.k0 << " lambda0=" << d.lambda0;
}

class PlantTest : public ::testing::TestWithParam<Delay> {};

TEST_P(PlantTest, Eq5SpeedFormGivesPOverJsAcceleration) {
  CompensationDesign d;
  d.delay_cycles = GetParam().k0;
  d.delay_fraction = GetParam().lambda0;
  // a = (1 - z^-1)/T * G_omega must equal P/J_s
  const dsp::TransferFunction backward_difference({1.0 / d.period_s, -1.0 / d.period_s}, {1.0});
  const dsp::TransferFunction a = dsp::series(backward_difference, speed_plant(d));
  const dsp::TransferFunction expected(
      dsp::poly_scale(test::reference_p(d.delay_cycles, d.delay_fraction),
                      1.0 / d.shaft_inertia_kgm2),
      {1.0});
  EXPECT_LT(dsp::relative_mismatch(a, expected), 1e-14);
  EXPECT_LT(dsp::relative_mismatch(acceleration_plant(d), expected), 1e-15);
}

TEST_P(PlantTest, SampledAndContinuousAgreeAtSamplingInstants) {
  CompensationDesign d;
  d.delay_cycles = GetParam().k0;
  d.delay_fraction = GetParam().lambda0;
  const double omega0 = 3.0;
  SampledPlant sampled(d, omega0);
  ContinuousPlant cont(d.shaft_inertia_kgm2, 0.0, 1e-3, omega0);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-50.0, 50.0);
  double max_err = 0.0, max_speed = 0.0;
  for (int k = 0; k < 400; ++k) {
    const double t_k = k * d.period_s;
    cont.advance_to(t_k);
    ASSERT_NEAR(cont.speed(), sampled.speed(), 1e-9 * (1.0 + std::abs(sampled.speed())));
    max_err = std::max(max_err, std::abs(cont.speed() - sampled.speed()));
    max_speed = std::max(max_speed, std::abs(sampled.speed()));
    const double cmd = u(rng);
    cont.schedule(t_k + d.delay_s(), cmd);
    sampled.step(cmd);
  }
  EXPECT_GT(max_speed, 1.0);  // the run did move the shaft
  EXPECT_LT(max_err, 1e-9 * max_speed);
}

INSTANTIATE_TEST_SUITE_P(Delays, PlantTest,
                         ::testing::Values(Delay{4, 0.5}, Delay{0, 0.0}, Delay{0, 0.7},
                                           Delay{2, 0.25}, Delay{7, 0.9}));

TEST(ContinuousPlant, HandComputedTrajectory) {
  // J = 2, torque 4 from t = 0.5: speed 0 until 0.5, then 2 rad/s^2.
  ContinuousPlant p(2.0, 0.0, 0.01);
  p.schedule(0.5, 4.0);
  p.advance_to(0.5);
  EXPECT_NEAR(p.speed(), 0.0, 1e-15);
  p.advance_to(1.25);
  EXPECT_NEAR(p.speed(), 1.5, 1e-12);
  EXPECT_EQ(p.applied_torque(), 4.0);
  EXPECT_EQ(p.last_apply_time(), 0.5);
}

TEST(ContinuousPlant, ViscousFrictionClosedForm) {
  const double j = 0.72, b = 0.3, tau = 2.0;
  ContinuousPlant p(j, b, 1e-3, 1.0, tau);
  p.advance_to(2.0);
  const double w_inf = tau / b;
  EXPECT_NEAR(p.speed(), w_inf + (1.0 - w_inf) * std::exp(-b / j * 2.0), 1e-12);
}

TEST(ContinuousPlant, OutOfOrderCommandsApplyInTimeOrder) {
  ContinuousPlant p(1.0, 0.0, 0.1);
  p.schedule(0.3, 3.0);
  p.schedule(0.1, 1.0);
  p.schedule(0.2, 2.0);
  p.advance_to(0.4);
  // 0.1 s at 1, 0.1 s at 2, 0.1 s at 3
  EXPECT_NEAR(p.speed(), 0.6, 1e-12);
  EXPECT_EQ(p.pending(), 0u);
}

TEST(ContinuousPlant, DropAfterDropsOnlyTheLaterCommands) {
  ContinuousPlant p(1.0, 0.0, 0.1);
  p.schedule(0.1, 1.0);
  p.schedule(0.3, 3.0);
  p.schedule(0.2, 2.0);
  p.drop_after(0.2);  // 0.3 s dropped; 0.2 s (not after) kept
  EXPECT_EQ(p.pending(), 2u);
  p.schedule(0.2, 5.0);  // after the one at 0.2 s: in effect from then on
  p.advance_to(0.4);
  // 0.1 s at 1, 0.2 s at 5
  EXPECT_NEAR(p.speed(), 0.1 + 1.0, 1e-12);
}

// The delay that changes once: by hand, T = 1, 4.5 until the cycle at 10, then 6.5 or 2.
TEST(DelaySchedule, ForCycleAndItsInverse) {
  const DelaySchedule fixed{4.5, std::nullopt};
  EXPECT_EQ(fixed.for_cycle(100.0), 4.5);
  EXPECT_EQ(fixed.input_time(20.0), 15.5);
  const DelaySchedule longer{4.5, DelayChange{10.0, 6.5}};
  EXPECT_EQ(longer.for_cycle(9.0), 4.5);
  EXPECT_EQ(longer.for_cycle(10.0), 6.5);
  EXPECT_EQ(longer.for_cycle(10.0 - 1e-12), 6.5);  // a SYNC's rounding: at the change
  EXPECT_FALSE(longer.changed(9.999));
  EXPECT_EQ(longer.input_time(14.0), 9.5);   // before: t - 4.5
  EXPECT_EQ(longer.input_time(14.5), 10.0);  // the gap [14.5, 16.5): the instant 10 held
  EXPECT_EQ(longer.input_time(15.5), 10.0);
  EXPECT_EQ(longer.input_time(16.5), 10.0);  // from 16.5: t - 6.5
  EXPECT_EQ(longer.input_time(20.0), 13.5);
  const DelaySchedule shorter{4.5, DelayChange{10.0, 2.0}};
  EXPECT_EQ(shorter.input_time(11.0), 6.5);   // before 12: t - 4.5
  EXPECT_EQ(shorter.input_time(12.0), 10.0);  // from 12: t - 2, the instants 7.5..10 skipped
  EXPECT_EQ(shorter.input_time(13.0), 11.0);
}

TEST(ContinuousPlant, SubStepsAreBounded) {
  ContinuousPlant p(1.0, 0.0, 1e-3);
  p.advance_to(0.04);
  EXPECT_GE(p.substeps(), 40u);
  EXPECT_LE(p.substeps(), 41u);
}

TEST(ContinuousPlant, FullQueueDropsAndNeverAllocates) {
  ContinuousPlant p(1.0, 0.0, 1e-3);
  test::AllocationGuard guard;
  for (std::size_t i = 0; i < ContinuousPlant::kMaxPending; ++i) {
    EXPECT_TRUE(p.schedule(1.0 + static_cast<double>(i), 1.0));
  }
  EXPECT_FALSE(p.schedule(1000.0, 1.0));
  p.advance_to(0.5);
  EXPECT_EQ(guard.count(), 0u);
}

TEST(ContinuousPlant, RefusesBadParameters) {
  EXPECT_THROW(ContinuousPlant(0.0, 0.0, 1e-3), ParameterError);
  EXPECT_THROW(ContinuousPlant(1.0, -1.0, 1e-3), ParameterError);
  EXPECT_THROW(ContinuousPlant(1.0, 0.0, 0.0), ParameterError);
}

}  // namespace
}  // namespace wtsim::model
