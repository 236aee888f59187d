#include "wtsim/control/self_tuning.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace wtsim::control {

std::string_view to_string(DesignMode m) {
  switch (m) {
    case DesignMode::kConfigured:
      return "configured";
    case DesignMode::kIdentified:
      return "identified";
    case DesignMode::kTracking:
      return "tracking";
  }
  return "?";
}

std::string_view to_string(TuningRefusal r) {
  switch (r) {
    case TuningRefusal::kNone:
      return "none";
    case TuningRefusal::kTooFewRows:
      return "too_few_rows";
    case TuningRefusal::kNotAPlant:
      return "not_a_plant";
    case TuningRefusal::kK0NotDetermined:
      return "k0_not_determined";
    case TuningRefusal::kLambdaWide:
      return "lambda_wide";
    case TuningRefusal::kInertiaWide:
      return "inertia_wide";
    case TuningRefusal::kDesignRefused:
      return "design_refused";
    case TuningRefusal::kSwitchFailed:
      return "switch_failed";
  }
  return "?";
}

std::optional<DesignMode> parse_design_mode(std::string_view name) {
  for (auto m : {DesignMode::kConfigured, DesignMode::kIdentified, DesignMode::kTracking}) {
    if (to_string(m) == name) return m;
  }
  return std::nullopt;
}

namespace {

ident::RecursiveOptions estimator_options(const SelfTuningConfig& c,
                                          const model::CompensationDesign& d) {
  ident::RecursiveOptions o;
  o.k0_min = c.k0_min;
  o.k0_max = c.k0_max;
  o.period_s = d.period_s;
  o.forgetting = c.mode == DesignMode::kTracking ? c.forgetting : 1.0;
  o.estimate_friction = c.estimate_friction;
  o.min_rows = c.min_rows;
  return o;
}

[[noreturn]] void bad(const char* field, const char* expected) {
  throw std::invalid_argument(std::string("self-tuning ") + field + ": expected " + expected);
}

const SelfTuningConfig& checked(const SelfTuningConfig& c, const ExcitationConfig& x) {
  if (c.mode == DesignMode::kIdentified && !x.enabled()) {
    bad("design identified", "an identification excitation (its window is the phase)");
  }
  auto non_negative = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!non_negative(c.min_k0_log_likelihood_ratio)) bad("min_k0_log_likelihood_ratio", ">= 0");
  if (!(c.max_lambda_half_width > 0.0)) bad("max_lambda_half_width", "> 0");
  if (!(c.max_inertia_rel_half_width > 0.0)) bad("max_inertia_rel_half_width", "> 0");
  if (!non_negative(c.delay_tolerance_cycles)) bad("delay_tolerance_cycles", ">= 0");
  if (!non_negative(c.inertia_tolerance)) bad("inertia_tolerance", ">= 0");
  if (!non_negative(c.min_interval_s)) bad("min_interval_s", ">= 0 s");
  if (!non_negative(c.switch_ramp_s)) bad("switch_ramp_s", ">= 0 s");
  if (c.window_multiple && !(*c.window_multiple >= 1.0)) bad("window_multiple", ">= 1");
  if (c.window_multiple && !x.enabled()) {
    bad("window_multiple", "an identification excitation (the window it applies to)");
  }
  return c;
}

}  // namespace

SelfTuning::SelfTuning(const SelfTuningConfig& c, const ExcitationConfig& excitation,
                       const model::CompensationDesign& configured)
    : c_(checked(c, excitation)),
      excitation_(excitation, configured.period_s),
      configured_(configured),
      initial_(configured),
      current_(configured),
      next_(configured),
      target_inertia_(configured.target_inertia_kgm2()),
      estimator_(estimator_options(c, configured)) {
  model::validate(configured);
  if (c.window_multiple) initial_.multiple = *c.window_multiple;
  model::validate(initial_);
  reset();
}

void SelfTuning::reset() noexcept {
  estimator_.reset();
  excitation_.reset();
  current_ = next_ = initial_;
  window_open_ = excitation_.config().enabled();
  window_pending_ = excitation_.config().enabled() &&
                    (c_.mode == DesignMode::kIdentified || !(initial_ == configured_));
  last_switch_s_ = -1e300;
  pending_ = false;
  stats_ = SelfTuningStats{};
}

TuningRefusal SelfTuning::refusal(const ident::RecursiveEstimate& e) const noexcept {
  if (!e.valid) return e.enough_rows ? TuningRefusal::kNotAPlant : TuningRefusal::kTooFewRows;
  if (!(e.k0_log_likelihood_ratio >= c_.min_k0_log_likelihood_ratio)) {
    return TuningRefusal::kK0NotDetermined;
  }
  if (!(e.lambda_half_width <= c_.max_lambda_half_width)) return TuningRefusal::kLambdaWide;
  if (!(e.inertia_half_width <= c_.max_inertia_rel_half_width * e.inertia_kgm2)) {
    return TuningRefusal::kInertiaWide;
  }
  return TuningRefusal::kNone;
}

namespace {

std::string num(double v, int digits = 3) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

}  // namespace

std::string SelfTuning::refusal_text(TuningRefusal r, const ident::RecursiveEstimate& e) const {
  const auto n = [](std::uint64_t v) { return std::to_string(v); };
  const std::string of = "k0 = " + std::to_string(e.k0) + ", lambda " + num(e.lambda) + ", J_s " +
                         num(e.inertia_kgm2) + " kg m^2";
  switch (r) {
    case TuningRefusal::kNone:
      return "";
    case TuningRefusal::kTooFewRows: {
      const ident::Exclusions& x = e.excluded;
      const std::uint64_t common = ident::min_common_rows(c_.min_rows);
      std::string t = "too few rows: " + n(e.rows) + " of " + n(e.rows_needed) +
                      " (rows left out: " + n(x.total()) + ": missing cycles " + n(x.gaps) +
                      ", faulted " + n(x.faulted) + ", limited " + n(x.limited) +
                      ", held feedback " + n(x.held) + ", late " + n(x.late) + ")";
      if (e.common_rows < common) {
        t += "; rows common to every k0 candidate, for the k0 choice: " + n(e.common_rows) +
             " of " + n(common);
      }
      return t;
    }
    case TuningRefusal::kNotAPlant:
      return "the estimate is not a plant: the coefficients for k0 = " + std::to_string(e.k0) +
             " give no positive inertia and delay (the data do not follow eq. 5)";
    case TuningRefusal::kK0NotDetermined:
      return "k0 not determined: log-likelihood ratio " + num(e.k0_log_likelihood_ratio) + " < " +
             num(c_.min_k0_log_likelihood_ratio) + " (the next best k0's residual RMS " +
             num(e.k0_margin, 4) + " times the winner's, over " + num(e.effective_rows, 4) +
             " rows; " + of + ")";
    case TuningRefusal::kLambdaWide:
      return "lambda half-width " + num(e.lambda_half_width) + " > " +
             num(c_.max_lambda_half_width) + " (" + of + ")";
    case TuningRefusal::kInertiaWide:
      return "J_s half-width " +
             num(e.inertia_kgm2 > 0.0 ? 100.0 * e.inertia_half_width / e.inertia_kgm2 : 0.0, 2) +
             " % > " + num(100.0 * c_.max_inertia_rel_half_width) + " % (" + of + ")";
    case TuningRefusal::kDesignRefused: {
      model::CompensationDesign d;
      const bool made = e.inertia_kgm2 > 0.0 && e.valid;
      if (made) d = candidate_design(e);
      model::DesignViolation v{};
      if (!made) return "the design it gives is refused: J_s " + num(e.inertia_kgm2) + " kg m^2";
      if (d.multiple < 1.0) {
        return "the design it gives is refused: multiple " + num(d.multiple) +
               " < 1 (the turbine's J_t " + num(target_inertia_) + " kg m^2 over J_s " +
               num(e.inertia_kgm2) + " kg m^2: a bench heavier than the turbine)";
      }
      if (!model::check(d, &v)) {
        return std::string("the design it gives is refused: ") + v.name + " " + num(v.value) +
               ", expected " + v.expected;
      }
      return "the design it gives is refused (" + of + ")";
    }
    case TuningRefusal::kSwitchFailed:
      return "the switch failed: the strategy could not be redesigned to " + of;
  }
  return "";
}

bool SelfTuning::outside(const ident::RecursiveEstimate& e,
                         const model::CompensationDesign& d) const noexcept {
  const double delay_e = e.k0 + e.lambda, delay_d = d.delay_cycles + d.delay_fraction;
  if (std::abs(delay_e - delay_d) > std::max(e.lambda_half_width, c_.delay_tolerance_cycles)) {
    return true;
  }
  return std::abs(e.inertia_kgm2 - d.shaft_inertia_kgm2) >
         std::max(e.inertia_half_width, c_.inertia_tolerance * d.shaft_inertia_kgm2);
}

bool SelfTuning::design_from(const ident::RecursiveEstimate& e,
                             model::CompensationDesign& out) const noexcept {
  if (!e.valid || !(e.inertia_kgm2 > 0.0)) return false;
  const model::CompensationDesign d = candidate_design(e);
  if (d.multiple < 1.0 || !model::check(d)) return false;
  out = d;
  return true;
}

model::CompensationDesign SelfTuning::candidate_design(
    const ident::RecursiveEstimate& e) const noexcept {
  model::CompensationDesign d = configured_;
  // The delay in the form the design takes, lambda0 in [0, 1).
  double k0 = e.k0, lambda = e.lambda;
  if (lambda < 0.0 && lambda + 1.0 >= 1.0) {
    lambda = 0.0;  // just below 0: 1 + lambda rounds to 1, the form (k0, 0)
  } else if (lambda < 0.0) {
    lambda = std::max(0.0, lambda + 1.0);
    k0 -= 1.0;
  } else if (lambda >= 1.0) {
    lambda = std::min(lambda - 1.0, 0.999);
    k0 += 1.0;
  }
  d.delay_cycles = static_cast<int>(k0);
  d.delay_fraction = lambda;
  d.shaft_inertia_kgm2 = e.inertia_kgm2;
  d.multiple = target_inertia_ / e.inertia_kgm2;
  return d;
}

const model::CompensationDesign* SelfTuning::due(double t) noexcept {
  pending_ = false;
  if (window_open_ && t >= excitation_.config().end_s()) {
    // The window's end, or later when it is extendable and its cycles (late, held, missed) have
    // not yet given every candidate delay its usable rows.
    const ExcitationConfig& x = excitation_.config();
    if (!x.extendable() || t >= x.latest_end_s() || estimator_.estimate().enough_rows) {
      excitation_.close(t);
      window_open_ = false;
      stats_.window_end_s = t;
    }
  }
  if (window_pending_) {
    if (window_open_) return nullptr;
    // The window's end: the mode's design (the estimate, when determined), else configured.
    window_pending_ = false;
    next_ = configured_;
    if (c_.mode == DesignMode::kIdentified) {
      stats_.identification_done = true;
      stats_.identification = estimator_.estimate();
      stats_.identification_refusal = refusal(stats_.identification);
      if (stats_.identification_refusal == TuningRefusal::kNone &&
          !design_from(stats_.identification, next_)) {
        stats_.identification_refusal = TuningRefusal::kDesignRefused;
      }
      stats_.identification_applied = stats_.identification_refusal == TuningRefusal::kNone;
      if (!stats_.identification_applied) next_ = configured_;
    } else if (c_.mode == DesignMode::kTracking) {
      stats_.last_refusal = refusal(stats_.last);
      if (stats_.last_refusal == TuningRefusal::kNone && !design_from(stats_.last, next_)) {
        stats_.last_refusal = TuningRefusal::kDesignRefused;
      }
      if (stats_.last_refusal != TuningRefusal::kNone) next_ = configured_;
    }
    pending_ = !(next_ == current_);
    return pending_ ? &next_ : nullptr;
  }
  switch (c_.mode) {
    case DesignMode::kConfigured:
    case DesignMode::kIdentified:
      return nullptr;
    case DesignMode::kTracking:
      if (t - last_switch_s_ < c_.min_interval_s) return nullptr;
      stats_.last_refusal = refusal(stats_.last);
      if (stats_.last_refusal != TuningRefusal::kNone || !outside(stats_.last, current_)) break;
      pending_ = design_from(stats_.last, next_);
      if (!pending_) stats_.last_refusal = TuningRefusal::kDesignRefused;
      break;
  }
  return pending_ ? &next_ : nullptr;
}

void SelfTuning::switched(double t, bool applied) noexcept {
  if (!pending_) return;
  pending_ = false;
  last_switch_s_ = t;  // a failed switch is not retried at once either
  if (!applied) {
    if (c_.mode == DesignMode::kIdentified) {
      stats_.identification_applied = false;
      stats_.identification_refusal = TuningRefusal::kSwitchFailed;
    } else {
      stats_.last_refusal = TuningRefusal::kSwitchFailed;
    }
    return;
  }
  current_ = next_;
  if (stats_.redesigns < SelfTuningStats::kMaxLogged) {
    stats_.log[stats_.redesigns] = {
        t, current_, c_.mode == DesignMode::kIdentified ? stats_.identification : stats_.last};
  }
  ++stats_.redesigns;
}

void SelfTuning::observe(const ident::CycleSample& s) noexcept {
  switch (c_.mode) {
    case DesignMode::kConfigured:
      // Only to count the extendable window's usable rows (due()).
      if (!window_open_ || !excitation_.config().extendable()) return;
      if (s.time_s < excitation_.config().start_s) return;
      break;
    case DesignMode::kIdentified:
      if (stats_.identification_done) return;
      if (s.time_s < excitation_.config().start_s) return;
      break;
    case DesignMode::kTracking:
      break;
  }
  estimator_.add(s);
  // Tracking decides every cycle from the latest estimate; identified only at the window's end
  // (due() estimates then), so its cycles do not pay for an estimate each.
  if (c_.mode == DesignMode::kTracking) stats_.last = estimator_.estimate();
}

}  // namespace wtsim::control
