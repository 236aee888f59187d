// compensation.preview: wind (ControllerCore::preview), against an independent simulation of the
// plant of eq. 5 driven by the core's own commands.

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "common.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/control/controller_core.hpp"
#include "wtsim/model/turbine.hpp"
#include "wtsim/model/wind.hpp"

namespace wtsim::control {
namespace {

using test::kTable1;

// The core in closed loop with a plant exactly equal to its design, simulated here from eq. 5:
//   omega_{k+1} = omega_k + (T/J_s)(lambda0 u_{k-k0-1} + (1 - lambda0) u_{k-k0})
// u_j the net commands the core sent (the steady state's before the first), and its speed in
// continuous time within a period: omega(t_k + s) = omega_k + s u_{k-k0-1}/J_s for s <= lambda0 T,
// then the slope of u_{k-k0}.
struct Eq5Loop {
  explicit Eq5Loop(const std::vector<std::string>& sets)
      : sc(config::load_scenario(kTable1, sets)),
        turbine(sc.turbine),
        wind(model::Wind::build(sc.wind, sc.duration_s + 1.0)),
        core(sc.controller, &turbine, &wind) {
    const model::CompensationDesign& d = sc.controller.design;
    period = d.period_s;
    js = d.shaft_inertia_kgm2;
    k0 = static_cast<std::size_t>(d.delay_cycles);
    lambda = d.delay_fraction;
    const double w0 = turbine.optimal_shaft_speed(wind.speed(0.0));
    omega.push_back(w0);
    before = core.steady_command(0.0, w0);
    core.reset(0.0, w0);
  }
  double u(std::ptrdiff_t j) const { return j < 0 ? before : sent[static_cast<std::size_t>(j)]; }
  // The shaft's speed at t_k + s, 0 <= s < T (k already simulated).
  double speed_at(std::size_t k, double dt) const {
    const auto kk = static_cast<std::ptrdiff_t>(k);
    const auto k0s = static_cast<std::ptrdiff_t>(k0);
    const double first = std::min(dt, lambda * period);
    return omega[k] + (first * u(kk - k0s - 1) + (dt - first) * u(kk - k0s)) / js;
  }
  // One cycle: the preview at t_k, then the core's step on omega_k, then the plant to t_{k+1}.
  ControllerCore::PreviewResult cycle(double generator_measured_nm = 0.0) {
    const std::size_t k = sent.size();
    const double t = static_cast<double>(k) * period;
    const double w = omega[k];
    const bool measured = sc.controller.generator_measured;
    const ControllerCore::PreviewResult p =
        core.preview(t, w, measured ? &generator_measured_nm : nullptr);
    model::FeedbackMsg fb{w, 0.0, generator_measured_nm, 0};
    core.step(fb, true, t, rec);
    // The net torque on the shaft: the drive's against the generator's (the measured one held).
    sent.push_back(measured ? rec.drive_torque_nm - generator_measured_nm : rec.command_nm);
    omega.push_back(speed_at(k, period));
    return p;
  }
  config::Scenario sc;
  model::Turbine turbine;
  model::Wind wind;
  ControllerCore core;
  ControlRecord rec;
  double period = 0.0, js = 0.0, lambda = 0.0, before = 0.0;
  std::size_t k0 = 0;
  std::vector<double> omega;  // omega_k
  std::vector<double> sent;   // u_k
};

// The predicted speed at t_k + tau, where u_k starts to act, is the plant's to rounding: the
// commands that move the shaft until then are all sent. Over the interval the preview takes the
// slope of u_{k-1} (u_k is not known yet): the plant's speed there differs by the half-period's
// effect of u_k - u_{k-1}, bounded here from the commands themselves.
TEST(Preview, PredictedSpeedOverTheDelayIsTheEq5Plants) {
  for (const char* wind : {"kaimal", "sine"}) {
    SCOPED_TRACE(wind);
    Eq5Loop loop({"compensation.preview=wind", "bench.bus=ideal", "duration_s=60",
                  std::string("wind.type=") + wind, "wind.sine_amplitude_mps=2",
                  "wind.sine_frequency_hz=0.5"});
    const std::size_t n = 1000;
    std::vector<ControllerCore::PreviewResult> p;
    for (std::size_t k = 0; k < n; ++k) p.push_back(loop.cycle());
    ASSERT_FALSE(loop.core.faulted());
    double max_err = 0.0, max_spread = 0.0;
    for (std::size_t k = 0; k + loop.k0 + 2 < n; ++k) {
      // t_k + tau = t_{k+k0} + lambda0 T
      const double truth = loop.speed_at(k + loop.k0, loop.lambda * loop.period);
      ASSERT_NEAR(p[k].speed_start_radps, truth, 1e-12 * truth) << "cycle " << k;
      EXPECT_DOUBLE_EQ(p[k].start_s, (static_cast<double>(k) + 4.5) * loop.period);
      EXPECT_DOUBLE_EQ(p[k].accel_radps2, (k == 0 ? loop.before : loop.sent[k - 1]) / loop.js);
      // The speed at the interval's end: predicted with u_{k-1}'s slope, the plant's with u_k's.
      const double end_pred = p[k].speed_start_radps + loop.period * p[k].accel_radps2;
      const double end_true = loop.speed_at(k + loop.k0 + 1, loop.lambda * loop.period);
      const double du = loop.sent[k] - (k == 0 ? loop.before : loop.sent[k - 1]);
      ASSERT_NEAR(end_pred, end_true, loop.period * std::abs(du) / loop.js + 1e-12 * end_true);
      max_err = std::max(max_err, std::abs(p[k].speed_start_radps - truth));
      max_spread = std::max(max_spread, std::abs(end_true - truth));
    }
    EXPECT_GT(max_spread, 1e-3);  // the speed does move over the delay: not a trivial pass
  }
}

// The preview's Delta T is the mean over [t_k + tau, t_k + tau + T] of the turbine's
// T_a(v(t), omega(t)) - T_g(omega(t), t) along the predicted speed: a fine midpoint sum of the
// turbine's own delta_torque agrees to 1e-9 on a smooth (sine) wind, and the strategy gets it.
TEST(Preview, DeltaTorqueIsTheMeanOverTheIntervalTheCommandActsIn) {
  Eq5Loop loop({"compensation.preview=wind", "bench.bus=ideal", "duration_s=60", "wind.type=sine",
                "wind.sine_amplitude_mps=2", "wind.sine_frequency_hz=0.5"});
  for (std::size_t k = 0; k < 300; ++k) {
    const ControllerCore::PreviewResult p = loop.cycle();
    const int m = 4000;
    double sum = 0.0;
    for (int i = 0; i < m; ++i) {
      const double s = (i + 0.5) * loop.period / m;
      const double w = p.speed_start_radps + s * p.accel_radps2;
      sum += loop.turbine.delta_torque(loop.wind.speed(p.start_s + s), w, p.start_s + s);
    }
    const double mean = sum / m;
    ASSERT_NEAR(p.delta_torque_nm, mean, 1e-9 * std::max(1.0, std::abs(mean))) << "cycle " << k;
    // What went to the strategy and into the record.
    ASSERT_EQ(loop.rec.delta_torque_nm, p.delta_torque_nm);
    ASSERT_EQ(loop.rec.aero_torque_nm, p.aero_torque_nm);
  }
}

// The generator's own controller (measured mode): its torque is not known ahead, the last one
// measured is held over the interval.
TEST(Preview, MeasuredGeneratorTorqueIsHeld) {
  Eq5Loop loop({"compensation.preview=wind", "bench.bus=ideal", "duration_s=60",
                "can.generator_mode=measured"});
  std::vector<ControllerCore::PreviewResult> p;
  for (std::size_t k = 0; k < 200; ++k) {
    const double measured = 40.0 + 0.01 * static_cast<double>(k);
    p.push_back(loop.cycle(measured));
    ASSERT_DOUBLE_EQ(p.back().generator_torque_nm, measured);
  }
  // The prediction on the net torque the shaft sees (the drive's against the measured).
  for (std::size_t k = 0; k + loop.k0 + 2 < p.size(); ++k) {
    const double truth = loop.speed_at(k + loop.k0, loop.lambda * loop.period);
    ASSERT_NEAR(p[k].speed_start_radps, truth, 1e-12 * truth) << "cycle " << k;
  }
}

// Without preview Delta T is the present one (bit for bit the core's delta_torque).
TEST(Preview, NoneUsesThePresentDeltaTorque) {
  Eq5Loop loop({"bench.bus=ideal", "duration_s=60"});
  for (std::size_t k = 0; k < 100; ++k) {
    loop.cycle();
    const double t = static_cast<double>(k) * loop.period;
    ASSERT_EQ(loop.rec.delta_torque_nm, loop.core.delta_torque(t, loop.omega[k]));
  }
}

TEST(Preview, RefusedWithoutAWindOrWithTheTurbinesOwnController) {
  ControllerConfig c;
  c.preview = ControllerConfig::Preview::kWind;
  c.input = ControllerConfig::Input::kTorqueSine;
  EXPECT_THROW(ControllerCore(c, nullptr, nullptr), std::invalid_argument);
  const config::Scenario s =
      config::load_scenario(test::kSource + "/config/scenarios/nrel-5mw.yaml", {"duration_s=10"});
  const model::Turbine turbine(s.turbine);
  const model::Wind wind = model::Wind::build(s.wind, s.duration_s);
  ControllerConfig cc = s.controller;
  cc.preview = ControllerConfig::Preview::kWind;
  try {
    ControllerCore core(cc, &turbine, &wind);
    ADD_FAILURE() << "no refusal";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("compensation.preview"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace wtsim::control
