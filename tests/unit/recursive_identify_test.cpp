// The recursive estimate (ident::RecursiveIdentifier) against the batch one (ident::identify)
// and against synthetic plants of known parameters.

#include "wtsim/ident/recursive.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "../support/alloc_counter.hpp"
#include "../support/prbs.hpp"
#include "common.hpp"
#include "wtsim/ident/identify.hpp"

namespace wtsim::ident {
namespace {

using ::testing::HasSubstr;

using test::kPeriod;

struct Delay {
  int k0 = 3;
  double lambda = 0.7;
};

struct ChangingPlant {
  Delay delay;
  double inertia = 0.8;
  double friction = 0.0;
  // From this cycle on the delay is `later` (a plant that changes).
  std::size_t change_at = static_cast<std::size_t>(-1);
  Delay later;
};

using test::prbs;  // tests/support/prbs.hpp

// The plant at the sampling instants in closed form (J omega' = tau - b omega integrated exactly
// over the two pieces of each period: u_{k-k0-1} for lambda T, then u_{k-k0}), plus a white error
// of standard deviation sigma on each increment. Commands before the first: 0.
std::vector<CycleSample> run_changing_plant(const ChangingPlant& p, const std::vector<double>& u,
                                            double w0, double sigma = 0.0, std::uint64_t seed = 1) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  const double j = p.inertia, b = p.friction;
  auto piece = [&](double w, double tau, double dt) {
    if (b == 0.0) return w + tau / j * dt;
    const double phi = std::exp(-b * dt / j);
    return phi * w + (1.0 - phi) * tau / b;
  };
  auto cmd = [&](std::ptrdiff_t i) { return i < 0 ? 0.0 : u[static_cast<std::size_t>(i)]; };
  std::vector<CycleSample> s(u.size());
  double w = w0;
  for (std::size_t k = 0; k < u.size(); ++k) {
    s[k].time_s = static_cast<double>(k) * kPeriod;
    s[k].speed_radps = w;
    s[k].command_nm = u[k];
    const Delay& d = k >= p.change_at ? p.later : p.delay;
    const auto kk = static_cast<std::ptrdiff_t>(k);
    const double u1 = cmd(kk - d.k0 - 1), u0 = cmd(kk - d.k0);
    w = piece(piece(w, u1, d.lambda * kPeriod), u0, (1.0 - d.lambda) * kPeriod);
    if (sigma > 0.0) w += sigma * noise(rng);
  }
  return s;
}

RecursiveEstimate run(const RecursiveOptions& o, const std::vector<CycleSample>& s) {
  RecursiveIdentifier id(o);
  for (const CycleSample& c : s) id.add(c);
  return id.estimate();
}

// The rows the recursive estimate may use, counted here from identify.hpp's rule directly: the
// samples i - k0_max - 2 .. i consecutive on the period grid (i the newest, cycle k + 1), none
// faulted, the commands of samples i - k0_max - 2 .. i - k0_min - 1 not limited, the feedback of
// samples i - 1 and i fresh.
std::size_t count_rows(const std::vector<CycleSample>& s, int k0_min, int k0_max) {
  std::size_t n = 0;
  const auto span = static_cast<std::size_t>(k0_max) + 2;
  for (std::size_t i = span; i < s.size(); ++i) {
    bool ok = true;
    for (std::size_t j = i - span; j <= i; ++j) {
      if (j > i - span && std::abs(s[j].time_s - s[j - 1].time_s - kPeriod) > 0.25 * kPeriod) {
        ok = false;
      }
      if (s[j].faulted) ok = false;
      if (j <= i - static_cast<std::size_t>(k0_min) - 1 && s[j].limited) ok = false;
    }
    if (s[i].feedback_held || s[i - 1].feedback_held) ok = false;
    n += ok ? 1 : 0;
  }
  return n;
}

// With forgetting 1 the recursive estimate is the batch least squares on the same rows: the same
// k0 from the bank, and the winner's coefficients and OLS intervals of the batch estimate fitted
// on the common rows (the batch with the one candidate, on the record less its first
// k0_max - k0 cycles: its rows are then the common ones).
void check_against_batch(bool friction) {
  SCOPED_TRACE(friction ? "with friction" : "without friction");
  ChangingPlant p;
  p.friction = friction ? 0.05 : 0.0;
  const auto s = run_changing_plant(p, prbs(1500, friction ? 5.0 : 0.0, 2.0, 31), 100.0, 2e-3, 4);
  RecursiveOptions ro;
  ro.k0_min = 1;
  ro.k0_max = 6;
  ro.estimate_friction = friction;
  const RecursiveEstimate r = run(ro, s);

  IdentifyOptions bo;
  bo.k0_min = ro.k0_min;
  bo.k0_max = ro.k0_max;
  bo.estimate_friction = friction;
  bo.covariance = Covariance::kOls;
  bo.period_s = kPeriod;
  const Result bank = identify(s, bo);
  ASSERT_TRUE(bank.ok()) << bank.reason;
  EXPECT_EQ(r.k0, bank.estimate->k0);
  EXPECT_EQ(r.rows, bank.estimate->common_rows);

  bo.k0_min = bo.k0_max = r.k0;
  const std::vector<CycleSample> trimmed(s.begin() + (ro.k0_max - r.k0), s.end());
  const Result one = identify(trimmed, bo);
  ASSERT_TRUE(one.ok()) << one.reason;
  const Estimate& b = *one.estimate;
  ASSERT_EQ(b.cycles, r.rows);
  ASSERT_TRUE(r.valid);
  EXPECT_EQ(r.k0, p.delay.k0);
  EXPECT_NEAR(r.lambda / b.lambda, 1.0, 1e-6);
  EXPECT_NEAR(r.inertia_kgm2 / b.inertia_kgm2, 1.0, 1e-6);
  if (friction) {
    EXPECT_NEAR(r.viscous_friction_nms / b.viscous_friction_nms, 1.0, 1e-6);
  } else {
    EXPECT_EQ(r.viscous_friction_nms, 0.0);
    EXPECT_EQ(r.friction_half_width, 0.0);
  }
  EXPECT_NEAR(r.residual_rms / b.residual_rms, 1.0, 1e-6);
  EXPECT_DOUBLE_EQ(r.effective_rows, static_cast<double>(r.rows));
  // The standard errors: the half-widths over the recursive estimate's t quantile, Student's at
  // min_rows - p degrees of freedom (the batch's is at cycles - p).
  const double t = student_t_quantile(0.975, static_cast<double>(ro.min_rows) - (friction ? 3 : 2));
  EXPECT_NEAR(r.lambda_half_width / t / b.lambda_se, 1.0, 1e-4);
  EXPECT_NEAR(r.inertia_half_width / t / b.inertia_se, 1.0, 1e-4);
  if (friction) {
    EXPECT_NEAR(r.friction_half_width / t / b.friction_se, 1.0, 1e-4);
  }
  // And the half-widths themselves, within the two t quantiles' difference (0.5 %).
  EXPECT_NEAR(r.lambda_half_width / (b.t_quantile * b.lambda_se), 1.0, 0.01);
  EXPECT_NEAR(r.inertia_half_width / (b.t_quantile * b.inertia_se), 1.0, 0.01);
  // k0: the a-priori residuals against the batch's a-posteriori ones; both clear.
  EXPECT_GT(r.k0_margin, 3.0);
  EXPECT_GT(bank.estimate->k0_margin, 3.0);
  EXPECT_NEAR(r.k0_log_likelihood_ratio, r.effective_rows * std::log(r.k0_margin), 1e-9);
}

TEST(RecursiveIdentify, WithoutForgettingIsTheBatchOls) {
  check_against_batch(true);
  check_against_batch(false);
}

void expect_truth(const RecursiveEstimate& r, const ChangingPlant& p, double tol) {
  ASSERT_TRUE(r.valid);
  EXPECT_EQ(r.k0, p.delay.k0);
  EXPECT_NEAR(r.lambda, p.delay.lambda, tol);
  EXPECT_NEAR(r.inertia_kgm2 / p.inertia, 1.0, tol);
  EXPECT_NEAR(r.viscous_friction_nms, p.friction, tol);
}

TEST(RecursiveIdentify, RecoversTheClosedFormPlant) {
  // Noiseless: the least-squares estimate is the truth; the initial P's prior is what is left.
  for (const auto& [k0, l] :
       std::vector<std::pair<int, double>>{{3, 0.7}, {1, 0.3}, {8, 0.5}, {4, 0.05}, {2, 0.93}}) {
    SCOPED_TRACE("k0 " + std::to_string(k0) + " lambda " + std::to_string(l));
    ChangingPlant p;
    p.delay = {k0, l};
    RecursiveOptions o;
    expect_truth(run(o, run_changing_plant(p, prbs(1500, 0.0, 2.0, 9), 100.0)), p, 1e-7);
    p.friction = 0.05;
    o.estimate_friction = true;
    expect_truth(run(o, run_changing_plant(p, prbs(1500, 5.0, 2.0, 10), 100.0)), p, 1e-7);
    // With noise: within the intervals' scale.
    const RecursiveEstimate r =
        run(o, run_changing_plant(p, prbs(1500, 5.0, 2.0, 11), 100.0, 2e-3, 3));
    expect_truth(r, p, 0.02);
    EXPECT_LT(std::abs(r.lambda - l), 1.5 * r.lambda_half_width);
    EXPECT_LT(std::abs(r.inertia_kgm2 - p.inertia), 1.5 * r.inertia_half_width);
    EXPECT_NEAR(r.residual_rms, 2e-3, 2e-4);
  }
}

TEST(RecursiveIdentify, LeavesOutHeldLimitedFaultedAndMissingCycles) {
  ChangingPlant p;
  p.friction = 0.05;
  RecursiveOptions o;
  o.estimate_friction = true;
  const auto clean = run_changing_plant(p, prbs(2000, 5.0, 2.0, 12), 100.0);
  const std::size_t all = clean.size() - static_cast<std::size_t>(o.k0_max) - 2;
  ASSERT_EQ(count_rows(clean, o.k0_min, o.k0_max), all);
  ASSERT_EQ(run(o, clean).rows, all);
  const auto window = static_cast<std::size_t>(o.k0_max) + 3;  // cycles a row spans
  const auto taps = static_cast<std::size_t>(o.k0_max - o.k0_min) + 2;
  {
    // One held feedback: the two increments touching it.
    auto s = clean;
    s[500].feedback_held = true;
    s[500].speed_radps = s[499].speed_radps;
    EXPECT_EQ(run(o, s).rows, all - 2);
  }
  {
    // One limited command: the rows with it among the taps.
    auto s = clean;
    s[500].limited = true;
    s[500].command_nm = 400.0;
    EXPECT_EQ(run(o, s).common_rows, all - taps);
    EXPECT_EQ(run(o, s).rows, all - 2);  // the winner's: the two rows with it as a tap
  }
  {
    // One faulted cycle: every row whose cycles include it.
    auto s = clean;
    s[500].faulted = true;
    s[500].speed_radps = 0.0;
    EXPECT_EQ(run(o, s).common_rows, all - window);
    EXPECT_EQ(run(o, s).rows, all - static_cast<std::size_t>(p.delay.k0) - 3);  // k0 + 3 rows
  }
  {
    // One cycle missing: every row that would span it.
    auto s = clean;
    s.erase(s.begin() + 500);
    // Every candidate's: the window; the winner's: the two increments touching it, the two rows
    // with it as a tap and the row with the command before it (actuated at a late SYNC) as one.
    EXPECT_EQ(run(o, s).common_rows, all - window);
    EXPECT_EQ(run(o, s).rows, all - 5);
    EXPECT_EQ(run(o, s).excluded.gaps, 4u);
    EXPECT_EQ(run(o, s).excluded.late, 1u);
  }
  // All of them, as in the batch test, against the count here and the batch's common rows.
  auto s = clean;
  for (std::size_t j : {100u, 101u, 400u, 1234u}) {
    s[j].feedback_held = true;
    s[j].speed_radps = s[j - 1].speed_radps;
  }
  for (std::size_t j : {300u, 800u, 801u}) {
    s[j].limited = true;
    s[j].command_nm = 400.0;
  }
  for (std::size_t j = 1500; j < 1520; ++j) {
    s[j].faulted = true;
    s[j].command_nm = -50.0;
    s[j].speed_radps = 0.0;
  }
  s.erase(s.begin() + 1700, s.begin() + 1705);
  s.erase(s.begin() + 600);
  // A cycle off the grid (a late record, half a period): a break too.
  s[1000].time_s += 0.5 * kPeriod;
  const RecursiveEstimate r = run(o, s);
  EXPECT_EQ(r.common_rows, count_rows(s, o.k0_min, o.k0_max));
  EXPECT_LT(r.common_rows, all - 90);
  EXPECT_GT(r.rows, r.common_rows);  // the winner's own: only the rows each cycle touches for it
  expect_truth(r, p, 1e-7);
  // The batch refuses the off-grid cycle; without it, the same common rows.
  s[1000].time_s -= 0.5 * kPeriod;
  IdentifyOptions bo;
  bo.period_s = kPeriod;
  const Result b = identify(s, bo);
  ASSERT_TRUE(b.ok()) << b.reason;
  EXPECT_EQ(run(o, s).common_rows, b.estimate->common_rows);
  EXPECT_EQ(run(o, s).common_rows, count_rows(s, o.k0_min, o.k0_max));
}

// A loaded machine's window, as seen on the real pair (the VM scene e2e_identify_vm under a CPU
// hog per core): the controller's timer skips a slot after an overrun (no SYNC: the drive holds
// its target, the record's time jumps 2 T), and some cycles are late (their SYNC went out, or was
// handled, delta late: the speed sampled delta late, the command actuated delta late). The plant
// here does exactly that, in closed form; the late cycles are marked (CycleSample::late).
struct LoadedWindow {
  std::vector<CycleSample> samples;
  std::vector<std::size_t> skipped, late;  // slots on the period grid
};

LoadedWindow loaded_window(const ChangingPlant& p, const std::vector<double>& u0,
                           const std::vector<std::size_t>& skipped,
                           const std::vector<std::size_t>& late, double delta_s, double sigma,
                           std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> u = u0;
  for (std::size_t s : skipped) u[s] = u[s - 1];  // no cycle: the drive holds its target
  std::vector<double> shift(u.size(), 0.0);       // of each command's switch, in periods
  for (std::size_t l : late) shift[l] = delta_s / kPeriod;
  const double j = p.inertia;
  const int k0 = p.delay.k0;
  auto cmd = [&](std::ptrdiff_t i) { return i < 0 ? 0.0 : u[static_cast<std::size_t>(i)]; };
  LoadedWindow w;
  w.skipped = skipped;
  w.late = late;
  double speed = 100.0;
  for (std::size_t k = 0; k < u.size(); ++k) {
    const auto kk = static_cast<std::ptrdiff_t>(k);
    const double u1 = cmd(kk - k0 - 1), u0k = cmd(kk - k0);
    const double lam = p.delay.lambda + (kk - k0 >= 0 ? shift[k - k0] : 0.0);
    const bool is_late = std::find(late.begin(), late.end(), k) != late.end();
    if (std::find(skipped.begin(), skipped.end(), k) == skipped.end()) {
      CycleSample c;
      c.time_s = static_cast<double>(k) * kPeriod;
      // Sampled delta late: the torque in effect then is u_{k-k0-1} (delta < lambda T).
      c.speed_radps = speed + (is_late ? delta_s * u1 / j : 0.0);
      c.command_nm = u[k];
      c.late = is_late;
      w.samples.push_back(c);
    }
    speed += kPeriod / j * (lam * u1 + (1.0 - lam) * u0k);
    if (sigma > 0.0) speed += sigma * noise(rng);
  }
  return w;
}

TEST(RecursiveIdentify, LeavesOutOnlyTheRowsThatMissedAndLateCyclesTouch) {
  // The scene's window: 10 s of a 2 N m PRBS (250 cycles, 240 rows with k0 up to 8), 4 overruns
  // (the scene's count) and 3 late cycles of 11 ms.
  ChangingPlant p;  // (3, 0.7), J_s 0.8
  const std::vector<std::size_t> skipped = {40, 95, 150, 205}, late = {60, 120, 180};
  const LoadedWindow w = loaded_window(p, prbs(250, 0.0, 2.0, 81), skipped, late, 0.011, 2e-4, 8);
  RecursiveOptions o;
  const RecursiveEstimate r = run(o, w.samples);
  // The winner's (d = 3) rows, in closed form: a skipped slot s, absent, takes the increments
  // into and out of it (rows s - 1, s: gaps) and the rows with it as a tap (s + 3, s + 4: gaps);
  // the command before it, u_{s-1}, actuated at a SYNC that came late, the row with it as the
  // only such tap (s + 2: late). A late cycle l: rows l - 1, l (its speed) and l + 3, l + 4 (its
  // command): late.
  const std::size_t all = 250 - static_cast<std::size_t>(o.k0_max) - 2;
  ASSERT_TRUE(r.valid);
  EXPECT_EQ(r.k0, 3);
  EXPECT_EQ(r.excluded.gaps, 4 * skipped.size());
  EXPECT_EQ(r.excluded.late, 1 * skipped.size() + 4 * late.size());
  EXPECT_EQ(r.excluded.total(), r.excluded.gaps + r.excluded.late);
  EXPECT_EQ(r.rows, all - r.excluded.total());
  EXPECT_EQ(r.rows, 240u - 20u - 12u);
  // Every candidate's common rows: a skipped slot s takes rows s - 1 .. s + 9 (its speed, and
  // its and u_{s-1}'s taps for k0 = 1 .. 8), a late cycle l rows l - 1 .. l + 9.
  EXPECT_EQ(r.common_rows, all - 11 * skipped.size() - 11 * late.size());
  // The plant within its intervals (noise only: the touched rows are out).
  EXPECT_LE(std::abs(r.lambda - p.delay.lambda), r.lambda_half_width);
  EXPECT_LE(std::abs(r.inertia_kgm2 - p.inertia), r.inertia_half_width);
  EXPECT_LT(r.lambda_half_width, 0.05);
  EXPECT_LT(r.inertia_half_width, 0.05 * r.inertia_kgm2);

  // The same without the noise: exact (the touched rows would not be).
  const LoadedWindow exact =
      loaded_window(p, prbs(250, 0.0, 2.0, 81), skipped, late, 0.011, 0.0, 8);
  const RecursiveEstimate x = run(o, exact.samples);
  ASSERT_TRUE(x.valid);
  EXPECT_NEAR(x.lambda, p.delay.lambda, 1e-7);
  EXPECT_NEAR(x.inertia_kgm2 / p.inertia, 1.0, 1e-7);
  // Unmarked, the late cycles spoil it: the marks are what keeps it exact.
  std::vector<CycleSample> unmarked = exact.samples;
  for (CycleSample& c : unmarked) c.late = false;
  const RecursiveEstimate u = run(o, unmarked);
  EXPECT_GT(u.residual_rms, 1e-4);  // the 11 ms's error in the rows they touch
  EXPECT_LT(x.residual_rms, 1e-9);
  EXPECT_GT(std::abs(u.lambda - p.delay.lambda), 1e-4);

  // The batch estimate on the same window: the same winner's rows and common rows, the same
  // exclusions, the plant exactly.
  IdentifyOptions bo;
  bo.period_s = kPeriod;
  bo.estimate_friction = false;
  const Result b = identify(exact.samples, bo);
  ASSERT_TRUE(b.ok()) << b.reason;
  EXPECT_EQ(b.estimate->k0, 3);
  EXPECT_NEAR(b.estimate->lambda, p.delay.lambda, 1e-7);
  EXPECT_NEAR(b.estimate->inertia_kgm2 / p.inertia, 1.0, 1e-7);
  EXPECT_EQ(b.estimate->common_rows, x.common_rows);
  // The batch's refit starts k0_max - k0 rows earlier (it needs no taps beyond k0's).
  EXPECT_EQ(b.estimate->cycles, x.rows + static_cast<std::size_t>(o.k0_max - 3));
  EXPECT_EQ(b.excluded.total(), 11 * skipped.size() + 11 * late.size());
}

TEST(RecursiveIdentify, ForgettingFollowsADelayChange) {
  // The delay goes from (4, 0.5) to (5, 0.2) at cycle 4000; rho = 0.995, a memory of 200 rows.
  ChangingPlant p;
  p.delay = {4, 0.5};
  p.change_at = 4000;
  p.later = {5, 0.2};
  const auto s = run_changing_plant(p, prbs(8000, 0.0, 2.0, 41), 100.0, 2e-3, 5);
  RecursiveOptions o;
  o.forgetting = 0.995;
  RecursiveIdentifier id(o);
  std::size_t settled = s.size();  // the cycle from which k0 = 5 and lambda near 0.2 hold
  double before_lambda = 0.0;
  int before_k0 = 0;
  for (std::size_t k = 0; k < s.size(); ++k) {
    id.add(s[k]);
    const RecursiveEstimate e = id.estimate();
    if (k + 1 == p.change_at) {
      ASSERT_TRUE(e.valid);
      before_k0 = e.k0;
      before_lambda = e.lambda;
    }
    if (k >= p.change_at) {
      const bool there = e.valid && e.k0 == 5 && std::abs(e.lambda - 0.2) < 0.02;
      if (!there) settled = s.size();
      if (there && settled == s.size()) settled = k;
    }
  }
  EXPECT_EQ(before_k0, 4);
  EXPECT_NEAR(before_lambda, 0.5, 0.02);
  ASSERT_LT(settled, s.size());
  std::printf("delay change: settled %zu cycles after it\n", settled - p.change_at);
  // Within three memory lengths (the old rows' weight then e^-3, 5 %).
  EXPECT_LE(settled - p.change_at, 600u);
}

TEST(RecursiveIdentify, NoWindUpWithoutExcitation) {
  // Under forgetting (rho = 0.99, a memory of 100 rows): excited, then 400 s of a constant
  // command (nothing on the split between the taps: the delay), excited again, then 800 s of a
  // zero command (nothing at all), excited again. Without a bound P grows by 1/rho a row in the
  // directions without information (e^100 over the first stretch): measured so, the half-width
  // of lambda reached 2.6e5 and the estimate k0 = 1, lambda = 0.99 at the end of the zero
  // command. With it forgetting stops instead: the rows seen before are kept.
  ChangingPlant p;
  RecursiveOptions o;
  o.forgetting = 0.99;
  std::vector<double> u = prbs(1000, 0.0, 2.0, 51);
  u.resize(11000, 0.5);
  std::vector<double> again = prbs(1000, 0.0, 2.0, 52);
  u.insert(u.end(), again.begin(), again.end());
  u.resize(32000, 0.0);
  again = prbs(2000, 0.0, 2.0, 53);
  u.insert(u.end(), again.begin(), again.end());
  const auto s = run_changing_plant(p, u, 100.0, 2e-3, 6);
  RecursiveIdentifier id(o);
  double worst = 0.0, widest = 0.0, longest = 0.0, steady_width = 0.0;
  for (std::size_t k = 0; k < s.size(); ++k) {
    id.add(s[k]);
    if (k < 500) continue;
    const RecursiveEstimate e = id.estimate();
    ASSERT_TRUE(e.valid) << k;
    ASSERT_EQ(e.k0, 3) << k;
    worst = std::max(worst, std::abs(e.lambda - p.delay.lambda));
    widest = std::max(widest, e.lambda_half_width);
    longest = std::max(longest, e.effective_rows);
    if (k == 999) steady_width = e.lambda_half_width;
  }
  const RecursiveEstimate end = id.estimate();
  std::printf(
      "no excitation: |lambda - truth| at most %.4g, half-width at most %.4g (%.4g excited), "
      "effective rows up to %.4g\n",
      worst, widest, steady_width, longest);
  // The largest error is the first rows of excitation again, on the little information kept
  // (at least 1/kInflationBound of the memory's): 10 half-widths, 0.02.
  EXPECT_LT(worst, 0.05);
  EXPECT_LT(widest, 1.0);
  EXPECT_GT(longest, 50.0 / (1.0 - o.forgetting));  // forgetting stopped
  // Back to the memory of 100 rows, and the truth, once excited again.
  EXPECT_NEAR(end.effective_rows, 1.0 / (1.0 - o.forgetting), 1.0);
  EXPECT_LT(std::abs(end.lambda - p.delay.lambda), 2.0 * end.lambda_half_width);
  EXPECT_NEAR(end.lambda_half_width, steady_width, 0.5 * steady_width);
}

TEST(RecursiveIdentify, NotValidBeforeMinRowsAndAfterReset) {
  ChangingPlant p;
  const auto s = run_changing_plant(p, prbs(400, 0.0, 2.0, 61), 100.0);
  RecursiveOptions o;
  RecursiveIdentifier id(o);
  for (std::size_t k = 0; k < s.size(); ++k) {
    id.add(s[k]);
    const RecursiveEstimate e = id.estimate();
    EXPECT_EQ(e.valid, e.rows >= o.min_rows) << k;
  }
  EXPECT_TRUE(id.estimate().valid);
  id.reset();
  const RecursiveEstimate e = id.estimate();
  EXPECT_FALSE(e.valid);
  EXPECT_EQ(e.rows, 0u);
  EXPECT_EQ(e.effective_rows, 0.0);
  // And it learns again from scratch, to the same answer.
  for (const CycleSample& c : s) id.add(c);
  const RecursiveEstimate again = id.estimate();
  EXPECT_EQ(again.rows, s.size() - static_cast<std::size_t>(o.k0_max) - 2);
  EXPECT_EQ(again.lambda, run(o, s).lambda);
}

TEST(RecursiveIdentify, AddAndEstimateDoNotAllocate) {
  ChangingPlant p;
  p.friction = 0.05;
  auto s = run_changing_plant(p, prbs(4000, 5.0, 2.0, 71), 100.0, 2e-3, 7);
  for (std::size_t j = 1000; j < 1010; ++j) s[j].faulted = true;
  s[2000].time_s += 3.0 * kPeriod;
  RecursiveOptions o;
  o.estimate_friction = true;
  o.forgetting = 0.995;
  RecursiveIdentifier id(o);
  double sum = 0.0;
  const test::AllocationGuard guard;
  for (const CycleSample& c : s) {
    id.add(c);
    sum += id.estimate().lambda;
  }
  id.reset();
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_GT(sum, 0.0);
}

std::string refusal(const RecursiveOptions& o) {
  try {
    validate(o);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(RecursiveIdentify, ValidateNamesTheBadOption) {
  EXPECT_EQ(refusal({}), "");
  RecursiveOptions o;
  o.k0_min = -1;
  EXPECT_THAT(refusal(o), HasSubstr("k0_min"));
  o = {};
  o.k0_min = 5;
  o.k0_max = 4;
  EXPECT_THAT(refusal(o), HasSubstr("k0_max"));
  o = {};
  o.k0_min = 1;
  o.k0_max = 9;  // 9 candidates
  EXPECT_THAT(refusal(o), HasSubstr("k0_max - k0_min"));
  o = {};
  o.k0_min = 20;
  o.k0_max = 22;
  EXPECT_THAT(refusal(o), HasSubstr("k0_max"));
  o = {};
  o.period_s = 0.0;
  EXPECT_THAT(refusal(o), HasSubstr("period_s"));
  o.period_s = std::numeric_limits<double>::infinity();
  EXPECT_THAT(refusal(o), HasSubstr("period_s"));
  o = {};
  o.forgetting = 0.0;
  EXPECT_THAT(refusal(o), HasSubstr("forgetting"));
  o.forgetting = 1.01;
  EXPECT_THAT(refusal(o), HasSubstr("forgetting"));
  o.forgetting = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(refusal(o), HasSubstr("forgetting"));
  o = {};
  o.confidence = 1.0;
  EXPECT_THAT(refusal(o), HasSubstr("confidence"));
  o = {};
  o.min_rows = 3;
  EXPECT_THAT(refusal(o), HasSubstr("min_rows"));
  // The constructor validates.
  EXPECT_THROW(RecursiveIdentifier{o}, std::invalid_argument);
}

}  // namespace
}  // namespace wtsim::ident
