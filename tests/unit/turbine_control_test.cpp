// The emulated turbine's control: the pitch actuator against its ODE, the NREL 5-MW baseline
// controller against its definition (Jonkman et al. 2009, section 7), the steady states against a
// time simulation of the same turbine, and against OpenFAST's published steady states.
#include "wtsim/model/turbine_control.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "common.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/model/baseline_controller.hpp"
#include "wtsim/model/design.hpp"
#include "wtsim/model/pitch_actuator.hpp"
#include "wtsim/model/reference_turbine.hpp"
#include "wtsim/model/wind.hpp"

namespace wtsim::model {
namespace {

using test::kSource;
constexpr double kRad = std::numbers::pi / 180.0;

// ---- the pitch actuator ----

// d beta/dt = clamp((c - beta)/tau, -r, r), by explicit Euler in 1e-6 s steps: apart from the
// actuator's closed form.
double integrate(double beta, double c, double tau, double r, double t) {
  const double h = 1e-6;
  for (double s = 0.0; s < t - 0.5 * h; s += h) {
    const double rate = tau > 0.0 ? (c - beta) / tau : (c > beta ? r : (c < beta ? -r : 0.0));
    const double step = std::clamp(rate, -r, r) * h;
    beta = tau > 0.0 ? beta + step : (std::abs(c - beta) < std::abs(step) ? c : beta + step);
  }
  return beta;
}

TEST(PitchActuator, RateLimitAloneReachesTheCommandAtRate) {
  PitchActuator a({8.0, 0.0, 0.0, 90.0}, 0.0);
  EXPECT_DOUBLE_EQ(a.at(10.0, 0.5), 4.0);
  EXPECT_DOUBLE_EQ(a.at(10.0, 1.25), 10.0);
  EXPECT_DOUBLE_EQ(a.at(10.0, 3.0), 10.0);
  EXPECT_DOUBLE_EQ(a.at(-5.0, 1.0), 0.0);  // the position limit: min 0
  a.reset(20.0);
  EXPECT_DOUBLE_EQ(a.at(0.0, 1.0), 12.0);
}

TEST(PitchActuator, LagAndRateLimitMatchTheirOde) {
  for (double tau : {0.05, 0.1, 0.5}) {
    for (double c : {10.0, 0.3, -3.0, 95.0}) {
      for (double t : {0.02, 0.1, 0.9, 1.3, 2.0, 15.0}) {
        const PitchActuator a({8.0, tau, 0.0, 90.0}, 2.0);
        const double want = integrate(2.0, std::clamp(c, 0.0, 90.0), tau, 8.0, t);
        EXPECT_NEAR(a.at(c, t), want, 1e-4) << "tau " << tau << " c " << c << " t " << t;
      }
    }
  }
  // The closed form at the hand-computed point: linear until |e| = r tau = 0.8 at 1.15 s.
  const PitchActuator a({8.0, 0.1, 0.0, 90.0}, 0.0);
  EXPECT_NEAR(a.at(10.0, 1.15), 9.2, 1e-12);
  EXPECT_NEAR(a.at(10.0, 1.25), 10.0 - 0.8 * std::exp(-1.0), 1e-12);
}

TEST(PitchActuator, StepsComposeLikeOneInterval) {
  PitchActuator a({8.0, 0.2, 0.0, 90.0}, 1.0), b = a;
  for (int i = 0; i < 50; ++i) a.advance(12.0, 0.04);
  b.advance(12.0, 2.0);
  EXPECT_NEAR(a.pitch_deg(), b.pitch_deg(), 1e-12);
}

TEST(PitchActuator, RefusesBadParameters) {
  EXPECT_THROW(PitchActuator({0.0, 0.1, 0.0, 90.0}), ParameterError);
  EXPECT_THROW(PitchActuator({8.0, -0.1, 0.0, 90.0}), ParameterError);
  EXPECT_THROW(PitchActuator({8.0, 0.1, 10.0, 10.0}), ParameterError);
}

// ---- the baseline controller ----

ControllerInputs at(double t, double speed, double pitch_rad = 0.0) {
  ControllerInputs in;
  in.time_s = t;
  in.step_s = 0.04;
  in.generator_speed_radps = speed;
  in.pitch_rad = pitch_rad;
  return in;
}

TEST(BaselineController, TorqueLawFollowsItsRegions) {
  const BaselineController c{BaselineParams{}};  // the NREL 5-MW's published values
  const BaselineTorqueParams& p = c.params().torque;
  EXPECT_EQ(c.torque_law(60.0, 0.0), 0.0);
  EXPECT_EQ(c.torque_law(p.cut_in_speed_radps, 0.0), 0.0);
  // Region 1 1/2: the line from cut-in to K w2^2 at w2.
  const double w2 = p.region2_speed_radps;
  EXPECT_NEAR(c.torque_law(w2 - 1e-9, 0.0), p.region2_k_nms2 * w2 * w2, 1e-4);
  const double mid = 0.5 * (p.cut_in_speed_radps + w2);
  EXPECT_NEAR(c.torque_law(mid, 0.0), 0.5 * p.region2_k_nms2 * w2 * w2, 1e-6);
  // Region 2: K w^2.
  EXPECT_DOUBLE_EQ(c.torque_law(100.0, 0.0), p.region2_k_nms2 * 1e4);
  // Region 2 1/2: the slip line, continuous with K w^2 where it begins and reaching rated
  // torque at rated speed; w_sync = rated / 1.1.
  const double tr = c.transition_speed();
  EXPECT_GT(tr, 100.0);
  EXPECT_LT(tr, p.rated_speed_radps);
  EXPECT_NEAR(c.torque_law(tr + 1e-9, 0.0), p.region2_k_nms2 * tr * tr, 1e-3);
  const double sync = p.rated_speed_radps / 1.1;
  const double rated_torque = p.rated_power_w / p.rated_speed_radps;
  const double w25 = 0.5 * (tr + p.rated_speed_radps);
  EXPECT_NEAR(c.torque_law(w25, 0.0), rated_torque * (w25 - sync) / (p.rated_speed_radps - sync),
              1e-6);
  // Region 3: constant power, above rated speed or once the pitch passes 1 deg.
  EXPECT_NEAR(c.torque_law(122.9096, 0.0), p.rated_power_w / 122.9096, 1e-9);
  EXPECT_NEAR(c.torque_law(115.0, 1.5 * kRad), p.rated_power_w / 115.0, 1e-9);
  EXPECT_DOUBLE_EQ(c.torque_law(100.0, 0.9 * kRad), p.region2_k_nms2 * 1e4);
  EXPECT_DOUBLE_EQ(c.torque_law(50.0, 1.5 * kRad), p.max_torque_nm);  // P/w capped
}

TEST(BaselineController, SpeedFilterIsItsSinglePole) {
  BaselineController c{BaselineParams{}};
  ControllerDemands d;
  ASSERT_TRUE(c.start(at(0.0, 100.0), d));
  const double a = std::exp(-2.0 * std::numbers::pi * 0.25 * 0.04);
  for (int n = 1; n <= 50; ++n) {
    ASSERT_TRUE(c.step(at(0.04 * n, 110.0), d));
    EXPECT_NEAR(c.filtered_speed(), 110.0 - 10.0 * std::pow(a, n), 1e-9) << n;
  }
}

TEST(BaselineController, TorqueRateIsLimited) {
  BaselineController c{BaselineParams{}};
  ControllerDemands d;
  ASSERT_TRUE(c.start(at(0.0, 80.0), d));
  const double t0 = d.generator_torque_nm;
  // A jump to region 3's speed: the law asks ~43 kN m, the rate 15 kN m/s gives 600 N m a cycle.
  ASSERT_TRUE(c.step(at(0.04, 130.0), d));
  EXPECT_NEAR(d.generator_torque_nm, t0 + 600.0, 1e-6);
}

TEST(BaselineController, PitchStepIsTheScheduledPi) {
  // Started at pitch theta0 with the speed at the reference + e (filter state there already):
  // the integral starts at theta0 / (GK K_I), so one step moves the pitch by
  // GK(theta0) (K_P e + K_I e dt), GK = 1 / (1 + theta0 / theta_K).
  const BaselinePitchParams p;
  for (double theta0_deg : {0.0, 6.302336, 15.0}) {
    BaselineController c{BaselineParams{}};
    ControllerDemands d;
    const double e = 0.2, w = p.reference_speed_radps + e;  // below the rate limit's 0.32 deg
    ASSERT_TRUE(c.start(at(0.0, w, theta0_deg * kRad), d));
    ASSERT_TRUE(c.step(at(0.04, w, theta0_deg * kRad), d));
    const double gk = 1.0 / (1.0 + theta0_deg / p.kk_deg);
    EXPECT_NEAR(d.pitch_rad - theta0_deg * kRad, gk * (p.kp_s * e + p.ki * e * 0.04), 1e-12)
        << theta0_deg;
  }
}

TEST(BaselineController, PitchRateAndPositionLimits) {
  BaselineController c{BaselineParams{}};
  ControllerDemands d;
  ASSERT_TRUE(c.start(at(0.0, 200.0, 10.0 * kRad), d));
  ASSERT_TRUE(c.step(at(0.04, 200.0, 10.0 * kRad), d));
  EXPECT_NEAR(d.pitch_rad, (10.0 + 8.0 * 0.04) * kRad, 1e-12);  // from the measured pitch
  // Below the reference for a long time: the pitch stays at its minimum, the integral with it,
  // so that the first speed above the reference pitches at once.
  BaselineController low{BaselineParams{}};
  ASSERT_TRUE(low.start(at(0.0, 100.0), d));
  for (int n = 1; n <= 500; ++n) ASSERT_TRUE(low.step(at(0.04 * n, 100.0), d));
  EXPECT_EQ(d.pitch_rad, 0.0);
}

TEST(BaselineController, RefusesParametersOutOfRange) {
  BaselineParams p;
  p.torque.rated_speed_radps = 80.0;  // below region 2's start
  EXPECT_THROW(BaselineController{p}, ParameterError);
  p = BaselineParams{};
  p.pitch.ki = 0.0;
  EXPECT_THROW(BaselineController{p}, ParameterError);
  p = BaselineParams{};
  p.torque.max_torque_nm = 40000.0;  // below rated torque
  EXPECT_THROW(BaselineController{p}, ParameterError);
}

// ---- the NREL 5-MW turbine file: steady states ----

Turbine nrel5mw() {
  return Turbine(config::load_turbine(kSource + "/config/turbines/nrel-5mw.yaml"));
}

// The turbine with its controller in a steady wind, simulated for 400 s (the reference turbine
// at J_t): where it settles, apart from steady_state()'s root finding.
struct Settled {
  double speed, pitch;
};
Settled simulate(const Turbine& t, double v, double start_speed) {
  WindConfig wc;
  wc.kind = WindConfig::Kind::kConstant;
  wc.mean_mps = v;
  const Wind wind = Wind::build(wc, 400.0);
  ReferenceTurbine ref(t, wind, t.equivalent_inertia(), DelaySchedule{0.0, std::nullopt}, 0.01,
                       start_speed, 0.04);
  ref.advance_to(400.0);
  return {ref.speed(), ref.pitch_deg()};
}

TEST(Nrel5mw, FileGivesTheBenchInertia) {
  const Turbine t = nrel5mw();
  EXPECT_NEAR(t.equivalent_inertia(), 43702538.0 / (97.0 * 97.0 * 500.0), 1e-9);
  EXPECT_TRUE(t.params().controlled());
  EXPECT_TRUE(t.params().cp.tabulated());
}

TEST(Nrel5mw, SteadyStatesAreWhereTheSimulationSettles) {
  const Turbine t = nrel5mw();
  for (double v : {5.0, 8.0, 10.0, 11.0, 14.0, 18.0, 25.0}) {
    const TurbineSteadyState ss = steady_state(t, v);
    // Started 5 % off the steady speed, at the steady pitch.
    const Settled s = simulate(t, v, 0.95 * ss.speed_radps);
    EXPECT_NEAR(s.speed, ss.speed_radps, 2e-3 * ss.speed_radps) << v << " m/s";
    EXPECT_NEAR(s.pitch, ss.pitch_deg, 0.05) << v << " m/s";
  }
}

TEST(Nrel5mw, SteadyStatesAgainstOpenFast) {
  // OpenFAST with the same baseline controller: rotor speed (rpm), pitch (deg), electrical power
  // (kW). The Cp table is not OpenFAST's whole aerodynamics: tolerances +-1 %, +-1 deg, +-3 %
  // below rated and +-1 % above.
  struct Point {
    double wind, rpm, pitch, kw, power_tol;
  };
  const Turbine t = nrel5mw();
  for (const Point& p : {Point{8.0, 9.00, 0.0, 1681.0, 0.03}, Point{14.0, 12.1, 8.13, 5000.0, 0.01},
                         Point{25.0, 12.1, 23.05, 5000.0, 0.01}}) {
    const TurbineSteadyState ss = steady_state(t, p.wind);
    const double rpm = ss.speed_radps / 97.0 * 60.0 / (2.0 * std::numbers::pi);
    const double kw = 0.944 * ss.generator_torque_nm * ss.speed_radps / 1000.0;
    EXPECT_NEAR(rpm, p.rpm, 0.01 * p.rpm) << p.wind << " m/s";
    EXPECT_NEAR(ss.pitch_deg, p.pitch, 1.0) << p.wind << " m/s";
    EXPECT_NEAR(kw, p.kw, p.power_tol * p.kw) << p.wind << " m/s";
  }
}

}  // namespace
}  // namespace wtsim::model
