#pragma once
// The recursive form of identify.hpp's estimate, for the control loop: a bank of recursive least
// squares filters, one per candidate k0, each on regression (1) of identify.hpp, with exponential
// forgetting. A row enters every filter or none: only when every candidate can use it (the batch
// estimate's common rows, by its exclusions), so that their residuals compare. Real-time safe after construction: fixed
// capacity (kMaxCandidates), no allocation, no exception.
//
//   theta_d = (c0, c1, g) of candidate d;  row k: y = omega_{k+1} - omega_k,
//   x = (u_{k-d}, u_{k-d-1}, omega_k)  (omega_k only with the friction column)
//
// With forgetting 1 the estimate of each candidate is the batch least-squares one on the rows it
// has seen (up to the initial P's prior, negligible: P0 = 1e6 times the regressors' scale). The
// k0 chosen is the candidate with the least exponentially weighted a-priori (predictive) residual;
// k0_margin is the next best's RMS over the winner's. The physical parameters and their
// covariance follow by (2) and the delta method, as in the batch estimate; the coefficients'
// covariance is s^2 P (n_v / n_w), with n_w = sum rho^j and n_v = sum rho^2j the effective
// counts (exact for stationary regressors: OLS's s^2 (X'X)^-1 at rho = 1).

#include <array>
#include <cstddef>
#include <cstdint>

#include "wtsim/ident/identify.hpp"

namespace wtsim::ident {

inline constexpr int kMaxCandidates = 8;  // k0_max - k0_min + 1 at most

struct RecursiveOptions {
  int k0_min = 1;
  int k0_max = 8;  // k0_max - k0_min < kMaxCandidates
  double period_s = 0.04;
  double forgetting = 1.0;  // rho in (0, 1]; memory about 1/(1 - rho) rows
  bool estimate_friction = false;
  double confidence = 0.95;    // of the half-widths
  std::size_t min_rows = 200;  // rows seen before an estimate is valid
};
// Throws std::invalid_argument naming the option.
void validate(const RecursiveOptions& o);

struct RecursiveEstimate {
  bool valid = false;  // enough rows, and the winner's coefficients are a plant
  int k0 = 0;
  double lambda = 0.0;
  double inertia_kgm2 = 0.0;
  double viscous_friction_nms = 0.0;
  // Half-widths of the two-sided intervals at options.confidence.
  double lambda_half_width = 0.0;
  double inertia_half_width = 0.0;
  double friction_half_width = 0.0;
  double k0_margin = 0.0;                // next best's weighted a-priori RMS / the winner's
  double k0_log_likelihood_ratio = 0.0;  // n_w ln(k0_margin)
  double effective_rows = 0.0;           // n_w
  std::uint64_t rows = 0;                // rows used since the start (or reset)
  double residual_rms = 0.0;             // the winner's weighted a-posteriori residual, rad/s
};

class RecursiveIdentifier {
 public:
  explicit RecursiveIdentifier(const RecursiveOptions& o);  // validates

  // Real-time safe. One cycle, in time order (the same sample the batch estimate reads). A
  // sample that is not the next cycle on the period grid breaks the history: no row spans it.
  void add(const CycleSample& s) noexcept;
  // Real-time safe.
  RecursiveEstimate estimate() const noexcept;
  // Real-time safe: forgets everything.
  void reset() noexcept;

  const RecursiveOptions& options() const noexcept { return o_; }

 private:
  struct Filter {
    std::array<double, 3> theta{};
    std::array<double, 9> p{};  // row-major 3x3
    double rss_prior = 0.0;     // weighted sum of squared a-priori residuals
    double rss_post = 0.0;      // weighted sum of squared a-posteriori residuals
  };
  static constexpr std::size_t kHistory = kMaxCandidates + 16;  // cycles kept, >= k0_max + 3
  struct Past {
    double speed = 0.0, command = 0.0;
    bool held = false, limited = false, faulted = false;
  };
  void start_filters() noexcept;

  RecursiveOptions o_;
  std::array<Filter, kMaxCandidates> filters_{};
  std::array<Past, kHistory> past_{};  // ring, the last `filled_` cycles
  std::size_t head_ = 0;               // index of the newest
  std::size_t filled_ = 0;
  double last_time_ = 0.0;
  double n_w_ = 0.0, n_v_ = 0.0;
  std::uint64_t rows_ = 0;
};

}  // namespace wtsim::ident
