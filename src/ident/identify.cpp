#include "wtsim/ident/identify.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include "plant_map.hpp"

namespace wtsim::ident {

std::string_view to_string(Refusal r) {
  switch (r) {
    case Refusal::kNone:
      return "none";
    case Refusal::kBadInput:
      return "bad_input";
    case Refusal::kTooShort:
      return "too_short";
    case Refusal::kGaps:
      return "gaps";
    case Refusal::kSaturated:
      return "saturated";
    case Refusal::kFaulted:
      return "faulted";
    case Refusal::kNoExcitation:
      return "no_excitation";
    case Refusal::kNotDetermined:
      return "not_determined";
  }
  return "unknown";
}

double normal_quantile(double p) {
  if (!(p > 0.0 && p < 1.0)) return std::numeric_limits<double>::quiet_NaN();
  // Acklam's rational approximation (relative error 1.15e-9), then one Halley step on erfc.
  static constexpr std::array<double, 6> a = {-3.969683028665376e+01, 2.209460984245205e+02,
                                              -2.759285104469687e+02, 1.383577518672690e+02,
                                              -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr std::array<double, 5> b = {-5.447609879822406e+01, 1.615858368580409e+02,
                                              -1.556989798598866e+02, 6.680131188771972e+01,
                                              -1.328068155288572e+01};
  static constexpr std::array<double, 6> c = {-7.784894002430293e-03, -3.223964580411365e-01,
                                              -2.400758277161838e+00, -2.549732539343734e+00,
                                              4.374664141464968e+00,  2.938163982698783e+00};
  static constexpr std::array<double, 4> d = {7.784695709041462e-03, 3.224671290700398e-01,
                                              2.445134137142996e+00, 3.754408661907416e+00};
  constexpr double p_low = 0.02425;
  double x = 0.0;
  if (p < p_low || p > 1.0 - p_low) {
    const double q = std::sqrt(-2.0 * std::log(p < p_low ? p : 1.0 - p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
    if (p > 1.0 - p_low) x = -x;
  } else {
    const double q = p - 0.5;
    const double r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0);
  }
  const double e = 0.5 * std::erfc(-x / std::numbers::sqrt2) - p;
  const double u = e * std::sqrt(2.0 * std::numbers::pi) * std::exp(x * x / 2.0);
  return x - u / (1.0 + x * u / 2.0);
}

double student_t_quantile(double p, double dof) {
  const double z = normal_quantile(p);
  if (!(dof > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  if (std::isinf(dof)) return z;
  // Cornish-Fisher expansion of t in powers of 1/dof (Abramowitz & Stegun 26.7.5).
  const double z2 = z * z, z3 = z2 * z, z5 = z3 * z2, z7 = z5 * z2, z9 = z7 * z2;
  const double g1 = (z3 + z) / 4.0;
  const double g2 = (5.0 * z5 + 16.0 * z3 + 3.0 * z) / 96.0;
  const double g3 = (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / 384.0;
  const double g4 = (79.0 * z9 + 776.0 * z7 + 1482.0 * z5 - 1920.0 * z3 - 945.0 * z) / 92160.0;
  const double v = 1.0 / dof;
  return z + v * (g1 + v * (g2 + v * (g3 + v * g4)));
}

double median_period(std::span<const CycleSample> samples) {
  if (samples.size() < 2) return 0.0;
  std::vector<double> steps;
  steps.reserve(samples.size() - 1);
  for (std::size_t i = 1; i < samples.size(); ++i) {
    steps.push_back(samples[i].time_s - samples[i - 1].time_s);
  }
  const auto mid = steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2);
  std::nth_element(steps.begin(), mid, steps.end());
  return *mid;
}

namespace {

using detail::Physical;
using detail::to_physical;

std::string fmt(int precision, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", precision, v);
  return buf;
}

// One cycle slot of the period grid.
struct Slot {
  double speed = 0.0;
  double command = 0.0;
  double applied = 0.0;  // NaN: not known
  bool present = false;
  bool held = false;
  bool limited = false;
  bool faulted = false;
  bool late_speed = false;    // sampled off its instant (CycleSample::late)
  bool late_command = false;  // actuated off its instant: late, or the cycle before a missing one
};

enum class Cause : std::uint8_t { kUsable, kOutOfRange, kGap, kFaulted, kLimited, kHeld, kLate };

// Row k (the increment omega_{k+1} - omega_k) for the candidates dlo..dhi at once: what keeps it
// out, by the first cause in the order of Exclusions.
Cause classify(const std::vector<Slot>& s, std::ptrdiff_t k, int dlo, int dhi) {
  const auto n = static_cast<std::ptrdiff_t>(s.size());
  const std::ptrdiff_t first = k - dhi - 1, last_cmd = k - dlo;
  if (first < 0 || k + 1 >= n) return Cause::kOutOfRange;
  auto at = [&](std::ptrdiff_t i) -> const Slot& { return s[static_cast<std::size_t>(i)]; };
  for (std::ptrdiff_t i = first; i <= last_cmd; ++i) {
    if (!at(i).present) return Cause::kGap;
  }
  if (!at(k).present || !at(k + 1).present) return Cause::kGap;
  for (std::ptrdiff_t i = first; i <= k + 1; ++i) {
    if (at(i).present && at(i).faulted) return Cause::kFaulted;
  }
  for (std::ptrdiff_t i = first; i <= last_cmd; ++i) {
    if (at(i).limited) return Cause::kLimited;
  }
  if (at(k).held || at(k + 1).held) return Cause::kHeld;
  if (at(k).late_speed || at(k + 1).late_speed) return Cause::kLate;
  for (std::ptrdiff_t i = first; i <= last_cmd; ++i) {
    if (at(i).late_command) return Cause::kLate;
  }
  return Cause::kUsable;
}

// Counts a row left out by its cause.
void count(Exclusions& e, Cause c) {
  switch (c) {
    case Cause::kGap:
      ++e.gaps;
      break;
    case Cause::kFaulted:
      ++e.faulted;
      break;
    case Cause::kLimited:
      ++e.limited;
      break;
    case Cause::kHeld:
      ++e.held;
      break;
    case Cause::kLate:
      ++e.late;
      break;
    case Cause::kUsable:
    case Cause::kOutOfRange:
      break;
  }
}

// Too few rows (common to the candidates, or the winner's): the refusal by the largest cause.
Refusal too_few(const Exclusions& e, std::string& what) {
  const std::size_t gaps = e.gaps + e.held + e.late;
  if (e.faulted >= gaps && e.faulted >= e.limited) {
    what = "a latched fault";
    return Refusal::kFaulted;
  }
  if (e.limited >= gaps) {
    what = "limited commands";
    return Refusal::kSaturated;
  }
  what = "missing cycles or held feedback, or cycles off their time";
  return Refusal::kGaps;
}

std::string exclusions_text(const Exclusions& e) {
  return "gaps " + std::to_string(e.gaps) + ", held feedback " + std::to_string(e.held) +
         ", late " + std::to_string(e.late) + ", faulted " + std::to_string(e.faulted) +
         ", limited " + std::to_string(e.limited);
}

struct Fit {
  int d = 0;
  std::size_t n = 0;
  int p = 0;
  double rss = std::numeric_limits<double>::infinity();
  double cond = std::numeric_limits<double>::infinity();
  Eigen::Vector3d theta = Eigen::Vector3d::Zero();  // c0, c1, g (g = 0 without friction)
  // For the covariance: the rows (cycle k of each), the regressors with unit-norm columns, the
  // column norms, (Xs'Xs)^-1 and the residuals.
  std::vector<std::size_t> rows;
  Eigen::MatrixXd xs;
  Eigen::VectorXd scale;
  Eigen::MatrixXd inv_s;
  Eigen::VectorXd resid;
};

Fit fit(const std::vector<Slot>& s, const std::vector<std::size_t>& rows, int d, bool friction) {
  Fit f;
  f.d = d;
  f.n = rows.size();
  f.p = friction ? 3 : 2;
  f.rows = rows;
  const auto n = static_cast<Eigen::Index>(rows.size());
  Eigen::MatrixXd x(n, f.p);
  Eigen::VectorXd y(n);
  for (Eigen::Index r = 0; r < n; ++r) {
    const std::size_t k = rows[static_cast<std::size_t>(r)];
    const auto du = static_cast<std::size_t>(d);
    y(r) = s[k + 1].speed - s[k].speed;
    x(r, 0) = s[k - du].command;
    x(r, 1) = s[k - du - 1].command;
    if (friction) x(r, 2) = s[k].speed;
  }
  // Unit-norm columns: the condition number judges the excitation, not the units.
  f.scale = x.colwise().norm().transpose();
  if ((f.scale.array() == 0.0).any()) return f;  // a zero column: nothing to fit with
  f.xs = x * f.scale.cwiseInverse().asDiagonal();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(f.xs, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& sv = svd.singularValues();
  f.cond =
      sv(sv.size() - 1) > 0.0 ? sv(0) / sv(sv.size() - 1) : std::numeric_limits<double>::infinity();
  if (!std::isfinite(f.cond)) return f;
  const Eigen::VectorXd theta_s = svd.solve(y);
  f.resid = y - f.xs * theta_s;
  f.rss = f.resid.squaredNorm();
  const Eigen::MatrixXd vs = svd.matrixV() * sv.cwiseInverse().asDiagonal();
  f.inv_s = vs * vs.transpose();
  f.theta.head(f.p) = theta_s.cwiseQuotient(f.scale);
  return f;
}

// The coefficients' covariance (3x3, zero row and column for g without friction).
//   OLS:          s^2 (X'X)^-1, s^2 = RSS/(n - p)
//   Newey-West:   (X'X)^-1 S (X'X)^-1 n/(n - p), S = sum over lags |l| <= L of the Bartlett
//                 weight 1 - |l|/(L + 1) times sum_k x_k e_k x_{k-l}' e_{k-l}, over the row pairs
//                 l cycles apart in time (a gap leaves a pair out, it does not shift the lags)
Eigen::Matrix3d coefficient_covariance(const Fit& f, Covariance kind, int lag) {
  const auto p = static_cast<Eigen::Index>(f.p);
  const double n = static_cast<double>(f.n);
  Eigen::MatrixXd cs(p, p);
  if (kind == Covariance::kOls) {
    cs = f.rss / (n - f.p) * f.inv_s;
  } else {
    Eigen::MatrixXd g = f.xs.array().colwise() * f.resid.array();  // rows x_k e_k
    Eigen::MatrixXd s = g.transpose() * g;
    // Row r of the fit at cycle rows[r]; pairs (r, q) with rows[r] - rows[q] = l.
    for (std::size_t r = 0; r < f.rows.size(); ++r) {
      for (std::size_t q = r; q-- > 0;) {
        const std::size_t l = f.rows[r] - f.rows[q];
        if (l > static_cast<std::size_t>(lag)) break;
        const double w = 1.0 - static_cast<double>(l) / (lag + 1.0);
        const auto ri = static_cast<Eigen::Index>(r), qi = static_cast<Eigen::Index>(q);
        const Eigen::MatrixXd c = g.row(ri).transpose() * g.row(qi);
        s += w * (c + c.transpose());
      }
    }
    cs = n / (n - f.p) * f.inv_s * s * f.inv_s;
  }
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  const Eigen::VectorXd inv = f.scale.cwiseInverse();
  c.topLeftCorner(p, p) = inv.asDiagonal() * cs * inv.asDiagonal();
  return c;
}

Result refuse(Result r, Refusal why, std::string reason) {
  r.refusal = why;
  r.reason = std::move(reason);
  return r;
}

}  // namespace

Result identify(std::span<const CycleSample> samples, const IdentifyOptions& o) {
  Result res;
  if (o.k0_min < 0 || o.k0_max < o.k0_min) {
    return refuse(res, Refusal::kBadInput,
                  "the k0 candidates " + std::to_string(o.k0_min) + ".." +
                      std::to_string(o.k0_max) + ": expected 0 <= k0_min <= k0_max");
  }
  if (!(o.confidence > 0.0 && o.confidence < 1.0)) {
    return refuse(res, Refusal::kBadInput, "confidence: expected a number in (0, 1)");
  }
  const std::size_t min_rows = std::max<std::size_t>(o.min_rows, 4);
  const auto needed = min_rows + static_cast<std::size_t>(o.k0_max) + 2;
  if (samples.size() < needed) {
    return refuse(res, Refusal::kTooShort,
                  std::to_string(samples.size()) + " cycles; at least " + std::to_string(needed) +
                      " needed (" + std::to_string(min_rows) + " usable rows with k0 up to " +
                      std::to_string(o.k0_max) + ")");
  }
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const CycleSample& c = samples[i];
    if (!std::isfinite(c.time_s) || !std::isfinite(c.speed_radps) || !std::isfinite(c.command_nm)) {
      return refuse(res, Refusal::kBadInput,
                    "cycle " + std::to_string(i) + " (t = " + fmt(6, c.time_s) +
                        " s): a value is not finite");
    }
    if (i > 0 && !(c.time_s > samples[i - 1].time_s)) {
      return refuse(res, Refusal::kBadInput,
                    "cycle " + std::to_string(i) + " (t = " + fmt(6, c.time_s) +
                        " s): time not after the previous cycle's");
    }
  }
  double period = o.period_s.value_or(median_period(samples));
  if (!(period > 0.0) || !std::isfinite(period)) {
    return refuse(res, Refusal::kBadInput, "the period " + fmt(6, period) + " s: expected > 0");
  }

  // The period grid: every sample in its cycle slot; a slot without one is a gap.
  const double t0 = samples.front().time_s;
  const double span = (samples.back().time_s - t0) / period;
  if (span > 1e8) {
    return refuse(res, Refusal::kBadInput,
                  "the record spans " + fmt(3, span) + " periods: not one run");
  }
  std::vector<Slot> slots(static_cast<std::size_t>(std::llround(span)) + 1);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const CycleSample& c = samples[i];
    const double pos = (c.time_s - t0) / period;
    const double idx = std::round(pos);
    if (std::abs(pos - idx) > 0.25 || idx >= static_cast<double>(slots.size())) {
      return refuse(res, Refusal::kBadInput,
                    "cycle " + std::to_string(i) + " (t = " + fmt(6, c.time_s) +
                        " s): not on the period grid (T = " + fmt(6, period) + " s)");
    }
    Slot& s = slots[static_cast<std::size_t>(idx)];
    if (s.present) {
      return refuse(res, Refusal::kBadInput,
                    "cycle " + std::to_string(i) + " (t = " + fmt(6, c.time_s) +
                        " s): a second sample in one period");
    }
    s = {c.speed_radps, c.command_nm, c.applied_nm, true,  c.feedback_held,
         c.limited,     c.faulted,    c.late,       c.late};
  }
  // The cycle before a missing one: its command was actuated at a SYNC that came late (a drive
  // latches a synchronous RPDO at the next SYNC), or is not known to have been on time.
  for (std::size_t i = 0; i + 1 < slots.size(); ++i) {
    if (slots[i].present && !slots[i + 1].present) slots[i].late_command = true;
  }
  // The period over the whole record (the median step carries the time column's rounding).
  if (!o.period_s) period = (samples.back().time_s - t0) / static_cast<double>(slots.size() - 1);

  // The rows every candidate can use, and why the others cannot.
  std::vector<std::size_t> common;
  std::size_t candidates = 0;
  for (std::size_t k = 0; k < slots.size(); ++k) {
    const Cause cause = classify(slots, static_cast<std::ptrdiff_t>(k), o.k0_min, o.k0_max);
    if (cause == Cause::kOutOfRange) continue;
    ++candidates;
    if (cause == Cause::kUsable) common.push_back(k);
    count(res.excluded, cause);
  }
  const std::size_t min_common = min_common_rows(min_rows);
  if (common.size() < min_common) {
    std::string what;
    const Refusal why = too_few(res.excluded, what);
    return refuse(res, why,
                  std::to_string(common.size()) + " of " + std::to_string(candidates) +
                      " rows usable by every k0 candidate, at least " + std::to_string(min_common) +
                      " needed; most excluded for " + what + " (" + exclusions_text(res.excluded) +
                      ")");
  }

  // Excitation: the command must move over the regressors' cycles.
  double umin = std::numeric_limits<double>::infinity(), umax = -umin;
  for (std::size_t k : common) {
    for (int d = o.k0_min; d <= o.k0_max + 1; ++d) {
      const double u = slots[k - static_cast<std::size_t>(d)].command;
      umin = std::min(umin, u);
      umax = std::max(umax, u);
    }
  }
  if (!(umax > umin)) {
    return refuse(res, Refusal::kNoExcitation,
                  "the command is constant (" + fmt(6, umin) + " N m) over the " +
                      std::to_string(common.size()) + " usable rows");
  }
  bool moves = false;
  for (std::size_t k : common) moves = moves || slots[k + 1].speed != slots[k].speed;
  if (!moves) {
    return refuse(res, Refusal::kNoExcitation,
                  "the speed does not change over the " + std::to_string(common.size()) +
                      " usable rows (the command moves by " + fmt(3, umax - umin) +
                      " N m at most): nothing reached the shaft");
  }
  // Persistent excitation: the centred lag matrix of every candidate's taps,
  // [u_{k-k0_min} .. u_{k-k0_max-1}], unit-norm columns.
  const int lags = o.k0_max - o.k0_min + 2;
  double lag_cond = std::numeric_limits<double>::infinity();
  {
    Eigen::MatrixXd lm(static_cast<Eigen::Index>(common.size()), lags);
    for (std::size_t r = 0; r < common.size(); ++r) {
      for (int j = 0; j < lags; ++j) {
        lm(static_cast<Eigen::Index>(r), j) =
            slots[common[r] - static_cast<std::size_t>(o.k0_min + j)].command;
      }
    }
    lm.rowwise() -= lm.colwise().mean();
    const Eigen::VectorXd norms = lm.colwise().norm().transpose();
    if ((norms.array() > 0.0).all()) {
      lm = lm * norms.cwiseInverse().asDiagonal();
      const Eigen::JacobiSVD<Eigen::MatrixXd> svd(lm);
      const Eigen::VectorXd& sv = svd.singularValues();
      if (sv(sv.size() - 1) > 0.0) lag_cond = sv(0) / sv(sv.size() - 1);
    }
  }
  if (!(lag_cond <= o.max_condition)) {
    return refuse(res, Refusal::kNoExcitation,
                  "the command does not tell the delays apart (too narrow-band: the condition "
                  "number of its lags " +
                      std::to_string(o.k0_min) + ".." + std::to_string(o.k0_max + 1) + " is " +
                      fmt(3, lag_cond) + " > " + fmt(3, o.max_condition) + ")");
  }

  // The bank of candidates on the common rows.
  std::vector<Fit> bank;
  std::vector<Physical> bank_phys;
  std::vector<bool> bank_valid;
  double best_cond = std::numeric_limits<double>::infinity();
  for (int d = o.k0_min; d <= o.k0_max; ++d) {
    bank.push_back(fit(slots, common, d, o.estimate_friction));
    Physical ph;
    const bool valid = to_physical(bank.back().theta, period, ph);
    bank_phys.push_back(ph);
    bank_valid.push_back(valid);
    best_cond = std::min(best_cond, bank.back().cond);
  }
  if (!(best_cond <= o.max_condition)) {
    return refuse(res, Refusal::kNoExcitation,
                  "the regressors are ill-conditioned (condition number " + fmt(3, best_cond) +
                      " > " + fmt(3, o.max_condition) +
                      "): the command does not vary enough to tell its taps apart");
  }
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < bank.size(); ++i) {
    if (bank[i].cond <= o.max_condition) order.push_back(i);
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return bank[a].rss < bank[b].rss; });
  const std::size_t n_common = common.size();
  auto rms = [&](const Fit& f) { return std::sqrt(f.rss / static_cast<double>(f.n)); };
  std::size_t best = order.front();
  std::optional<std::size_t> next;
  if (order.size() > 1) next = order[1];
  // One delay in two forms: a delay of k0 + lambda0 cycles with lambda0 near 0 is (k0, ~0) and
  // (k0 - 1, ~1) alike, and the two fit the same (their lambdas differ by about 1, so at most
  // one lies in [-0.05, 0.95)). That one is the answer: lambda0 -> 0 rather than -> 1.
  bool same_delay = false;
  if (next && bank_valid[best] && bank_valid[*next]) {
    const double db = bank[best].d + bank_phys[best].lambda;
    const double dn = bank[*next].d + bank_phys[*next].lambda;
    same_delay = std::abs(db - dn) <= 0.05;
    const auto canonical = [](double l) { return l >= -0.05 && l < 0.95; };
    if (same_delay && !canonical(bank_phys[best].lambda) && canonical(bank_phys[*next].lambda)) {
      std::swap(best, *next);
    }
  }

  // The winner on every row it can use.
  const int k0 = bank[best].d;
  std::vector<std::size_t> rows;
  Exclusions own;
  std::size_t own_candidates = 0;
  for (std::size_t k = 0; k < slots.size(); ++k) {
    const Cause cause = classify(slots, static_cast<std::ptrdiff_t>(k), k0, k0);
    if (cause == Cause::kOutOfRange) continue;
    ++own_candidates;
    if (cause == Cause::kUsable) rows.push_back(k);
    count(own, cause);
  }
  if (rows.size() < min_rows) {
    std::string what;
    const Refusal why = too_few(own, what);
    return refuse(res, why,
                  std::to_string(rows.size()) + " of " + std::to_string(own_candidates) +
                      " rows usable for k0 = " + std::to_string(k0) + ", at least " +
                      std::to_string(min_rows) + " needed; most excluded for " + what + " (" +
                      exclusions_text(own) + ")");
  }
  const Fit f = fit(slots, rows, k0, o.estimate_friction);
  Estimate e;
  e.k0 = k0;
  e.period_s = period;
  e.cycles = f.n;
  e.common_rows = n_common;
  e.record_cycles = slots.size();
  e.condition_number = f.cond;
  e.lag_condition_number = lag_cond;
  e.c0 = f.theta(0);
  e.c1 = f.theta(1);
  e.g = f.theta(2);
  for (const Fit& b : bank) e.rms_by_k0.push_back(rms(b));
  const double best_rms = rms(bank[best]);
  if (next) {
    e.k0_next = bank[*next].d;
    const double next_rms = rms(bank[*next]);
    e.k0_margin = best_rms > 0.0 ? next_rms / best_rms : std::numeric_limits<double>::infinity();
    e.k0_log_likelihood_ratio = static_cast<double>(n_common) * std::log(e.k0_margin);
  } else {
    e.k0_margin = std::numeric_limits<double>::infinity();
    e.k0_log_likelihood_ratio = std::numeric_limits<double>::infinity();
  }
  const auto dof = static_cast<double>(f.n) - f.p;
  e.residual_rms = rms(f);
  e.t_quantile = student_t_quantile(0.5 + o.confidence / 2.0, dof);
  e.covariance = o.covariance;
  e.hac_lag = o.hac_lag.value_or(
      static_cast<int>(std::floor(4.0 * std::pow(static_cast<double>(f.n) / 100.0, 2.0 / 9.0))));
  const bool conditioned = f.cond <= o.max_condition;
  Eigen::Matrix3d cth = Eigen::Matrix3d::Zero();
  if (conditioned) cth = coefficient_covariance(f, o.covariance, e.hac_lag);
  e.coefficient_covariance.assign(cth.data(), cth.data() + 9);  // symmetric: either order
  Physical ph;
  Eigen::Matrix3d cov, jac;
  if (!conditioned || !to_physical(f.theta, period, ph) ||
      !detail::physical_covariance(f.theta, cth, f.p, period, cov, jac)) {
    return refuse(res, Refusal::kNotDetermined,
                  "the fit for k0 = " + std::to_string(k0) +
                      " is not a plant (c0 = " + fmt(6, e.c0) + ", c1 = " + fmt(6, e.c1) +
                      ", g = " + fmt(6, e.g) + "): the data do not follow eq. 5");
  }
  e.lambda = ph.lambda;
  e.inertia_kgm2 = ph.inertia;
  e.viscous_friction_nms = ph.friction;
  e.lambda_se = std::sqrt(std::max(cov(0, 0), 0.0));
  e.inertia_se = std::sqrt(std::max(cov(1, 1), 0.0));
  e.friction_se = std::sqrt(std::max(cov(2, 2), 0.0));
  const double t = e.t_quantile;
  e.lambda_ci = {e.lambda - t * e.lambda_se, e.lambda + t * e.lambda_se};
  e.inertia_ci = {e.inertia_kgm2 - t * e.inertia_se, e.inertia_kgm2 + t * e.inertia_se};
  e.friction_ci = {e.viscous_friction_nms - t * e.friction_se,
                   e.viscous_friction_nms + t * e.friction_se};
  e.residual_torque_rms_nm = e.residual_rms * e.inertia_kgm2 / period;
  // What the drives reported against what the model says they applied: at t_k, u_{k-k0-1}
  // (A_k). The increment of row k is c0 A_{k+1} + c1 A_k + g omega_k; regressing on u instead
  // leaves c0 (A_{k+1} - u_{k-k0}) + c1 (A_k - u_{k-k0-1}) in the error, and what of it the
  // regressors explain, (X'X)^-1 X' of it, is the shift it causes.
  {
    const auto du = static_cast<std::size_t>(k0);
    double sum = 0.0, sum2 = 0.0, mis2 = 0.0;
    bool known = !rows.empty();
    Eigen::VectorXd err(static_cast<Eigen::Index>(rows.size()));
    for (std::size_t r = 0; r < rows.size(); ++r) {
      const std::size_t k = rows[r];
      const double u0 = slots[k - du].command, u1 = slots[k - du - 1].command;
      sum += u0;
      sum2 += u0 * u0;
      const double a1 = slots[k + 1].applied - u0, a0 = slots[k].applied - u1;
      known = known && std::isfinite(a0) && std::isfinite(a1);
      mis2 += a0 * a0;
      err(static_cast<Eigen::Index>(r)) = e.c0 * a1 + e.c1 * a0;
    }
    const auto n = static_cast<double>(rows.size());
    const double mean = sum / n;
    e.command_sd_nm = std::sqrt(std::max(sum2 / n - mean * mean, 0.0));
    if (known) {
      e.applied_mismatch_rms_nm = std::sqrt(mis2 / n);
      const auto p = static_cast<Eigen::Index>(f.p);
      Eigen::Vector3d shift = Eigen::Vector3d::Zero();
      shift.head(p) = (f.inv_s * (f.xs.transpose() * err)).cwiseQuotient(f.scale);
      const Eigen::Vector3d b = jac * shift;
      e.applied_shift_known = true;
      e.applied_shift_lambda = b(0);
      e.applied_shift_inertia_kgm2 = b(1);
      e.applied_shift_friction_nms = b(2);
    }
  }
  res.estimate = e;

  // Determined?
  std::string weak;
  auto add = [&weak](const std::string& s) { weak += (weak.empty() ? "" : "; ") + s; };
  const double pct = 100.0 * o.confidence;
  if (next && !same_delay && !(e.k0_log_likelihood_ratio >= std::log(o.min_k0_likelihood_ratio))) {
    add("k0: k0 = " + std::to_string(e.k0_next) + " fits almost as well (residual ratio " +
        fmt(4, e.k0_margin) + ", likelihood ratio " + fmt(3, std::exp(e.k0_log_likelihood_ratio)) +
        " < " + fmt(6, o.min_k0_likelihood_ratio) + ")");
  }
  const double lhw = t * e.lambda_se;
  if (!(lhw <= o.max_lambda_half_width)) {
    add("lambda: " + fmt(6, pct) + " % half-width " + fmt(3, lhw) + " > " +
        fmt(6, o.max_lambda_half_width));
  }
  const double jhw = t * e.inertia_se / e.inertia_kgm2;
  if (!(jhw <= o.max_inertia_rel_half_width)) {
    add("inertia: " + fmt(6, pct) + " % half-width " + fmt(3, 100.0 * jhw) + " % > " +
        fmt(6, 100.0 * o.max_inertia_rel_half_width) + " %");
  }
  if (e.applied_mismatch_rms_nm &&
      !(*e.applied_mismatch_rms_nm <= o.max_applied_mismatch * e.command_sd_nm)) {
    add("the commands are not what the drives applied: their reported torque differs from the "
        "command " +
        std::to_string(k0 + 1) + " cycles before by " + fmt(3, *e.applied_mismatch_rms_nm) +
        " N m RMS, more than " + fmt(3, o.max_applied_mismatch) + " of the command's " +
        fmt(3, e.command_sd_nm) + " N m RMS (the drives' torque resolution, a limit)");
  }
  if (e.applied_shift_known) {
    const double k = o.max_applied_shift * t;
    const double sl = e.applied_shift_lambda, sj = e.applied_shift_inertia_kgm2,
                 sb = e.applied_shift_friction_nms;
    if (!(std::abs(sl) <= k * e.lambda_se) || !(std::abs(sj) <= k * e.inertia_se) ||
        !(std::abs(sb) <= k * e.friction_se)) {
      add("the difference between the commands and the drives' reported torque shifts the "
          "estimate by more than " +
          fmt(3, o.max_applied_shift) + " times its interval: lambda by " + fmt(3, sl) +
          " (half-width " + fmt(3, t * e.lambda_se) + "), inertia by " + fmt(3, sj) + " kg m^2 (" +
          fmt(3, t * e.inertia_se) + "), friction by " + fmt(3, sb) + " N m s (" +
          fmt(3, t * e.friction_se) +
          "): a command that repeats itself at the scale of the "
          "drives' torque resolution");
    }
  }
  if (!weak.empty()) {
    return refuse(res, Refusal::kNotDetermined,
                  "the data do not determine the plant (" + weak +
                      "): more excitation or a longer run is needed");
  }
  return res;
}

}  // namespace wtsim::ident
