// Self-tuning (control::SelfTuning) and its switch in the loop (control::ControllerCore): the
// rules on hand-made estimates at their boundaries, and the modes on a synthetic closed loop (a
// plant written here, eq. 5 at the sampling instants) whose parameters are known.

#include "wtsim/control/self_tuning.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <random>
#include <stdexcept>
#include <vector>

#include "common.hpp"
#include "wtsim/control/controller_core.hpp"
#include "wtsim/sim/offline_bench.hpp"

namespace wtsim::control {
namespace {

using model::CompensationDesign;
using ::testing::HasSubstr;

using test::kPeriod;

CompensationDesign table1() {
  CompensationDesign d;  // (4, 0.5), J_s 0.72, M 10: J_t 7.2
  d.multiple = 10.0;
  return d;
}

ident::RecursiveEstimate estimate(int k0, double lambda, double inertia) {
  ident::RecursiveEstimate e;
  e.valid = true;
  e.k0 = k0;
  e.lambda = lambda;
  e.inertia_kgm2 = inertia;
  e.lambda_half_width = 0.01;
  e.inertia_half_width = 0.001;
  e.k0_margin = 3.0;
  e.k0_log_likelihood_ratio = 500.0;
  return e;
}

TEST(SelfTuningRules, DeterminedAtItsBoundaries) {
  SelfTuningConfig c;
  c.mode = DesignMode::kTracking;
  const SelfTuning st(c, {}, table1());
  const ident::RecursiveEstimate ok = estimate(3, 0.7, 0.8);
  EXPECT_TRUE(st.determined(ok));
  ident::RecursiveEstimate e = ok;
  e.valid = false;
  EXPECT_FALSE(st.determined(e));
  // The k0 likelihood ratio: at least the minimum.
  e = ok;
  e.k0_log_likelihood_ratio = c.min_k0_log_likelihood_ratio;
  EXPECT_TRUE(st.determined(e));
  e.k0_log_likelihood_ratio = std::nextafter(c.min_k0_log_likelihood_ratio, 0.0);
  EXPECT_FALSE(st.determined(e));
  // lambda's half-width: at most max_lambda_half_width.
  e = ok;
  e.lambda_half_width = c.max_lambda_half_width;
  EXPECT_TRUE(st.determined(e));
  e.lambda_half_width = std::nextafter(c.max_lambda_half_width, 1.0);
  EXPECT_FALSE(st.determined(e));
  // J_s's: at most max_inertia_rel_half_width of J_s.
  e = ok;
  e.inertia_half_width = c.max_inertia_rel_half_width * e.inertia_kgm2;
  EXPECT_TRUE(st.determined(e));
  e.inertia_half_width = std::nextafter(e.inertia_half_width, 1.0);
  EXPECT_FALSE(st.determined(e));
}

// A refusal names the criterion that failed first, and its text gives the figures against the
// thresholds.
TEST(SelfTuningRules, RefusalNamesTheCriterionWithItsFigures) {
  SelfTuningConfig c;
  c.mode = DesignMode::kTracking;
  c.min_k0_log_likelihood_ratio = 6.0;
  const SelfTuning st(c, {}, table1());
  const ident::RecursiveEstimate ok = estimate(3, 0.7, 0.8);
  EXPECT_EQ(st.refusal(ok), TuningRefusal::kNone);
  EXPECT_EQ(st.refusal_text(TuningRefusal::kNone, ok), "");

  ident::RecursiveEstimate e = ok;
  e.valid = false;
  e.plant = true;
  e.rows = 180;
  e.rows_needed = 200;
  e.excluded.gaps = 33;
  e.excluded.late = 11;
  EXPECT_EQ(st.refusal(e), TuningRefusal::kTooFewRows);
  EXPECT_THAT(st.refusal_text(st.refusal(e), e),
              HasSubstr("too few rows: 180 of 200 (rows left out: 44: missing cycles 33"));
  EXPECT_THAT(st.refusal_text(st.refusal(e), e), HasSubstr("late 11"));
  e.rows = 250;
  e.enough_rows = true;
  e.plant = false;
  EXPECT_EQ(st.refusal(e), TuningRefusal::kNotAPlant);
  EXPECT_THAT(st.refusal_text(st.refusal(e), e), HasSubstr("not a plant"));

  e = ok;
  e.k0_log_likelihood_ratio = 3.1;
  e.lambda_half_width = 0.2;  // fails too, but k0 comes first
  EXPECT_EQ(st.refusal(e), TuningRefusal::kK0NotDetermined);
  EXPECT_THAT(st.refusal_text(st.refusal(e), e),
              HasSubstr("k0 not determined: log-likelihood ratio 3.1 < 6"));

  e = ok;
  e.lambda_half_width = 0.061;
  EXPECT_EQ(st.refusal(e), TuningRefusal::kLambdaWide);
  EXPECT_THAT(st.refusal_text(st.refusal(e), e), HasSubstr("lambda half-width 0.061 > 0.05"));

  e = ok;
  e.inertia_half_width = 0.061 * e.inertia_kgm2;
  EXPECT_EQ(st.refusal(e), TuningRefusal::kInertiaWide);
  EXPECT_THAT(st.refusal_text(st.refusal(e), e), HasSubstr("J_s half-width 6.1 % > 5 %"));

  // Determined, but the design it gives is not one: a bench heavier than the turbine (M < 1).
  e = estimate(3, 0.7, 8.0);
  EXPECT_EQ(st.refusal(e), TuningRefusal::kNone);
  CompensationDesign out;
  EXPECT_FALSE(st.design_from(e, out));
  EXPECT_THAT(st.refusal_text(TuningRefusal::kDesignRefused, e),
              HasSubstr("the design it gives is refused: multiple 0.9 < 1"));
  EXPECT_THAT(st.refusal_text(TuningRefusal::kSwitchFailed, ok), HasSubstr("the switch failed"));
  for (const TuningRefusal r :
       {TuningRefusal::kNone, TuningRefusal::kTooFewRows, TuningRefusal::kNotAPlant,
        TuningRefusal::kK0NotDetermined, TuningRefusal::kLambdaWide, TuningRefusal::kInertiaWide,
        TuningRefusal::kDesignRefused, TuningRefusal::kSwitchFailed}) {
    EXPECT_NE(to_string(r), "?");
  }
}

TEST(SelfTuningRules, OutsideAtItsBoundaries) {
  SelfTuningConfig c;
  c.mode = DesignMode::kTracking;
  c.delay_tolerance_cycles = 0.0625;  // binary fractions: the boundaries exact
  c.inertia_tolerance = 0.125;
  CompensationDesign d = table1();
  d.shaft_inertia_kgm2 = 0.5;  // J_s tolerance 0.0625
  const SelfTuning st(c, {}, d);
  // The delay: |(k0 + lambda) - (k0' + lambda')| above max(half-width, tolerance).
  ident::RecursiveEstimate e = estimate(4, 0.5, 0.5);
  EXPECT_FALSE(st.outside(e, d));
  e.lambda = 0.5625;
  EXPECT_FALSE(st.outside(e, d));
  e.lambda = 0.5625 + 1e-12;  // (a next double would be lost in k0 + lambda)
  EXPECT_TRUE(st.outside(e, d));
  e.lambda = 0.4375;
  EXPECT_FALSE(st.outside(e, d));
  e.lambda = 0.4375 - 1e-12;
  EXPECT_TRUE(st.outside(e, d));
  // A half-width wider than the tolerance widens the region.
  e.lambda = 0.5 + 0.25;
  e.lambda_half_width = 0.25;
  EXPECT_FALSE(st.outside(e, d));
  e.lambda_half_width = std::nextafter(0.25, 0.0);
  EXPECT_TRUE(st.outside(e, d));
  // One delay in two forms: (3, 0.98) and (4, -0.03) are 3.98 and 3.97 cycles, inside the
  // region of the design (4, 0).
  CompensationDesign d0 = d;
  d0.delay_fraction = 0.0;
  EXPECT_FALSE(st.outside(estimate(3, 0.98, 0.5), d0));
  EXPECT_FALSE(st.outside(estimate(4, -0.03, 0.5), d0));
  EXPECT_TRUE(st.outside(estimate(3, 0.9, 0.5), d0));
  // J_s: |J - J'| above max(its half-width, inertia_tolerance J_s of the design).
  e = estimate(4, 0.5, 0.5625);
  EXPECT_FALSE(st.outside(e, d));
  e.inertia_kgm2 = std::nextafter(0.5625, 1.0);
  EXPECT_TRUE(st.outside(e, d));
  e.inertia_kgm2 = 0.4375;
  EXPECT_FALSE(st.outside(e, d));
  e.inertia_kgm2 = std::nextafter(0.4375, 0.0);
  EXPECT_TRUE(st.outside(e, d));
  e.inertia_kgm2 = 0.75;
  e.inertia_half_width = 0.25;
  EXPECT_FALSE(st.outside(e, d));
  e.inertia_half_width = std::nextafter(0.25, 0.0);
  EXPECT_TRUE(st.outside(e, d));
}

TEST(SelfTuningRules, DesignFromKeepsTheTurbine) {
  SelfTuningConfig c;
  c.mode = DesignMode::kTracking;
  const CompensationDesign conf = table1();
  const SelfTuning st(c, {}, conf);
  CompensationDesign out;
  ASSERT_TRUE(st.design_from(estimate(3, 0.7, 0.8), out));
  EXPECT_EQ(out.delay_cycles, 3);
  EXPECT_EQ(out.delay_fraction, 0.7);
  EXPECT_EQ(out.shaft_inertia_kgm2, 0.8);
  EXPECT_NEAR(out.multiple, 9.0, 1e-12);  // J_t = 7.2 kept
  EXPECT_NEAR(out.target_inertia_kgm2(), conf.target_inertia_kgm2(), 1e-12);
  EXPECT_EQ(out.period_s, conf.period_s);
  // M = 1 (the bench as heavy as the turbine) is a design; M < 1 is not, and out is untouched.
  const double jt = conf.target_inertia_kgm2();
  ASSERT_TRUE(st.design_from(estimate(3, 0.7, jt), out));
  EXPECT_EQ(out.multiple, 1.0);
  const CompensationDesign before = out;
  EXPECT_FALSE(st.design_from(estimate(3, 0.7, std::nextafter(jt, 10.0)), out));
  EXPECT_FALSE(st.design_from(estimate(3, 0.7, 8.0), out));
  EXPECT_EQ(out, before);
  ident::RecursiveEstimate bad = estimate(3, 0.7, 0.8);
  bad.valid = false;
  EXPECT_FALSE(st.design_from(bad, out));
  EXPECT_FALSE(st.design_from(estimate(3, 0.7, 0.0), out));
  EXPECT_FALSE(st.design_from(estimate(3, 0.7, -0.8), out));
  EXPECT_FALSE(st.design_from(estimate(3, 0.7, std::nan("")), out));
  EXPECT_EQ(out, before);
}

// lambda outside [0, 1) (the estimator's forms reach [-0.05, 0.95), and (k0, ~1) is (k0 + 1, ~0))
// is brought into the design's form, the delay k0 + lambda kept.
TEST(SelfTuningRules, DesignFromNormalisesLambda) {
  SelfTuningConfig c;
  c.mode = DesignMode::kTracking;
  const SelfTuning st(c, {}, table1());
  struct Case {
    int k0;
    double lambda;
    int want_k0;
    double want_lambda;
  };
  for (const Case& k : {Case{4, -0.3, 3, 0.7}, Case{4, -0.05, 3, 0.95}, Case{3, 1.0, 4, 0.0},
                        Case{3, 1.2, 4, 0.2}, Case{2, 0.0, 2, 0.0}, Case{2, 0.95, 2, 0.95},
                        Case{6, -1e-17, 6, 0.0}, Case{6, -0.0, 6, 0.0}}) {
    SCOPED_TRACE("k0 " + std::to_string(k.k0) + " lambda " + std::to_string(k.lambda));
    CompensationDesign out;
    ASSERT_TRUE(st.design_from(estimate(k.k0, k.lambda, 0.8), out));
    EXPECT_TRUE(model::check(out));
    EXPECT_NEAR(out.delay_cycles + out.delay_fraction, k.k0 + k.lambda, 1e-12);
    // The form (k0 - 1, 1 - eps) of a lambda just below 0 would do too; (k0, 0) is taken only
    // when 1 - eps rounds to 1.
    if (k.lambda == -1e-17) {
      EXPECT_TRUE(out.delay_cycles == 6 || out.delay_cycles == 5);
    } else {
      EXPECT_EQ(out.delay_cycles, k.want_k0);
      EXPECT_NEAR(out.delay_fraction, k.want_lambda, 1e-12);
    }
  }
  // k0 = 0 with lambda < 0 is a negative delay: no design.
  CompensationDesign out;
  EXPECT_FALSE(st.design_from(estimate(0, -0.02, 0.8), out));
}

TEST(SelfTuningRules, ConstructorRefusals) {
  SelfTuningConfig c;
  c.mode = DesignMode::kIdentified;
  auto error = [](const SelfTuningConfig& cfg, const ExcitationConfig& x) -> std::string {
    try {
      SelfTuning st(cfg, x, table1());
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "(no error)";
  };
  EXPECT_THAT(error(c, {}), HasSubstr("design identified"));
  ExcitationConfig x;
  x.kind = ExcitationConfig::Kind::kPrbs;
  x.amplitude_nm = 1.0;
  x.duration_s = 10.0;
  EXPECT_EQ(error(c, x), "(no error)");
  x.duration_s = 0.0;  // no window
  EXPECT_THAT(error(c, x), HasSubstr("design identified"));
  x.duration_s = 10.0;
  SelfTuningConfig b = c;
  b.max_lambda_half_width = 0.0;
  EXPECT_THAT(error(b, x), HasSubstr("max_lambda_half_width"));
  b = c;
  b.max_inertia_rel_half_width = -1.0;
  EXPECT_THAT(error(b, x), HasSubstr("max_inertia_rel_half_width"));
  b = c;
  b.min_interval_s = -1.0;
  EXPECT_THAT(error(b, x), HasSubstr("min_interval_s"));
  b = c;
  b.switch_ramp_s = std::nan("");
  EXPECT_THAT(error(b, x), HasSubstr("switch_ramp_s"));
  b = c;
  b.delay_tolerance_cycles = -0.1;
  EXPECT_THAT(error(b, x), HasSubstr("delay_tolerance_cycles"));
  b = c;
  b.inertia_tolerance = -0.1;
  EXPECT_THAT(error(b, x), HasSubstr("inertia_tolerance"));
  // The estimator's options are validated too (through ident::validate).
  b = c;
  b.k0_max = b.k0_min + ident::kMaxCandidates;
  EXPECT_NE(error(b, x), "(no error)");
  for (auto m : {DesignMode::kConfigured, DesignMode::kIdentified, DesignMode::kTracking}) {
    EXPECT_EQ(parse_design_mode(to_string(m)), m);
  }
  EXPECT_FALSE(parse_design_mode("tracked").has_value());
}

// ---- the loop on a synthetic plant ----

// The bench at the sampling instants (eq. 5, written here): omega_{k+1} = omega_k +
// (T/J)(lambda u_{k-k0-1} + (1 - lambda) u_{k-k0}), plus an optional white error on the increment;
// its delay and inertia may be changed between cycles. Before the first command it holds u0 (as
// the offline bench's drive holds the steady state's command).
class Plant {
 public:
  Plant(int k0, double lambda, double inertia, double speed, double sigma = 0.0, double u0 = 0.0)
      : k0_(k0),
        lambda_(lambda),
        inertia_(inertia),
        speed_(speed),
        sigma_(sigma),
        u0_(u0),
        rng_(17) {}
  void set(int k0, double lambda, double inertia) {
    k0_ = k0;
    lambda_ = lambda;
    inertia_ = inertia;
  }
  double speed() const { return speed_; }
  // The net torque in effect at t_k (what the drive reports): u_{k-k0-1}.
  double applied() const { return past(k0_ + 1); }
  // u_k in, omega_{k+1} out.
  double step(double u) {
    u_.push_front(u);
    if (u_.size() > 80) u_.pop_back();
    speed_ += kPeriod / inertia_ * (lambda_ * past(k0_ + 1) + (1.0 - lambda_) * past(k0_));
    if (sigma_ > 0.0) speed_ += sigma_ * noise_(rng_);
    return speed_;
  }

 private:
  double past(int i) const {  // u_{k-i}, the newest being u_k; 0 before the first
    return static_cast<std::size_t>(i) < u_.size() ? u_[static_cast<std::size_t>(i)] : u0_;
  }
  int k0_;
  double lambda_, inertia_, speed_, sigma_, u0_;
  std::deque<double> u_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
};

ControllerConfig loop_config(DesignMode mode, double excitation_nm, double start_s,
                             double duration_s) {
  ControllerConfig c;
  c.design = table1();
  c.strategy = StrategyKind::kSuppressor;
  c.input = ControllerConfig::Input::kTorqueSine;
  c.sine_frequency_hz = 0.3;
  c.sine_amplitude_nm = 5.0;
  c.sine_offset_nm = 0.0;
  c.protection.speed_trips = false;
  c.protection.torque_rate_limit_nmps = 2500.0;
  c.excitation.kind = ExcitationConfig::Kind::kPrbs;
  c.excitation.amplitude_nm = excitation_nm;
  c.excitation.start_s = start_s;
  c.excitation.duration_s = duration_s;
  c.excitation.prbs_order = 9;
  c.tuning.mode = mode;
  return c;
}

struct Cycle {
  ControlRecord rec;
  double excitation = 0.0;   // the excitation's value, from an Excitation of the same config
  double compensated = 0.0;  // a mirror Strategy's command on the same inputs (no offset)
};

struct LoopRun {
  std::vector<Cycle> cycles;
  SelfTuningStats stats;      // at the end
  CompensationDesign design;  // in effect at the end
};

// Runs the core on the plant for n cycles. The mirror strategy is stepped on the cycle's Delta T
// and speed as the core's is, and redesigned at the cycles the record says the core was, to the
// design the core then runs: its command is the compensated command without the transfer's
// offset. on_cycle, before each cycle, may change the plant.
template <typename OnCycle>
LoopRun run_loop(const ControllerConfig& c, Plant& plant, std::size_t n, OnCycle on_cycle) {
  ControllerCore core(c, nullptr, nullptr);
  core.reset(0.0, plant.speed());
  Strategy mirror(c.strategy, c.design);
  mirror.reset(core.delta_torque(0.0, plant.speed()), plant.speed());
  Excitation x(c.excitation, c.design.period_s);
  LoopRun run;
  std::vector<Cycle>& out = run.cycles;
  out.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * kPeriod;
    on_cycle(t, core, plant);
    model::FeedbackMsg fb;
    fb.speed_radps = plant.speed();
    fb.applied_torque_nm = plant.applied();
    Cycle& cy = out[k];
    core.step(fb, true, t, cy.rec);
    if ((cy.rec.flags & kRecordRedesigned) != 0) {
      EXPECT_TRUE(mirror.redesign(core.strategy().design(), cy.rec.delta_torque_nm));
    }
    cy.compensated = mirror.step(cy.rec.delta_torque_nm, cy.rec.speed_radps);
    cy.excitation = x.next(t);
    plant.step(cy.rec.command_nm);
  }
  run.stats = core.tuning().stats();
  run.design = core.strategy().design();
  return run;
}

LoopRun run_loop(const ControllerConfig& c, Plant& plant, std::size_t n) {
  return run_loop(c, plant, n, [](double, ControllerCore&, Plant&) {});
}

// The first cycle at or after t (the cycle times as the loop computes them).
std::size_t first_cycle_at(double t) {
  std::size_t k = 0;
  while (static_cast<double>(k) * kPeriod < t) ++k;
  return k;
}

std::vector<std::size_t> redesign_cycles(const std::vector<Cycle>& v) {
  std::vector<std::size_t> r;
  for (std::size_t k = 0; k < v.size(); ++k) {
    if ((v[k].rec.flags & kRecordRedesigned) != 0) r.push_back(k);
  }
  return r;
}

// Identified: the phase under the configured design, one redesign at the first cycle at or
// after the window's end, to the plant as it is (J_t kept), and the excitation added to the
// compensated command in the window only.
TEST(SelfTuningLoop, IdentifiedRedesignsOnceAtTheWindowsEndToTheTruePlant) {
  const ControllerConfig c = loop_config(DesignMode::kIdentified, 2.0, 2.0, 12.0);
  Plant plant(3, 0.7, 0.8, 50.0, 2e-4);
  const LoopRun run = run_loop(c, plant, 750);
  const auto& v = run.cycles;
  const SelfTuningStats& stats = run.stats;
  const std::size_t end = first_cycle_at(14.0);
  EXPECT_EQ(redesign_cycles(v), std::vector<std::size_t>{end});
  EXPECT_EQ(stats.redesigns, 1u);
  EXPECT_TRUE(stats.identification_done);
  EXPECT_TRUE(stats.identification_applied);
  EXPECT_EQ(stats.log[0].time_s, v[end].rec.time_s);
  // The plant: (3, 0.7), J_s 0.8; M = 7.2/0.8.
  const CompensationDesign& used = run.design;
  EXPECT_EQ(used, stats.log[0].design);
  EXPECT_EQ(used.delay_cycles, 3);
  EXPECT_NEAR(used.delay_fraction, 0.7, 0.01);
  EXPECT_NEAR(used.shaft_inertia_kgm2, 0.8, 0.8 * 0.005);
  EXPECT_NEAR(used.target_inertia_kgm2(), 7.2, 1e-9);
  EXPECT_EQ(used.period_s, kPeriod);
  const ident::RecursiveEstimate& e = stats.identification;
  EXPECT_TRUE(e.valid);
  EXPECT_LE(std::abs(e.lambda - 0.7), e.lambda_half_width);
  EXPECT_LE(std::abs(e.inertia_kgm2 - 0.8), e.inertia_half_width);
  std::printf("identified: k0 %d, lambda %.5f +- %.5f, J_s %.5f +- %.5f, at t = %.2f s\n", e.k0,
              e.lambda, e.lambda_half_width, e.inertia_kgm2, e.inertia_half_width,
              stats.log[0].time_s);
  // The excitation in its window, on top of the compensated command (nothing limited here).
  for (std::size_t k = 0; k < end; ++k) {
    const Cycle& cy = v[k];
    const bool in = cy.rec.time_s >= 2.0 && cy.rec.time_s < 14.0;
    ASSERT_EQ((cy.rec.flags & kRecordExcited) != 0, in) << "cycle " << k;
    ASSERT_EQ(cy.rec.flags & kRecordLimited, 0) << "cycle " << k;
    ASSERT_EQ(std::abs(cy.excitation), in ? 2.0 : 0.0) << "cycle " << k;
    ASSERT_NEAR(cy.rec.command_nm, cy.compensated + cy.excitation, 1e-12) << "cycle " << k;
  }
  for (std::size_t k = end; k < v.size(); ++k) {
    ASSERT_EQ(v[k].rec.flags & kRecordExcited, 0) << "cycle " << k;
  }
}

// The identification window under its own multiple (identification.multiple): M = 1 is no
// compensation at all (F = 1, K = 0), so on a plant far from the design (k0 6 against 4, which
// the configured design at M = 10 cannot hold) the window is stable; at its end each mode takes
// its design: configured the configured one, identified and tracking the plant as estimated.
TEST(SelfTuningLoop, TheWindowsOwnMultipleThenEachModesDesign) {
  for (const DesignMode mode :
       {DesignMode::kConfigured, DesignMode::kIdentified, DesignMode::kTracking}) {
    ControllerConfig c = loop_config(mode, 2.0, 0.0, 12.0);
    c.tuning.window_multiple = 1.0;
    Plant plant(6, 0.5, 0.8, 50.0, 2e-4);
    std::vector<double> multiples;
    const LoopRun run = run_loop(c, plant, 600, [&](double, ControllerCore& core, Plant&) {
      multiples.push_back(core.strategy().design().multiple);
    });
    const std::size_t end = first_cycle_at(12.0);
    EXPECT_EQ(redesign_cycles(run.cycles), std::vector<std::size_t>{end}) << to_string(mode);
    for (std::size_t k = 0; k < end; ++k) {
      ASSERT_EQ(multiples[k], 1.0) << to_string(mode) << " cycle " << k;
      // M = 1: the command is Delta T plus the excitation (F = 1, K = 0), limits aside.
      ASSERT_NEAR(run.cycles[k].rec.command_nm,
                  run.cycles[k].rec.delta_torque_nm + run.cycles[k].excitation, 1e-9)
          << to_string(mode) << " cycle " << k;
    }
    if (mode == DesignMode::kConfigured) {
      EXPECT_EQ(run.design, table1());
    } else {
      EXPECT_EQ(run.design.delay_cycles, 6) << to_string(mode);
      EXPECT_NEAR(run.design.delay_fraction, 0.5, 0.02) << to_string(mode);
      EXPECT_NEAR(run.design.shaft_inertia_kgm2, 0.8, 0.8 * 0.01) << to_string(mode);
      EXPECT_NEAR(run.design.target_inertia_kgm2(), table1().target_inertia_kgm2(), 1e-9);
    }
  }
}

// Identified on data that cannot determine the plant (no excitation, a constant input: a
// constant command): the configured design is kept, and said.
TEST(SelfTuningLoop, IdentifiedKeepsTheConfiguredDesignWhenNotDetermined) {
  ControllerConfig c = loop_config(DesignMode::kIdentified, 0.0, 1.0, 12.0);
  c.sine_amplitude_nm = 0.0;
  c.sine_offset_nm = 5.0;
  // The plant as designed, holding the steady state's command Delta T/M before the start: the
  // loop stays in that steady state.
  Plant plant(4, 0.5, 0.72, 50.0, 0.0, 0.5);
  const LoopRun run = run_loop(c, plant, 500);
  EXPECT_TRUE(redesign_cycles(run.cycles).empty());
  EXPECT_TRUE(run.stats.identification_done);
  EXPECT_FALSE(run.stats.identification_applied);
  EXPECT_EQ(run.stats.redesigns, 0u);
  EXPECT_FALSE(run.stats.identification.valid &&
               SelfTuning(c.tuning, c.excitation, c.design).determined(run.stats.identification));
  EXPECT_EQ(run.design, c.design);
  for (const Cycle& cy : run.cycles) ASSERT_NEAR(cy.rec.command_nm, 0.5, 1e-9);
}

// The loop on a loaded machine (what the VM scene e2e_identify_vm saw under a CPU hog per core:
// 4 overruns in the 10 s window, and the estimate refused): the controller's timer skips a slot
// now and then (no cycle: the drive holds its target), and some cycles are late by delta (their
// SYNC went out late: the speed sampled, and the command actuated, delta late), which the core is
// told (ControllerCore::cycle_timing). The plant here does exactly that.
struct LoadedLoop {
  std::vector<ControlRecord> records;
  SelfTuningStats stats;
  CompensationDesign design;
};

LoadedLoop run_loaded(const ControllerConfig& c, std::size_t n,
                      const std::vector<std::size_t>& skip, const std::vector<std::size_t>& late,
                      double delta_s) {
  const int k0 = 3;
  const double lambda = 0.7, j = 0.8;
  ControllerCore core(c, nullptr, nullptr);
  double speed = 50.0;
  core.reset(0.0, speed);
  std::vector<double> u(n, 0.0), shift(n, 0.0);  // commands by slot, their switch's lateness
  auto has = [](const std::vector<std::size_t>& v, std::size_t k) {
    return std::find(v.begin(), v.end(), k) != v.end();
  };
  auto cmd = [&](std::ptrdiff_t i) { return i < 0 ? 0.0 : u[static_cast<std::size_t>(i)]; };
  std::mt19937_64 rng(23);
  std::normal_distribution<double> noise(0.0, 2e-4);
  LoadedLoop out;
  for (std::size_t k = 0; k < n; ++k) {
    const auto kk = static_cast<std::ptrdiff_t>(k);
    const double u1 = cmd(kk - k0 - 1);
    if (has(skip, k)) {
      u[k] = u[k - 1];  // the drive holds its target
    } else {
      const bool is_late = has(late, k);
      model::FeedbackMsg fb;
      fb.speed_radps = speed + (is_late ? delta_s * u1 / j : 0.0);
      fb.applied_torque_nm = u1;
      core.cycle_timing(is_late ? delta_s : 0.0);
      ControlRecord rec;
      core.step(fb, true, static_cast<double>(k) * kPeriod, rec);
      out.records.push_back(rec);
      u[k] = rec.command_nm;
      if (is_late) shift[k] = delta_s / kPeriod;
    }
    const double lam = lambda + (kk >= k0 ? shift[k - k0] : 0.0);
    speed += kPeriod / j * (lam * u1 + (1.0 - lam) * cmd(kk - k0)) + noise(rng);
  }
  out.stats = core.tuning().stats();
  out.design = core.strategy().design();
  return out;
}

TEST(SelfTuningLoop, IdentifiedRedesignsDespiteAFewOverrunsAndLateCycles) {
  // The scene's window: 10 s from t = 0, a 2 N m PRBS, 4 overruns and 3 cycles 11 ms late (beyond
  // the quarter period).
  const ControllerConfig c = loop_config(DesignMode::kIdentified, 2.0, 0.0, 10.0);
  const std::vector<std::size_t> skip = {40, 95, 150, 205}, late = {60, 120, 180};
  const LoadedLoop run = run_loaded(c, 400, skip, late, 0.011);
  std::size_t marked = 0;
  for (const ControlRecord& r : run.records) marked += (r.flags & kRecordLate) != 0 ? 1 : 0;
  EXPECT_EQ(marked, late.size());
  const SelfTuningStats& st = run.stats;
  ASSERT_TRUE(st.identification_done);
  const ident::RecursiveEstimate& e = st.identification;
  EXPECT_EQ(st.identification_refusal, TuningRefusal::kNone)
      << SelfTuning(c.tuning, c.excitation, c.design).refusal_text(st.identification_refusal, e);
  EXPECT_TRUE(st.identification_applied);
  EXPECT_EQ(st.redesigns, 1u);
  // The rows they touch, counted (k0 = 3: recursive_identify_test.cpp works them out): a skipped
  // slot 4 gaps and 1 late, a late cycle 4 late; the rest of the 240 rows used.
  EXPECT_EQ(e.excluded.gaps, 4 * skip.size());
  EXPECT_EQ(e.excluded.late, skip.size() + 4 * late.size());
  EXPECT_EQ(e.rows, 240u - e.excluded.total());
  // The plant within its intervals, and the design from it.
  EXPECT_EQ(e.k0, 3);
  EXPECT_LE(std::abs(e.lambda - 0.7), e.lambda_half_width);
  EXPECT_LE(std::abs(e.inertia_kgm2 - 0.8), e.inertia_half_width);
  EXPECT_EQ(run.design.delay_cycles, 3);
  EXPECT_NEAR(run.design.delay_fraction, 0.7, e.lambda_half_width);
  EXPECT_NEAR(run.design.shaft_inertia_kgm2, 0.8, e.inertia_half_width);
  EXPECT_NEAR(run.design.target_inertia_kgm2(), 7.2, 1e-9);
}

TEST(SelfTuningLoop, IdentifiedSaysWhyWhenTooManyCyclesAreMissed) {
  // An overrun every 20 cycles (12 in the window): each costs the winner 5 of the 240 rows, and
  // 180 are left, fewer than the 200 an estimate needs. The configured design is kept, and said.
  const ControllerConfig c = loop_config(DesignMode::kIdentified, 2.0, 0.0, 10.0);
  std::vector<std::size_t> skip;
  for (std::size_t k = 15; k < 250; k += 20) skip.push_back(k);
  ASSERT_EQ(skip.size(), 12u);
  const LoadedLoop run = run_loaded(c, 300, skip, {}, 0.0);
  const SelfTuningStats& st = run.stats;
  ASSERT_TRUE(st.identification_done);
  EXPECT_FALSE(st.identification_applied);
  EXPECT_EQ(st.redesigns, 0u);
  EXPECT_EQ(run.design, c.design);
  EXPECT_EQ(st.identification_refusal, TuningRefusal::kTooFewRows);
  const SelfTuning tuning(c.tuning, c.excitation, c.design);
  EXPECT_EQ(tuning.refusal_text(st.identification_refusal, st.identification),
            "too few rows: 180 of 200 (rows left out: 60: missing cycles 48, faulted 0, limited "
            "0, held feedback 0, late 12)");
}

// The slots from, from + step, ... below to: the overruns of a loaded run.
std::vector<std::size_t> every(std::size_t from, std::size_t step, std::size_t to) {
  std::vector<std::size_t> v;
  for (std::size_t k = from; k < to; k += step) v.push_back(k);
  return v;
}

// The same loaded loop with an extendable window (max_duration_s 20 s): instead of refusing at
// 10 s with 180 rows, the window goes on until the estimate has its 200. Counted by hand (k0 = 3,
// as above): every 20 slots add 15 rows, a skipped slot s costing the rows of s - 1 (late) and s
// to s + 3 (gaps); at slot 250 the window has 180, slots 250..253 add 4, 254..258 (the skip at
// 255) none, and the 200th row is that of slot 274 (184 + 16): the window closes at the first
// cycle after it, slot 275's being skipped, slot 276.
TEST(SelfTuningLoop, AnExtendableWindowGoesOnUntilItHasItsRows) {
  ControllerConfig c = loop_config(DesignMode::kIdentified, 2.0, 0.0, 10.0);
  c.excitation.max_duration_s = 20.0;
  const std::vector<std::size_t> skip = every(15, 20, 600);
  const LoadedLoop run = run_loaded(c, 600, skip, {}, 0.0);
  const SelfTuningStats& st = run.stats;
  ASSERT_TRUE(st.identification_done);
  const ident::RecursiveEstimate& e = st.identification;
  EXPECT_EQ(st.identification_refusal, TuningRefusal::kNone)
      << SelfTuning(c.tuning, c.excitation, c.design).refusal_text(st.identification_refusal, e);
  EXPECT_EQ(e.rows, 200u);
  EXPECT_NEAR(st.window_end_s, 276 * kPeriod, 1e-9);
  EXPECT_EQ(st.redesigns, 1u);
  EXPECT_NEAR(st.log[0].time_s, 276 * kPeriod, 1e-9);
  EXPECT_EQ(run.design.delay_cycles, 3);
  EXPECT_NEAR(run.design.delay_fraction, 0.7, e.lambda_half_width);
  EXPECT_NEAR(run.design.shaft_inertia_kgm2, 0.8, e.inertia_half_width);
  // Excited exactly until the close.
  for (const ControlRecord& r : run.records) {
    ASSERT_EQ((r.flags & kRecordExcited) != 0, r.time_s < st.window_end_s - 1e-9) << r.time_s;
  }
}

// An extendable window that never gets its rows closes at its latest end, and says why: an
// overrun every 8 slots costs the winner 5 rows of 8.
TEST(SelfTuningLoop, AnExtendableWindowClosesAtItsLatestEnd) {
  ControllerConfig c = loop_config(DesignMode::kIdentified, 2.0, 0.0, 10.0);
  c.excitation.max_duration_s = 12.0;
  const std::vector<std::size_t> skip = every(5, 8, 400);
  const LoadedLoop run = run_loaded(c, 400, skip, {}, 0.0);
  const SelfTuningStats& st = run.stats;
  ASSERT_TRUE(st.identification_done);
  EXPECT_EQ(st.identification_refusal, TuningRefusal::kTooFewRows);
  EXPECT_FALSE(st.identification_applied);
  EXPECT_EQ(run.design, c.design);
  // The first cycle at or after 12 s: slot 300, unless skipped (slot 301 then).
  const bool skipped = std::find(skip.begin(), skip.end(), 300u) != skip.end();
  EXPECT_NEAR(st.window_end_s, (skipped ? 301 : 300) * kPeriod, 1e-9);
}

// Configured mode with an extendable window: the estimator counts the rows (and only that), so
// the window, and the records the batch identification takes after the run, go on as long.
TEST(SelfTuningLoop, ConfiguredExtendsItsWindowToo) {
  ControllerConfig c = loop_config(DesignMode::kConfigured, 2.0, 0.0, 10.0);
  c.excitation.max_duration_s = 20.0;
  const std::vector<std::size_t> skip = every(15, 20, 600);
  const LoadedLoop run = run_loaded(c, 600, skip, {}, 0.0);
  EXPECT_NEAR(run.stats.window_end_s, 276 * kPeriod, 1e-9);
  EXPECT_EQ(run.stats.redesigns, 0u);
  EXPECT_EQ(run.design, c.design);
  // The batch estimate after the run (wtsim-controller --identify) takes the window as it ran:
  // the plant, on at least its 200 rows.
  const ident::Result batch = sim::identify_window(run.records, c);
  ASSERT_TRUE(batch.ok()) << batch.reason;
  EXPECT_GE(batch.estimate->cycles, 200u);
  EXPECT_EQ(batch.estimate->k0, 3);
  EXPECT_NEAR(batch.estimate->lambda, 0.7, 0.02);
  c.excitation.max_duration_s = 0.0;  // not extendable: the window's end as configured
  const LoadedLoop fixed = run_loaded(c, 600, skip, {}, 0.0);
  EXPECT_NEAR(fixed.stats.window_end_s, 250 * kPeriod, 1e-9);
  const ident::Result short_of_rows = sim::identify_window(fixed.records, c);
  EXPECT_EQ(short_of_rows.refusal, ident::Refusal::kGaps) << short_of_rows.reason;
}

// Tracking: a redesign when the estimate is determined and the design outside its region, at
// most once per min_interval_s. The plant's delay changes (3.7 to 4.2 cycles) right after the
// first redesign; the second waits for min_interval_s although it is due earlier (seen from
// outside: the estimate then determined and the design outside its region).
TEST(SelfTuningLoop, TrackingRespectsTheMinimumInterval) {
  ControllerConfig c = loop_config(DesignMode::kTracking, 2.0, 0.0, 200.0);
  c.tuning.min_interval_s = 40.0;
  c.tuning.forgetting = 0.99;
  Plant plant(3, 0.7, 0.8, 50.0, 2e-4);
  double first = -1.0, due_from = -1.0;
  const LoopRun run = run_loop(c, plant, 5000, [&](double t, ControllerCore& core, Plant& p) {
    const SelfTuningStats& s = core.tuning().stats();
    if (s.redesigns >= 1 && first < 0.0) {
      first = s.log[0].time_s;
      p.set(4, 0.2, 0.8);  // the plant changes at once
    }
    if (s.redesigns == 1 && due_from < 0.0 && core.tuning().determined(s.last) &&
        core.tuning().outside(s.last, core.tuning().design())) {
      due_from = t;
    }
  });
  const auto& v = run.cycles;
  const auto r = redesign_cycles(v);
  ASSERT_GE(r.size(), 2u);
  ASSERT_GT(first, 0.0);
  const double t1 = v[r[0]].rec.time_s, t2 = v[r[1]].rec.time_s;
  std::printf("tracking: redesigns at %.2f s and %.2f s (the second due from %.2f s), %u in all\n",
              t1, t2, due_from, run.stats.redesigns);
  EXPECT_EQ(t1, first);
  for (std::size_t i = 1; i < r.size(); ++i) {
    EXPECT_GE(v[r[i]].rec.time_s - v[r[i - 1]].rec.time_s, c.tuning.min_interval_s - 1e-9);
  }
  // The interval was what held it back: due well before t1 + min_interval_s, made there.
  ASSERT_GT(due_from, 0.0);
  EXPECT_LT(due_from, t1 + c.tuning.min_interval_s - 1.0);
  EXPECT_NEAR(t2, t1 + c.tuning.min_interval_s, kPeriod + 1e-9);
  // To the new plant.
  EXPECT_EQ(run.stats.log[1].design.delay_cycles, 4);
  EXPECT_NEAR(run.stats.log[1].design.delay_fraction, 0.2, 0.02);
  EXPECT_NEAR(run.stats.log[1].design.shaft_inertia_kgm2, 0.8, 0.008);
}

// The bumpless transfer, by the code's rule: at the redesign cycle the command is the last
// compensated command (the previous cycle's command without its excitation); then the offset
// (the command less the new design's compensated command) falls linearly to zero by
// min(|offset0| T / max(switch_ramp_s, T), rate limit T / 2) a cycle, never crossing zero.
void check_bumpless(const ControllerConfig& c, const std::vector<Cycle>& v, bool cap_binding) {
  const auto r = redesign_cycles(v);
  ASSERT_EQ(r.size(), 1u);
  const std::size_t s = r[0];
  const double last_u = v[s - 1].rec.command_nm - v[s - 1].excitation;
  EXPECT_NEAR(v[s].rec.command_nm - v[s].excitation, last_u, 1e-12);
  const double offset0 = last_u - v[s].compensated;
  const double ramp_step = std::abs(offset0) * kPeriod / std::max(c.tuning.switch_ramp_s, kPeriod);
  const double cap = 0.5 * c.protection.torque_rate_limit_nmps * kPeriod;
  EXPECT_EQ(ramp_step > cap, cap_binding) << "offset0 " << offset0;
  const double step = std::min(ramp_step, cap);
  std::printf("switch: offset %.4f N m, %.4f N m a cycle (ramp %.4f, cap %.4f)\n", offset0, step,
              ramp_step, cap);
  EXPECT_GT(std::abs(offset0), 0.05);  // a switch worth the name
  const auto cycles_to_zero = static_cast<std::size_t>(std::ceil(std::abs(offset0) / step));
  for (std::size_t j = 0; s + j < v.size(); ++j) {
    const Cycle& cy = v[s + j];
    ASSERT_EQ(cy.rec.flags & kRecordLimited, 0) << "cycle " << s + j;
    const double offset = cy.rec.command_nm - cy.excitation - cy.compensated;
    const double expected =
        std::copysign(std::max(0.0, std::abs(offset0) - static_cast<double>(j) * step), offset0);
    ASSERT_NEAR(offset, expected, 1e-9 * (1.0 + std::abs(offset0))) << "cycle " << s + j;
    if (j > 0) {
      const Cycle& p = v[s + j - 1];
      const double prev = p.rec.command_nm - p.excitation - p.compensated;
      ASSERT_LE(std::abs(prev) - std::abs(offset), cap + 1e-12) << "cycle " << s + j;
      ASSERT_GE(prev * offset, 0.0) << "cycle " << s + j;  // never across zero
    }
    if (j > cycles_to_zero) {
      ASSERT_EQ(offset, 0.0) << "cycle " << s + j;
    }
  }
  EXPECT_LT(s + cycles_to_zero + 1, v.size());
}

// A plant far from the design (J_s 2.4 against 0.72: M from 10 to 3) under a large Delta T: a
// large offset at the switch. With the ramp of 1 s the ramp sets the slope; with none, half the
// rate limit does.
TEST(SelfTuningLoop, BumplessTransferFollowsItsRule) {
  for (const bool capped : {false, true}) {
    SCOPED_TRACE(capped ? "capped by the rate limit" : "the ramp");
    ControllerConfig c = loop_config(DesignMode::kIdentified, 2.0, 1.0, 12.0);
    c.sine_offset_nm = 80.0;
    c.tuning.switch_ramp_s = capped ? 0.0 : 1.0;
    c.protection.torque_rate_limit_nmps = capped ? 250.0 : 2500.0;
    Plant plant(2, 0.3, 2.4, 20.0, 2e-4, 8.0);
    const LoopRun run = run_loop(c, plant, 500);
    check_bumpless(c, run.cycles, capped);
  }
}

}  // namespace
}  // namespace wtsim::control
