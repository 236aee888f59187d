#pragma once
// The recursive form of identify.hpp's estimate, for the control loop: a bank of recursive least
// squares filters, one per candidate k0, each on regression (1) of identify.hpp, with exponential
// forgetting. Each filter is fitted on the rows its candidate can use, and the k0 choice is made on
// the rows every candidate can use (the batch estimate's common rows, by its exclusions), so that
// their residuals compare. Real-time safe after construction: fixed capacity (kMaxCandidates), no
// allocation, no exception.
//
//   theta_d = (c0, c1, g) of candidate d;  row k: y = omega_{k+1} - omega_k,
//   x = (u_{k-d}, u_{k-d-1}, omega_k)  (omega_k only with the friction column)
//
// Rows. Row k (the increment omega_{k+1} - omega_k) is one row of each candidate d that can use
// it, by the batch estimate's exclusions for d alone (identify.hpp): the cycles k, k + 1 and the
// taps k - d - 1, k - d on the period grid, fresh and on-time feedback at k and k + 1, the taps
// not limited and actuated on time, no latched fault in k - d - 1 .. k + 1; and only once the
// record spans k0_max + 3 cycles (from the start, or from a break). A row every candidate can use
// is a common row: the k0 choice is made on those alone (their residuals compare), and each
// filter is fitted on all of its own rows (the batch estimate's refit of the winner on every row
// it can use). So a cycle that is missing, held, late or limited costs each candidate only the
// rows it touches for that candidate (two for a held speed or a limited command, four for a late
// or missing cycle), not the k0_max - k0_min + 3 rows of every one.
//
// Time. A sample is the next cycle when its time is the last one's plus period_s within a quarter
// of it. Whole periods later (n - 1 cycles missed: the controller's timer skipped its slots after
// an overrun), the missed cycles are absent slots: no row uses their speed or their command, and
// the command of the cycle before them is taken as actuated off its time (a drive latches a
// synchronous RPDO at the next SYNC, which came late). Any other time (a time that goes back or
// is off the grid, more than kMaxK0 + 3 cycles missed, a value that is not finite) breaks the
// history: the cycles kept are dropped (the filters are not), so no row spans the break. A
// sample marked late (CycleSample::late: the drives sampled it, and so will actuate its command,
// off its instant) has neither its speed nor its command used. Rows left out are counted by
// their first cause, per candidate (RecursiveEstimate::excluded: the winner's).
//
// The update. Standard RLS with the a-priori error e = y - x' theta_{k-1}:
//   K = P x / (rho_k + x' P x),  theta += K e,  P = (P - K x' P) / rho_k,
// in coordinates where each regressor is divided by its scale (the RMS of the first row's taps,
// |omega_k| of the first row; 1 when 0): the commands are ~1-100 N m, omega ~100 rad/s, the
// coefficients ~0.05 to 0.001: P's entries would otherwise differ by the regressors' size ratio
// squared (1e4 and more), and P0 and the wind-up bound below would depend on units. P0 = 1e6 I in
// those coordinates: a prior (theta0 = 0) worth a millionth of one row of the first row's size,
// i.e. P0 = 1e6 / scale_i^2 in the regressors' units. Its effect on theta is negligible
// (tests/unit/recursive_identify_test.cpp holds the estimate to the batch OLS one within 1e-6
// relative), and its term in the cost is subtracted from the residual sum of squares exactly
// (prod rho_k theta' P0^-1 theta).
//
// Wind-up. With rho < 1 and a direction that no row informs (a constant command says nothing of
// the split between the taps, a zero command nothing at all), P grows by 1/rho a row in that
// direction without bound: the intervals blow up, the next informative row moves theta by its
// noise alone, and P loses its precision (measured without a bound: the half-width of lambda at
// 2.6e5 and the wrong k0 after 800 s of zero command at rho = 0.99). The forgetting of each row,
// rho_k, is therefore rho raised towards 1 as far as needed to keep every filter's mean variance
// inflation
//   sum_i P_ii max(m_i, 0.01) / (p (1 - rho)) <= 100,
// m_i the weighted mean square of regressor i (scaled coordinates; the floor catches a regressor
// that vanishes, whose P_ii m_i would stay put): about the mean of the coefficients' variance
// inflation factors over the memory's rows: 1 for a white zero-mean command, about 10 (up to 60)
// on the Table 1 bench under turbulent wind. So forgetting stops where the rows stop informing, and
// at least 1/100 of a memory's information is kept in every direction. One rho_k for all the
// filters (the bound on the worst of them), applied by each to the rows it uses: the common
// rows' residuals keep the same weights in every filter, and each estimate stays a weighted least
// squares one, of weights prod rho_k over its rows, so the covariance below holds. A bound on P's
// trace alone would depend on the regressors' units and excitation; directional forgetting would
// lose the one weight sequence the k0 choice and n_w need. Rows that are left out forget nothing.
//
// The estimate. The k0 chosen is the candidate with the least weighted sum of squared a-priori
// (predictive) residuals, sum of prod rho e^2, over the common rows after the first 20 (whose
// predictions come from too few rows: they would dominate it at rho = 1); k0_margin is the next
// best's RMS over the winner's, and its log-likelihood ratio n_c ln(k0_margin), n_c the weighted
// count of the common rows; as in the batch estimate, of (k0, ~0) and (k0 - 1, ~1), one delay
// in two forms (their k0 + lambda within 0.05 cycle), the answer is the form with lambda in
// [-0.05, 0.95) (k0_margin may then be just below 1). The physical parameters and their
// covariance follow by (2) and the delta method, the same code as the batch estimate's
// (src/ident/plant_map.hpp); the coefficients' covariance is s^2 P (n_v / n_w), s^2 = the
// winner's weighted residual sum of squares of its current theta over n_w - p, n_w = sum of the
// weights and n_v = sum of their squares (n_w = sum rho^j, n_v = sum rho^2j while rho_k = rho;
// exact for stationary regressors: OLS's s^2 (X'X)^-1 at rho = 1), all of them over the winner's
// own rows. The weighted residual sum of squares is the exact RLS recursion
// V = rho_k V + e_prior e_post, e_post = y - x' theta_k.
// Half-widths: t s.e., t Student's quantile at min(min_rows, (1 + rho)/(1 - rho)) - p degrees of
// freedom, computed once at construction: the fewest rows an estimate is given on (exact at the
// first valid estimate with rho = 1, slightly conservative after: t(197) = 1.972 against the
// normal's 1.960), or with forgetting the effective count (sum w)^2 / sum w^2 of the exponential
// weights at steady state, if fewer (399 at rho = 0.995). Not valid before max(min_rows, 21)
// rows of the winner's and min_common_rows(min_rows) common rows (identify.hpp), nor when the
// winner's coefficients are not a plant or their covariance cannot be mapped. The covariance is
// OLS's (white equation error): identify.hpp's note on its width under the bench's coloured errors
// applies.

#include <array>
#include <cstddef>
#include <cstdint>

#include "wtsim/ident/identify.hpp"

namespace wtsim::ident {

inline constexpr int kMaxCandidates = 8;  // k0_max - k0_min + 1 at most
inline constexpr int kMaxK0 = 21;         // k0_max at most (the cycles kept)

struct RecursiveOptions {
  int k0_min = 1;
  int k0_max = 8;  // k0_max - k0_min < kMaxCandidates, k0_max <= kMaxK0
  double period_s = 0.04;
  double forgetting = 1.0;  // rho in (0, 1]; memory about 1/(1 - rho) rows
  bool estimate_friction = false;
  double confidence = 0.95;    // of the half-widths
  std::size_t min_rows = 200;  // rows seen before an estimate is valid
};
// Throws std::invalid_argument naming the option.
void validate(const RecursiveOptions& o);

struct RecursiveEstimate {
  // Enough rows (enough_rows), and the winner's coefficients a plant (plant). The fields are
  // filled as far as they are known when not (k0, margin and residual once a row is seen).
  bool valid = false;
  bool enough_rows = false;  // rows >= rows_needed, common_rows >= min_common_rows(min_rows)
  bool plant = false;        // the winner's coefficients a plant, their covariance mapped by (2)
  int k0 = 0;
  double lambda = 0.0;
  double inertia_kgm2 = 0.0;
  double viscous_friction_nms = 0.0;
  // Half-widths of the two-sided intervals at options.confidence.
  double lambda_half_width = 0.0;
  double inertia_half_width = 0.0;
  double friction_half_width = 0.0;
  double k0_margin = 0.0;                // next best's weighted a-priori RMS / the winner's
  double k0_log_likelihood_ratio = 0.0;  // n_c ln(k0_margin), n_c: the common rows' weights
  double effective_rows = 0.0;    // the winner's n_w (above 1/(1 - rho) where forgetting stopped)
  std::uint64_t rows = 0;         // the winner's rows since the start (or reset)
  std::uint64_t common_rows = 0;  // rows every candidate used (the k0 choice's)
  std::uint64_t rows_needed = 0;  // of the winner's, for a valid estimate: max(min_rows, 21)
  Exclusions excluded;            // the winner's rows left out since the start, by first cause
  double residual_rms = 0.0;      // the winner's weighted residual RMS, sqrt(V / n_w), rad/s
};

class RecursiveIdentifier {
 public:
  explicit RecursiveIdentifier(const RecursiveOptions& o);  // validates

  // Real-time safe. One cycle, in time order (the same sample the batch estimate reads; its
  // applied_nm is not used). Cycles missed on the period grid are absent; any other time breaks
  // the history (above).
  void add(const CycleSample& s) noexcept;
  // Real-time safe.
  RecursiveEstimate estimate() const noexcept;
  // Real-time safe: forgets everything.
  void reset() noexcept;

  const RecursiveOptions& options() const noexcept { return o_; }

 private:
  struct Filter {
    // In the scaled coordinates of the regressors (x_i / scale_i): theta_i scale_i and
    // P_ij / (scale_i scale_j).
    std::array<double, 3> theta{};
    std::array<double, 9> p{};  // row-major 3x3
    double rss_prior = 0.0;     // weighted sum of squared a-priori residuals, common rows
    double rss_post = 0.0;      // V: the weighted least-squares cost of theta, prior included
    // Over this filter's own rows: their weights' sum and sum of squares, the prior's weight (the
    // product of the rows' forgetting), the weighted sums of the squared scaled first tap and
    // speed (the wind-up bound's), the rows and those left out.
    double n_w = 0.0, n_v = 0.0, prior_weight = 1.0;
    std::array<double, 2> ms{};
    std::uint64_t rows = 0;
    Exclusions excluded;
  };
  static constexpr std::size_t kHistory = kMaxK0 + 3;  // cycles kept, >= k0_max + 3
  struct Past {
    double speed = 0.0, command = 0.0;
    bool present = false;  // a cycle of the record, not one missed
    bool held = false, limited = false, faulted = false;
    bool late_speed = false;    // sampled off its instant
    bool late_command = false;  // actuated off its instant (or not known to be on it)
  };
  enum class Cause : std::uint8_t { kUsable, kGap, kFaulted, kLimited, kHeld, kLate };
  void start_filters() noexcept;
  void push(const Past& p) noexcept;
  void row() noexcept;  // the row the newest cycle ends
  Cause cause(std::size_t d) const noexcept;
  const Past& back(std::size_t i) const noexcept {  // i cycles before the newest
    return past_[(head_ + kHistory - i) % kHistory];
  }

  RecursiveOptions o_;
  int p_ = 2;                // parameters: 3 with the friction column
  double t_quantile_ = 0.0;  // of the half-widths, fixed at construction
  std::array<Filter, kMaxCandidates> filters_{};
  std::array<double, 3> scale_{1.0, 1.0, 1.0};  // of the regressors, from the first row
  bool scaled_ = false;
  std::array<Past, kHistory> past_{};  // ring, the last `filled_` cycles
  std::size_t head_ = 0;               // index of the newest
  std::size_t filled_ = 0;
  double last_time_ = 0.0;
  double n_c_ = 0.0;          // the common rows' weights
  std::uint64_t common_ = 0;  // common rows
  std::uint64_t seen_ = 0;    // cycles since the start (or reset), missed ones included
};

}  // namespace wtsim::ident
