#include "wtsim/ident/recursive.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "plant_map.hpp"

namespace wtsim::ident {

namespace {

// The numbers of recursive.hpp. The initial P in the regressors' scaled coordinates: 1e6 I, a
// prior worth a millionth of a row of the first row's size.
constexpr double kInitialP = 1e6;
// Wind-up: the bound on the mean variance inflation, and the floor of the regressors' mean
// squares in it (of the first row's, squared).
constexpr double kInflationBound = 100.0;
constexpr double kMeanSquareFloor = 1e-2;
// The first common rows after a start (or reset), whose a-priori residuals the k0 choice leaves
// out.
constexpr std::uint64_t kSettleRows = 20;
// A sample is the next cycle when its time is last_time + period within this fraction of it.
constexpr double kGridTolerance = 0.25;

std::string fmt(double v) {
  return std::to_string(v);
}

const RecursiveOptions& validated(const RecursiveOptions& o) {
  validate(o);
  return o;
}

}  // namespace

void validate(const RecursiveOptions& o) {
  const auto bad = [](const std::string& what) {
    throw std::invalid_argument("recursive identification: " + what);
  };
  if (o.k0_min < 0) bad("k0_min = " + std::to_string(o.k0_min) + ": expected >= 0");
  if (o.k0_max < o.k0_min) {
    bad("k0_max = " + std::to_string(o.k0_max) + ": expected >= k0_min (" +
        std::to_string(o.k0_min) + ")");
  }
  if (o.k0_max - o.k0_min >= kMaxCandidates) {
    bad("k0_max - k0_min = " + std::to_string(o.k0_max - o.k0_min) + ": expected below " +
        std::to_string(kMaxCandidates) + " (kMaxCandidates)");
  }
  if (o.k0_max > kMaxK0) {
    bad("k0_max = " + std::to_string(o.k0_max) + ": expected <= " + std::to_string(kMaxK0));
  }
  if (!(o.period_s > 0.0) || !std::isfinite(o.period_s)) {
    bad("period_s = " + fmt(o.period_s) + ": expected a finite number > 0");
  }
  if (!(o.forgetting > 0.0 && o.forgetting <= 1.0)) {
    bad("forgetting = " + fmt(o.forgetting) + ": expected a number in (0, 1]");
  }
  if (!(o.confidence > 0.0 && o.confidence < 1.0)) {
    bad("confidence = " + fmt(o.confidence) + ": expected a number in (0, 1)");
  }
  if (o.min_rows < 4) bad("min_rows = " + std::to_string(o.min_rows) + ": expected >= 4");
}

RecursiveIdentifier::RecursiveIdentifier(const RecursiveOptions& o)
    : o_(validated(o)), p_(o.estimate_friction ? 3 : 2) {
  // Student-t with a fixed number of degrees of freedom: the fewest rows an estimate is given on
  // (min_rows), or with forgetting the effective count of the exponential weights at steady
  // state, (sum w)^2 / sum w^2 = (1 + rho) / (1 - rho), if fewer; less p.
  double n = static_cast<double>(o_.min_rows);
  if (o_.forgetting < 1.0) n = std::min(n, (1.0 + o_.forgetting) / (1.0 - o_.forgetting));
  t_quantile_ = student_t_quantile(0.5 + o_.confidence / 2.0, std::max(n - p_, 1.0));
  reset();
}

void RecursiveIdentifier::start_filters() noexcept {
  for (Filter& f : filters_) {
    f = Filter{};
    for (std::size_t i = 0; i < static_cast<std::size_t>(p_); ++i) f.p[4 * i] = kInitialP;
  }
}

void RecursiveIdentifier::reset() noexcept {
  start_filters();
  scale_ = {1.0, 1.0, 1.0};
  scaled_ = false;
  past_ = {};
  head_ = 0;
  filled_ = 0;
  last_time_ = 0.0;
  n_c_ = 0.0;
  common_ = 0;
  seen_ = 0;
}

void RecursiveIdentifier::push(const Past& p) noexcept {
  head_ = (head_ + 1) % kHistory;
  past_[head_] = p;
  filled_ = std::min(filled_ + 1, kHistory);
  ++seen_;
  row();
}

void RecursiveIdentifier::add(const CycleSample& s) noexcept {
  if (!std::isfinite(s.time_s) || !std::isfinite(s.speed_radps) || !std::isfinite(s.command_nm)) {
    // A break: the next sample starts a new history (this cycle's row is left out, a gap).
    filled_ = 0;
    ++seen_;
    row();
    return;
  }
  if (filled_ > 0) {
    const double dt = s.time_s - last_time_, period = o_.period_s;
    const double n = std::round(dt / period);
    if (!(n >= 1.0 && std::abs(dt - n * period) <= kGridTolerance * period)) {
      filled_ = 0;  // off the grid, or back in time: a break
    } else if (n >= 2.0) {
      // n - 1 cycles missed (the timer skipped their slots): absent, and the command before them
      // actuated at a SYNC that came late. More than the history holds: a break, their rows gaps.
      const bool kept = n - 1.0 <= static_cast<double>(kHistory);
      if (kept) past_[head_].late_command = true;
      const auto missed = static_cast<std::uint64_t>(std::min(n - 1.0, 1e6));
      for (std::uint64_t i = 0; i < missed; ++i) {
        if (kept) {
          push(Past{});
        } else {
          filled_ = 0;
          ++seen_;
          row();
        }
      }
      if (!kept) filled_ = 0;
    }
  }
  last_time_ = s.time_s;
  push({s.speed_radps, s.command_nm, true, s.feedback_held, s.limited, s.faulted, s.late, s.late});
}

RecursiveIdentifier::Cause RecursiveIdentifier::cause(std::size_t d) const noexcept {
  // Row k for candidate d: cycle k + 1 is the newest (back 0), k is back 1, the taps u_{k-d} and
  // u_{k-d-1} back d + 1 and d + 2. identify.hpp's exclusions, in its order.
  const Past &k1 = back(0), &k = back(1), &t0 = back(d + 1), &t1 = back(d + 2);
  if (!k1.present || !k.present || !t0.present || !t1.present) return Cause::kGap;
  for (std::size_t i = 0; i <= d + 2; ++i) {
    if (back(i).present && back(i).faulted) return Cause::kFaulted;
  }
  if (t0.limited || t1.limited) return Cause::kLimited;
  if (k1.held || k.held) return Cause::kHeld;
  if (k1.late_speed || k.late_speed || t0.late_command || t1.late_command) return Cause::kLate;
  return Cause::kUsable;
}

void RecursiveIdentifier::row() noexcept {
  const auto dmin = static_cast<std::size_t>(o_.k0_min);
  const auto dmax = static_cast<std::size_t>(o_.k0_max);
  const std::size_t candidates = dmax - dmin + 1;
  if (seen_ <= dmax + 2) return;  // the record does not span a row yet
  // Which candidates can use the row; the others count it left out, by its first cause.
  std::array<bool, kMaxCandidates> use{};
  bool common = true, any = false;
  for (std::size_t c = 0; c < candidates; ++c) {
    const Cause why = filled_ < dmax + 3 ? Cause::kGap : cause(dmin + c);
    use[c] = why == Cause::kUsable;
    common = common && use[c];
    any = any || use[c];
    Exclusions& x = filters_[c].excluded;
    switch (why) {
      case Cause::kUsable:
        break;
      case Cause::kGap:
        ++x.gaps;
        break;
      case Cause::kFaulted:
        ++x.faulted;
        break;
      case Cause::kLimited:
        ++x.limited;
        break;
      case Cause::kHeld:
        ++x.held;
        break;
      case Cause::kLate:
        ++x.late;
        break;
    }
  }
  if (!any) return;

  if (!scaled_) {
    // The scales of the regressors: the RMS of the first row's taps (those in the record),
    // |omega_k| (1 if zero).
    double sum2 = 0.0;
    std::size_t n = 0;
    for (std::size_t i = dmin + 1; i <= dmax + 2; ++i) {
      if (!back(i).present) continue;
      sum2 += back(i).command * back(i).command;
      ++n;
    }
    const double su = n > 0 ? std::sqrt(sum2 / static_cast<double>(n)) : 0.0;
    const double sw = std::abs(back(1).speed);
    scale_ = {su > 0.0 ? su : 1.0, su > 0.0 ? su : 1.0, sw > 0.0 ? sw : 1.0};
    scaled_ = true;
  }

  const auto p = static_cast<std::size_t>(p_);
  // The forgetting of this row, common to the filters that use it (the common rows' residuals
  // compare): rho, raised towards 1 as far as needed to keep every filter's mean variance
  // inflation, sum_i P_ii m_i / (p (1 - rho)), within kInflationBound (recursive.hpp).
  double rho = 1.0;
  if (o_.forgetting < 1.0) {
    double inflation = 0.0;
    for (std::size_t c = 0; c < candidates; ++c) {
      const Filter& f = filters_[c];
      const double mu = std::max(f.n_w > 0.0 ? f.ms[0] / f.n_w : 0.0, kMeanSquareFloor);
      const double mw = std::max(f.n_w > 0.0 ? f.ms[1] / f.n_w : 0.0, kMeanSquareFloor);
      const std::array<double, 9>& q = f.p;
      inflation = std::max(inflation, (q[0] + q[4]) * mu + (p == 3 ? q[8] * mw : 0.0));
    }
    inflation /= static_cast<double>(p) * (1.0 - o_.forgetting);
    rho = std::clamp(inflation / kInflationBound, o_.forgetting, 1.0);
  }
  const bool count_prior = common && common_ >= kSettleRows;

  const double y = back(0).speed - back(1).speed;
  for (std::size_t c = 0; c < candidates; ++c) {
    if (!use[c]) continue;  // left out: forgets nothing
    Filter& f = filters_[c];
    const std::size_t d = dmin + c;
    const std::array<double, 3> x = {back(d + 1).command / scale_[0],
                                     back(d + 2).command / scale_[1],
                                     p == 3 ? back(1).speed / scale_[2] : 0.0};
    std::array<double, 3> px{};  // P x
    double xpx = 0.0, pred = 0.0;
    for (std::size_t i = 0; i < p; ++i) {
      for (std::size_t j = 0; j < p; ++j) px[i] += f.p[3 * i + j] * x[j];
      xpx += x[i] * px[i];
      pred += x[i] * f.theta[i];
    }
    const double den = rho + xpx;
    const double e_prior = y - pred;
    for (std::size_t i = 0; i < p; ++i) f.theta[i] += px[i] / den * e_prior;
    const double e_post = e_prior * rho / den;
    // The weighted least-squares cost of the current theta, exactly (its prior term included).
    f.rss_post = rho * f.rss_post + e_prior * e_post;
    if (common) f.rss_prior = rho * f.rss_prior + (count_prior ? e_prior * e_prior : 0.0);
    for (std::size_t i = 0; i < p; ++i) {
      for (std::size_t j = i; j < p; ++j) {
        const double v = (f.p[3 * i + j] - px[i] * px[j] / den) / rho;
        f.p[3 * i + j] = v;
        f.p[3 * j + i] = v;
      }
    }
    f.ms[0] = rho * f.ms[0] + x[0] * x[0];
    f.ms[1] = rho * f.ms[1] + x[2] * x[2];
    f.prior_weight *= rho;
    f.n_w = rho * f.n_w + 1.0;
    f.n_v = rho * rho * f.n_v + 1.0;
    ++f.rows;
  }
  if (common) {
    n_c_ = rho * n_c_ + 1.0;
    ++common_;
  }
}

RecursiveEstimate RecursiveIdentifier::estimate() const noexcept {
  RecursiveEstimate e;
  e.rows_needed = std::max<std::uint64_t>(o_.min_rows, kSettleRows + 1);
  e.common_rows = common_;
  const std::size_t candidates =
      static_cast<std::size_t>(o_.k0_max) - static_cast<std::size_t>(o_.k0_min) + 1;
  e.excluded = filters_[0].excluded;  // until a row is seen: every candidate's alike
  if (common_ == 0) return e;
  const auto p = static_cast<std::size_t>(p_);
  const double period = o_.period_s;
  auto theta_of = [&](std::size_t c) {
    Eigen::Vector3d th = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < p; ++i) {
      th(static_cast<Eigen::Index>(i)) = filters_[c].theta[i] / scale_[i];
    }
    return th;
  };

  // The least weighted a-priori residual, and the next.
  std::size_t best = 0;
  for (std::size_t c = 1; c < candidates; ++c) {
    if (filters_[c].rss_prior < filters_[best].rss_prior) best = c;
  }
  std::size_t next = candidates;
  for (std::size_t c = 0; c < candidates; ++c) {
    if (c != best && (next == candidates || filters_[c].rss_prior < filters_[next].rss_prior)) {
      next = c;
    }
  }
  // One delay in two forms, as in the batch estimate: (k0, ~0) and (k0 - 1, ~1) fit alike; the
  // answer is the form with lambda in [-0.05, 0.95).
  detail::Physical ph;
  const bool plant = detail::to_physical(theta_of(best), period, ph);
  if (next < candidates) {
    detail::Physical pn;
    if (plant && detail::to_physical(theta_of(next), period, pn)) {
      const double db = static_cast<double>(best) + ph.lambda;
      const double dn = static_cast<double>(next) + pn.lambda;
      const auto canonical = [](double l) { return l >= -0.05 && l < 0.95; };
      if (std::abs(db - dn) <= 0.05 && !canonical(ph.lambda) && canonical(pn.lambda)) {
        std::swap(best, next);
        ph = pn;
      }
    }
    const double rb = filters_[best].rss_prior, rn = filters_[next].rss_prior;
    e.k0_margin =
        rb > 0.0 ? std::sqrt(rn / rb) : (rn > 0.0 ? std::numeric_limits<double>::infinity() : 1.0);
  } else {
    e.k0_margin = std::numeric_limits<double>::infinity();
  }
  e.k0_log_likelihood_ratio = n_c_ * std::log(e.k0_margin);
  e.k0 = o_.k0_min + static_cast<int>(best);
  // The winner on its own rows.
  const Filter& f = filters_[best];
  e.rows = f.rows;
  e.excluded = f.excluded;
  e.effective_rows = f.n_w;
  e.enough_rows =
      f.rows >= e.rows_needed && common_ >= min_common_rows(o_.min_rows) && common_ > kSettleRows;
  // The weighted residual sum of squares of the data: rss_post less the prior's term,
  // prod(rho) theta' P0^-1 theta (theta0 = 0).
  double prior = 0.0;
  for (std::size_t i = 0; i < p; ++i) prior += f.theta[i] * f.theta[i];
  const double rss = std::max(f.rss_post - f.prior_weight * prior / kInitialP, 0.0);
  e.residual_rms = std::sqrt(rss / f.n_w);
  if (!plant) return e;
  e.lambda = ph.lambda;
  e.inertia_kgm2 = ph.inertia;
  e.viscous_friction_nms = ph.friction;

  // The coefficients' covariance, s^2 P n_v / n_w, and through (2) the physical one.
  const double dof = f.n_w - static_cast<double>(p_);
  if (!(dof > 0.0)) return e;
  const double s2 = rss / dof;
  Eigen::Matrix3d cth = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < p; ++i) {
    for (std::size_t j = 0; j < p; ++j) {
      cth(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
          s2 * (f.n_v / f.n_w) * f.p[3 * i + j] / (scale_[i] * scale_[j]);
    }
  }
  Eigen::Matrix3d cov, jac;
  if (!detail::physical_covariance(theta_of(best), cth, p_, period, cov, jac)) return e;
  e.lambda_half_width = t_quantile_ * std::sqrt(std::max(cov(0, 0), 0.0));
  e.inertia_half_width = t_quantile_ * std::sqrt(std::max(cov(1, 1), 0.0));
  e.friction_half_width = t_quantile_ * std::sqrt(std::max(cov(2, 2), 0.0));
  e.plant = true;
  e.valid = e.enough_rows;
  return e;
}

}  // namespace wtsim::ident
