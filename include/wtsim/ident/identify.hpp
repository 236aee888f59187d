#pragma once
// Identification of the bench plant (k0, lambda0, J_s, b) from a run's telemetry, by least
// squares over a bank of candidate delays. Pure: samples in, an estimate (or a refusal) out; no
// clock, file or thread. Not real-time code (allocates).
//
// The model. The cycle timing of ../shared/design/theory.md: cycle k samples omega_k at t_k and
// sends u_k; u_k acts from t_k + (k0 + lambda0) T on. Over [t_k, t_{k+1}) the shaft therefore
// sees u_{k-k0-1} for lambda0 T, then u_{k-k0} (eq. 5; the u(k-k0-1), u(k-k0-2) are the
// same taps for the backward increment omega_k - omega_{k-1}). With viscous friction,
// J_s omega' = tau - b omega integrated exactly over the two pieces (phi_x = exp(-b x T / J_s)):
//
//   omega_{k+1} - omega_k = c0 u_{k-k0} + c1 u_{k-k0-1} + g omega_k                        (1)
//   c0 = (1 - phi_{1-lambda0}) / b,  c1 = phi_{1-lambda0} (1 - phi_{lambda0}) / b,  g = phi_1 - 1
//
// exactly (b -> 0: c0 = (1 - lambda0) T/J_s, c1 = lambda0 T/J_s, g = 0, eq. 5). For each
// candidate k0, (1) is linear in (c0, c1, g); its inverse, with s = c0 + c1, is
//
//   b = -g/s,   J_s = T g / (s log(1 + g)),   lambda0 = 1 - log(1 + g c0/s) / log(1 + g)     (2)
//
// (-> T/s and c1/s as g -> 0). Without the friction column (estimate_friction false) g = 0.
//
// The estimate. Every candidate k0 in [k0_min, k0_max] is fitted on one common set of rows (the
// rows every candidate can use), the one with the least residual wins; k0_margin is the next
// best's residual RMS over the winner's (>= 1 but for one delay in two forms, below). The winner is
// then refitted on every row it can use. The physical parameters' covariance follows from the
// coefficients' by the delta method through (2) (its Jacobian by central differences); the
// intervals are Student-t, n - p degrees of freedom, two-sided (95 % by default): estimate +- t se.
//
// The coefficients' covariance. OLS: s^2 (X'X)^-1, s^2 = RSS/(n - p), right for a white equation
// error. The bench's is not white: the wire's torque quantisation enters through both taps (an
// MA(1), lag-1 correlation lambda0 (1 - lambda0) / ((1 - lambda0)^2 + lambda0^2), 0.36 at 0.7),
// a speed sensor's noise (or the velocity unit's rounding) through the difference (MA(1), -0.5).
// Along the slowly varying directions of the regressors (the inertia, the friction) OLS is then
// too narrow by up to a factor 1.3 (quantisation) or too wide several times (sensor). Measured on
// the Table 1 acceptance case over 150 wind seeds, the standard deviation of (estimate - truth)/se
// for lambda0, J_s, b: OLS 0.79, 1.30, 1.27 (the intervals of J_s and b held the truth in 89 % of
// the runs); Newey-West 0.89, 1.04, 0.99 (95, 93, 95 %). Regressed on the commands as quantised
// (what is left is the velocity unit's rounding): OLS 1.13, 0.19, 0.10; Newey-West 1.09, 0.47,
// 0.27 (lambda0 92 %; J_s and b conservative). So by default the heteroscedasticity-and-
// autocorrelation-consistent (Newey-West) estimate, Bartlett weights to lag
// L = floor(4 (n/100)^(2/9)) (7 at 1500 rows), over the row pairs l cycles apart in time:
//   (X'X)^-1 S (X'X)^-1 n/(n - p),
//   S = sum_{|l| <= L} (1 - |l|/(L + 1)) sum_k x_k e_k e_{k-l} x_{k-l}'
// (Covariance::kOls keeps the plain one). See tests/unit/identify_test.cpp for the coverage.
//
// Closed loop. The equation error of (1) is what the regression does not see: the wire's torque
// quantisation of u (unless the caller quantises u as the wire does), speed-sensor noise,
// unmodelled torque. The regressors u_{k-k0}, u_{k-k0-1} were computed from speeds up to
// omega_{k-k0}, before any of the errors of row k acted (k0 >= 1), so the feedback does not
// correlate them with the error; and the error of an unquantised u is of the Berkson kind (the
// plant sees u + q, q independent of u). Plain least squares is consistent in closed loop. The
// friction column omega_k does see the sensor noise of omega_k (errors in variables): a bias of
// -var(noise)/mean(omega^2) in g, negligible at any practical speed.
//
// Which rows. Row k (the increment omega_{k+1} - omega_k) for candidate d needs the cycles k-d-1
// .. k+1 in the record (a missing cycle, e.g. a telemetry record lost, is a gap: never
// interpolated), fresh feedback at k and k+1 (a held speed is the previous cycle's, so both
// increments touching it go), the commands u_{k-d} and u_{k-d-1} not limited (the drive may clip
// too) and no latched fault anywhere in k-d-1 .. k+1 (the fault ramp and the drives' own
// reactions are not the commands). A command sent while the feedback was held is a valid
// regressor: it was sent and applied as recorded. Timing (what corrupts a window on a loaded
// machine): a cycle marked late (CycleSample::late: the drives sampled its speed, and so will
// actuate its command, off its instant: the controller's SYNC went out late, or the drives
// handled it late) is used neither as a speed (the two increments touching it go) nor as a tap
// (u_{k-d}, u_{k-d-1}); and the cycle before a missing one, whose command a drive latches at the
// next SYNC (one that came late when the controller's timer skipped a slot after an overrun), is
// not used as a tap. Such a cycle costs the winner four rows or fewer. Each candidate's fit in
// the bank is on the common rows, so the k0 choice compares; the winner's final fit is on every
// row it can use, so a few such cycles cost it only the rows they touch.
//
// Refusals, numerically:
//   too short:      fewer than min_rows + k0_max + 2 cycles in the record
//   gaps / saturated / faulted:  fewer than min_common_rows(min_rows) rows common to the
//                   candidates (for the k0 choice), or fewer than min_rows usable rows for the
//                   winner (its final fit); the reason is the largest cause (missing cycles, held
//                   feedback and late cycles are gaps, limited commands saturation, latched
//                   faults faulted)
//   no excitation:  the command constant over the usable rows; the speed constant (nothing
//                   reached the shaft); the centred lags u_{k-k0_min} .. u_{k-k0_max-1} with
//                   unit-norm columns of condition number above max_condition (a command too
//                   narrow-band to tell the delays apart: a pure sine); or the column-scaled
//                   regressors' condition number above max_condition for every candidate
//   not determined: an estimate that is not a plant (s <= 0, 1 + g <= 0), or
//                   k0: the likelihood ratio of the winner over the next best, (n/2) ln(RSS
//                   ratio) = n ln(k0_margin), below ln(min_k0_likelihood_ratio), unless the two
//                   describe the same delay (|(k0 + lambda) - (k0' + lambda')| <= 0.05 cycle:
//                   (k0, ~0) and (k0 - 1, ~1) are one plant; the answer is then the form with
//                   lambda in [-0.05, 0.95), and k0_margin may be just below 1);
//                   lambda: the interval's half-width above max_lambda_half_width;
//                   J_s: the interval's half-width above max_inertia_rel_half_width of it;
//                   the commands not what the drives applied. Where the record has the drives'
//                   reported torque on every row (applied_nm, in effect at t_k: A_k, u_{k-k0-1}
//                   as applied), (a) its RMS difference from u_{k-k0-1} above
//                   max_applied_mismatch of the command's standard deviation, or (b) the shift
//                   that difference causes beyond max_applied_shift half-widths of an interval:
//                   the increment is c0 A_{k+1} + c1 A_k + g omega_k, so regressing on u leaves
//                   e_A = c0 (A_{k+1} - u_{k-k0}) + c1 (A_k - u_{k-k0-1}) in the error, and
//                   (X'X)^-1 X' e_A, through the Jacobian of (2), is its shift of the estimate.
//                   Where e_A is the whole equation error (the emulated drives report exactly what
//                   they apply) that shift is the estimate's error itself, within the interval 95
//                   times in 100 when the error is a Berkson one, hence twice the half-width
//                   (about 4 standard errors). Rounding to the wire's torque resolution is
//                   harmless while the command spans many steps of it aperiodically (turbulent
//                   wind), and biases the estimate when it spans few (a) or repeats itself (b):
//                   measured under M = 10, a torque_sine of 0.5 N m (a command of 0.04 N m RMS
//                   against 0.1 N m steps) gave J_s 8 % high within an interval of +-4.4 %, one
//                   of 5 N m lambda0 0.681 in [0.672, 0.690]. The intervals cannot show that.
//                   The estimate is still given (but for one that is not a plant).

#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace wtsim::ident {

// One control cycle as the telemetry records it.
struct CycleSample {
  double time_s = 0.0;
  double speed_radps = 0.0;  // omega_k as the controller had it (the previous one when held)
  double command_nm = 0.0;   // u_k: the net command sent, drive - generator torque
  bool feedback_held = false;
  bool limited = false;  // the command was limited (torque or rate)
  bool faulted = false;  // a latched fault: ramping or stopped
  // The net torque in effect at t_k as the drives report it (drive - generator), NaN when the
  // record has none: a check that the commands are what the drive applies (see above).
  double applied_nm = std::numeric_limits<double>::quiet_NaN();
  // The cycle off its time: the drives sampled omega_k (and so actuate u_k) off the period grid,
  // by more than the controller's tolerance (ControllerCore::cycle_timing).
  bool late = false;
};

// How the coefficients' covariance is estimated (see above).
enum class Covariance : std::uint8_t { kOls, kNeweyWest };

struct IdentifyOptions {
  int k0_min = 1;
  int k0_max = 8;
  bool estimate_friction = true;
  double confidence = 0.95;        // of the two-sided intervals
  std::size_t min_rows = 200;      // usable rows (8 s at 40 ms)
  double max_condition = 1e5;      // of the regressors with unit-norm columns
  std::optional<double> period_s;  // default: the median time step
  Covariance covariance = Covariance::kNeweyWest;
  std::optional<int> hac_lag;  // Newey-West's L; default floor(4 (n/100)^(2/9))
  // Determination (see above).
  double min_k0_likelihood_ratio = 100.0;
  double max_lambda_half_width = 0.05;
  double max_inertia_rel_half_width = 0.05;
  double max_applied_mismatch = 0.25;  // of the command's standard deviation
  double max_applied_shift = 2.0;      // in half-widths of the intervals
};

enum class Refusal : std::uint8_t {
  kNone,
  kBadInput,  // times not increasing or off the period grid, non-finite values, bad options
  kTooShort,
  kGaps,
  kSaturated,
  kFaulted,
  kNoExcitation,
  kNotDetermined,
};
// "none", "bad_input", "too_short", "gaps", "saturated", "faulted", "no_excitation",
// "not_determined".
std::string_view to_string(Refusal r);

struct Interval {
  double low = 0.0;
  double high = 0.0;
};

// Rows left out of the common set, by their first cause in this order.
struct Exclusions {
  std::size_t gaps = 0;     // a cycle missing from the record
  std::size_t faulted = 0;  // a latched fault
  std::size_t limited = 0;  // a limited command
  std::size_t held = 0;     // held feedback
  std::size_t late = 0;     // a cycle off its time: a late sample or actuation (CycleSample::late)
  std::size_t total() const noexcept { return gaps + faulted + limited + held + late; }
};

struct Estimate {
  int k0 = 0;
  double lambda = 0.0;
  double inertia_kgm2 = 0.0;
  double viscous_friction_nms = 0.0;
  Interval lambda_ci, inertia_ci, friction_ci;
  double lambda_se = 0.0, inertia_se = 0.0, friction_se = 0.0;
  double k0_margin = 0.0;                // next best's residual RMS / the winner's (common rows)
  int k0_next = -1;                      // the next best candidate
  double k0_log_likelihood_ratio = 0.0;  // n ln(k0_margin) over the common rows
  double residual_rms = 0.0;             // of the speed increment, rad/s (the final fit)
  double residual_torque_rms_nm = 0.0;   // the same as a torque: residual_rms J_s / T
  std::size_t cycles = 0;                // rows of the final fit
  std::size_t common_rows = 0;
  std::size_t record_cycles = 0;  // cycles the record spans (period grid)
  double period_s = 0.0;
  double condition_number = 0.0;  // of the final fit's scaled regressors
  // Of the centred lag matrix of every candidate's taps (common rows, unit-norm columns): how
  // well the command tells the delays apart.
  double lag_condition_number = 0.0;
  double command_sd_nm = 0.0;  // standard deviation of u over the final fit's rows
  // With the drives' reported torque (applied_nm) on every row: the RMS of A_k - u_{k-k0-1},
  // and the shift of the estimate that difference causes (see above).
  std::optional<double> applied_mismatch_rms_nm;
  bool applied_shift_known = false;
  double applied_shift_lambda = 0.0, applied_shift_inertia_kgm2 = 0.0,
         applied_shift_friction_nms = 0.0;
  double t_quantile = 0.0;  // Student-t, dof = cycles - parameters
  Covariance covariance = Covariance::kNeweyWest;
  int hac_lag = 0;                // Newey-West's L (as it would be, with OLS)
  std::vector<double> rms_by_k0;  // residual RMS on the common rows, k0_min .. k0_max
  // Coefficients of (1) and their covariance (row-major 3x3; g's row and column 0 without the
  // friction column).
  double c0 = 0.0, c1 = 0.0, g = 0.0;
  std::vector<double> coefficient_covariance;
};

struct Result {
  Refusal refusal = Refusal::kNone;
  std::string reason;                // empty when accepted
  std::optional<Estimate> estimate;  // also with kNotDetermined
  Exclusions excluded;
  bool ok() const { return refusal == Refusal::kNone; }
};

Result identify(std::span<const CycleSample> samples, const IdentifyOptions& options = {});

// The rows common to every k0 candidate an estimate needs for its k0 choice (the batch's and the
// recursive estimate's): half of min_rows, at least 21 (the recursive one leaves the a-priori
// residuals of the first 20 out).
constexpr std::size_t min_common_rows(std::size_t min_rows) noexcept {
  return min_rows / 2 > 21 ? min_rows / 2 : 21;
}

// The period of a record: the median of its time steps (0 with fewer than 2 samples).
double median_period(std::span<const CycleSample> samples);

// Quantiles: the standard normal's (p in (0, 1)), and Student's t with dof degrees of freedom
// (Cornish-Fisher expansion about the normal's; relative error below 1e-4 from dof = 10).
double normal_quantile(double p);
double student_t_quantile(double p, double dof);

}  // namespace wtsim::ident
