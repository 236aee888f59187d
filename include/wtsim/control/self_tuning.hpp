#pragma once
// Self-tuning: the suppressor's design from the bench as identified, once or online
// (compensation.design). Real-time safe after construction; ControllerCore runs it every cycle.
//
//   configured:  the design as configured (the identification's excitation, if any, still runs:
//                the harness identifies the plant from the telemetry afterwards)
//   identified:  the run starts with the identification phase (the excitation's window) under
//                the configured design; the recursive estimator (ident::RecursiveIdentifier,
//                forgetting 1: the batch least-squares estimate) sees its cycles; at its end the
//                suppressor is redesigned from the estimate when it is determined (below), and
//                the configured design is kept (and said) when not
//   tracking:    the estimator, with forgetting, runs through the whole run; when the estimate is
//                determined and the design in effect lies outside its region (below), the loop is
//                redesigned, at most once per min_interval_s
//
// A design from an estimate: J_s, k0, lambda0 as estimated, and M = J_t / J_s with J_t the
// configured turbine's (J_t = M J_s as configured): the bench changes, the turbine it stands in
// for does not. One with M < 1 (a bench heavier than the turbine) is not applied.
//
// Determined: the estimate valid (enough rows, a plant), its k0 log-likelihood ratio at least
// min_k0_log_likelihood_ratio, the lambda interval's half-width at most max_lambda_half_width,
// J_s's at most max_inertia_rel_half_width of it.
//
// A refusal is recorded, real-time safe, as the first criterion that failed (TuningRefusal, in
// SelfTuningStats), and given as text after the run with the figures against the thresholds
// (refusal_text): identified, when the window's estimate is not applied; tracking, when its latest
// estimate is not determined, or is outside the region and gives no design, or the switch fails.
// Outside the region: the delay (k0 + lambda0) off the estimate's by more than
// max(lambda half-width, delay_tolerance_cycles), or J_s by more than
// max(its half-width, inertia_tolerance J_s).
//
// The identification window's design. With identification.multiple (window_multiple) set, the
// window runs under the configured design at that multiple (1: no compensation at all, F = 1 and
// K = 0, stable whatever the plant's delay): a plant the configured design cannot hold is still
// identified. At the window's end the loop switches, in every mode, to what the mode gives: the
// configured design (configured), the estimate when determined and the configured design
// otherwise (identified; tracking then goes on).
//
// The window's end. At start_s + duration_s, or, when the excitation is extendable
// (max_duration_s > duration_s), at the first cycle after that at which the estimate has its
// rows (RecursiveEstimate::enough_rows: min_rows of the winner's, and the common rows; cycles
// late, held or missed give none), by start_s + max_duration_s at the latest (an estimate a
// cycle until then): a loaded host lengthens the window rather than
// leaving the identification short of rows. In configured mode the estimator then runs over
// the window only to count them. SelfTuningStats::window_end_s records when it closed.
//
// The switch is bumpless: the new filters start in the steady state under the present Delta T
// (Strategy::redesign), and the difference between the last command and the new design's first
// is added as an offset that ramps to zero over switch_ramp_s, no faster than half the
// protection's rate limit: the command does not step at the switch.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "wtsim/control/excitation.hpp"
#include "wtsim/ident/recursive.hpp"
#include "wtsim/model/design.hpp"

namespace wtsim::control {

enum class DesignMode : std::uint8_t { kConfigured, kIdentified, kTracking };
std::string_view to_string(DesignMode m);  // "configured", "identified", "tracking"
std::optional<DesignMode> parse_design_mode(std::string_view name);

// Why an estimate was not applied: the first criterion that failed, in this order.
enum class TuningRefusal : std::uint8_t {
  kNone,             // applied (tracking: nothing refused)
  kTooFewRows,       // fewer rows than the estimate needs (RecursiveEstimate::rows_needed)
  kNotAPlant,        // the winner's coefficients are not a plant (or their covariance not mapped)
  kK0NotDetermined,  // k0's log-likelihood ratio below min_k0_log_likelihood_ratio
  kLambdaWide,       // lambda's half-width above max_lambda_half_width
  kInertiaWide,      // J_s's half-width above max_inertia_rel_half_width of it
  kDesignRefused,    // the design it gives is not applicable (M < 1, or model::check refuses it)
  kSwitchFailed,     // the strategy could not switch to it (Strategy::redesign)
};
// "none", "too_few_rows", "not_a_plant", "k0_not_determined", "lambda_wide", "inertia_wide",
// "design_refused", "switch_failed".
std::string_view to_string(TuningRefusal r);

struct SelfTuningConfig {
  DesignMode mode = DesignMode::kConfigured;
  int k0_min = 1;
  int k0_max = 8;
  double forgetting = 0.998;  // tracking; identified uses 1
  bool estimate_friction = false;
  std::size_t min_rows = 200;
  double min_k0_log_likelihood_ratio = 4.605170185988091;  // ln 100, as the batch estimate
  double max_lambda_half_width = 0.05;
  double max_inertia_rel_half_width = 0.05;
  double delay_tolerance_cycles = 0.05;
  double inertia_tolerance = 0.02;
  double min_interval_s = 5.0;
  double switch_ramp_s = 1.0;
  // The identification window's multiple (identification.multiple); unset: the configured one.
  std::optional<double> window_multiple;
};

// One redesign: when, and the design switched to (and the estimate it came from).
struct Redesign {
  double time_s = 0.0;
  model::CompensationDesign design;
  ident::RecursiveEstimate estimate;
};

struct SelfTuningStats {
  static constexpr std::size_t kMaxLogged = 16;
  std::uint32_t redesigns = 0;
  std::array<Redesign, kMaxLogged> log{};  // the first kMaxLogged
  // When the excitation's window closed (negative while open, or without one): its end, or
  // later when it was extended until the estimator had its rows (ExcitationConfig).
  double window_end_s = -1.0;
  // identified: the estimate at the end of the phase, and whether it was applied.
  bool identification_done = false;
  bool identification_applied = false;
  TuningRefusal identification_refusal = TuningRefusal::kNone;  // why not applied
  ident::RecursiveEstimate identification;
  ident::RecursiveEstimate last;  // tracking: the estimator's latest
  // tracking: why its latest decision (at most once per min_interval_s) gave no redesign, when
  // something was refused (kNone also when the design in effect lies within the region).
  TuningRefusal last_refusal = TuningRefusal::kNone;
};

class SelfTuning {
 public:
  // Throws std::invalid_argument (identified without an excitation window, bad options).
  SelfTuning(const SelfTuningConfig& c, const ExcitationConfig& excitation,
             const model::CompensationDesign& configured);

  // Real-time safe. Back to the start: the estimator empty, the design of the start (initial()).
  void reset() noexcept;
  // The design the run starts with: the window's when it has its own multiple, else configured.
  const model::CompensationDesign& initial() const noexcept { return initial_; }
  // Real-time safe. Before the cycle at t: the design to switch to now, or nullptr.
  const model::CompensationDesign* due(double t) noexcept;
  // Real-time safe. The switch to *due(t) was made (or failed: applied false).
  void switched(double t, bool applied) noexcept;
  // Real-time safe. The cycle's sample, after its command was sent.
  void observe(const ident::CycleSample& s) noexcept;
  // Real-time safe. The excitation's value for the cycle at t.
  double excitation(double t) noexcept { return excitation_.next(t); }

  bool determined(const ident::RecursiveEstimate& e) const noexcept {
    return refusal(e) == TuningRefusal::kNone;
  }
  // Real-time safe. The first determination criterion e fails (kNone: determined).
  TuningRefusal refusal(const ident::RecursiveEstimate& e) const noexcept;
  bool outside(const ident::RecursiveEstimate& e,
               const model::CompensationDesign& d) const noexcept;
  // Real-time safe: the design for an estimate (see above); false when it is not applicable.
  bool design_from(const ident::RecursiveEstimate& e,
                   model::CompensationDesign& out) const noexcept;
  // Not real-time (allocates): why e was not applied, r, as text with the figures against the
  // thresholds, e.g. "k0 not determined: log-likelihood ratio 3.1 < 4.61"; empty for kNone.
  std::string refusal_text(TuningRefusal r, const ident::RecursiveEstimate& e) const;

  const SelfTuningConfig& config() const noexcept { return c_; }
  const SelfTuningStats& stats() const noexcept { return stats_; }
  const model::CompensationDesign& design() const noexcept { return current_; }
  const Excitation& excitation_signal() const noexcept { return excitation_; }

 private:
  // The design for e, J_s > 0, before its checks (design_from).
  model::CompensationDesign candidate_design(const ident::RecursiveEstimate& e) const noexcept;

  SelfTuningConfig c_;
  Excitation excitation_;
  model::CompensationDesign configured_, initial_, current_, next_;
  bool window_open_ = false;     // the excitation's window has not closed
  bool window_pending_ = false;  // the design decision at the window's end is still to come
  double target_inertia_;
  ident::RecursiveIdentifier estimator_;
  double last_switch_s_ = -1e300;
  bool pending_ = false;
  SelfTuningStats stats_;
};

}  // namespace wtsim::control
