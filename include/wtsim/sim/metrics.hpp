#pragma once
// Deviation metrics of one run, computed after it (not real-time code), and their JSON form: the
// one codec of a run's metrics (wtsim simulate --json, a campaign's result.json and summaries).

#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "wtsim/canopen/master.hpp"
#include "wtsim/control/protection.hpp"

namespace wtsim::sim {

// How a run ended: completed (within the protection's bounds to its end), tripped (the
// controller latched a fault and its ramp ended the run) or diverged (the offline bench stopped a
// runaway the protection did not catch).
enum class Outcome : std::uint8_t { kCompleted, kTripped, kDiverged };
inline constexpr Outcome kAllOutcomes[] = {Outcome::kCompleted, Outcome::kTripped,
                                           Outcome::kDiverged};
// "completed", "tripped", "diverged".
std::string_view to_string(Outcome o);
std::optional<Outcome> parse_outcome(std::string_view s);

// The deviations of the bench from the real turbine over the evaluated cycles (after the
// settling time): aligned against the turbine fed the delayed wind, raw against the undelayed.
struct Deviations {
  double acc_dev_rms = 0.0;
  double acc_dev_peak = 0.0;
  std::optional<double> acc_dev_rms_rel;  // over the reference's acceleration RMS (none when 0)
  double acc_dev_rms_raw = 0.0;
  double acc_dev_peak_raw = 0.0;
  std::optional<double> acc_dev_rms_rel_raw;
  double ref_acc_rms = 0.0;
  double speed_dev_rms_radps = 0.0;
  double speed_dev_peak_radps = 0.0;
  double speed_dev_rms_radps_raw = 0.0;
  double speed_dev_peak_radps_raw = 0.0;
  double hf_speed_fluct_rms_radps = 0.0;      // bench speed minus its low-pass
  double ref_hf_speed_fluct_rms_radps = 0.0;  // the same of the delay-aligned reference
  double ref_hf_speed_fluct_rms_radps_raw = 0.0;
  double hf_speed_dev_rms_radps = 0.0;      // high-pass of (bench - aligned reference)
  double hf_speed_dev_rms_radps_raw = 0.0;  // high-pass of (bench - raw reference)
};

// Each Deviations field with its key (JSON, CSV column): the one list the codecs and the reports
// walk, in the order of the reports' columns.
struct DeviationField {
  const char* key;
  double Deviations::*value;                    // a plain field, or
  std::optional<double> Deviations::*optional;  // one that may be undefined
  std::optional<double> get(const Deviations& d) const {
    return value ? std::optional<double>(d.*value) : d.*optional;
  }
};
std::span<const DeviationField> deviation_fields();

// The suppressor's design and the plant as estimated (compensation.design, identification).
struct DesignRecord {
  int k0 = 0;
  double lambda = 0.0;
  double inertia_kgm2 = 0.0;
  double multiple = 1.0;
};
struct EstimateRecord {
  // "batch": ident::identify over the identification window (as `wtsim identify` on the
  // telemetry); "recursive": the loop's estimator (identified: at the phase's end; tracking: the
  // last).
  std::string source;
  bool determined = false;  // batch: accepted; recursive: SelfTuning::determined
  // The refusal's name ("none" when accepted): batch, ident::to_string(Refusal); recursive,
  // control::to_string(TuningRefusal) (not applied: not determined, or its design refused, or the
  // switch failed).
  std::string refusal;
  // Why, as text with the figures against the thresholds (empty when accepted): batch,
  // ident::Result::reason; recursive, SelfTuning::refusal_text.
  std::string reason;
  std::uint64_t rows = 0;           // rows the estimate is on (batch: the final fit's)
  std::uint64_t rows_left_out = 0;  // rows left out (batch: of the common set), all causes
  int k0 = 0;
  double lambda = 0.0;
  double inertia_kgm2 = 0.0;
  double viscous_friction_nms = 0.0;
  double lambda_half_width = 0.0;
  double inertia_half_width = 0.0;
};
struct Tuning {
  std::string mode;  // configured, identified, tracking
  DesignRecord configured;
  DesignRecord used;  // in effect at the end
  // When the identification window closed (its end, or later when extended); none without one,
  // or when the run stopped before it.
  std::optional<double> window_end_s;
  std::uint32_t redesigns = 0;
  std::vector<double> redesigned_at_s;  // the first control::SelfTuningStats::kMaxLogged
  std::optional<EstimateRecord> estimate;
  std::optional<EstimateRecord> identification;
};

// The emulated turbine over the metrics window (runs on wind): the means of the hub wind, the
// rotor speed (the bench's generator speed over the gearbox ratio), the blades' pitch and the
// electrical power (efficiency x T_g w_g, T_g the turbine's: n_s times the bench's generator
// torque). What a power curve plots.
struct TurbineMeans {
  double wind_mps = 0.0;
  double rotor_rpm = 0.0;
  double pitch_deg = 0.0;
  double power_kw = 0.0;
};

struct Metrics {
  Outcome outcome = Outcome::kCompleted;
  bool stable() const noexcept { return outcome == Outcome::kCompleted; }
  double stopped_at_s = -1.0;                              // when it stopped (tripped or diverged)
  std::string stop_reason;                                 // why it stopped
  control::FaultCause fault = control::FaultCause::kNone;  // the latched cause, if any
  double fault_at_s = -1.0;
  // Counters of the run (controller, bus, drive).
  std::uint64_t feedback_held = 0;     // cycles on the last good feedback
  std::uint64_t feedback_late = 0;     // TPDOs that came after their cycle's deadline
  std::uint64_t feedback_invalid = 0;  // non-finite feedback, rejected
  std::uint64_t limited_cycles = 0;    // torque or rate limit active
  std::uint64_t frames_rejected = 0;   // frames the master could not use
  std::uint64_t frames_corrupted = 0;  // injected
  std::uint64_t commands_refused = 0;  // cycles a drive limited the torque (bit 11)
  std::uint64_t watchdog_trips = 0;    // the drive's
  // The run's compensation.preview ("none", "wind") and the reference its deviations are to be
  // held against: "aligned" without preview (the suppressor's promise is the turbine delayed by
  // the command delay, eq. 9), "raw" with it (the undelayed turbine). Both sets are computed.
  std::string preview = "none";
  std::string reference = "aligned";
  int cycles = 0;
  int evaluated_cycles = 0;  // after the settling time: those the deviations are taken over
  // None when no cycle was evaluated (the run stopped before its metrics window): such a run has
  // no score, and its deviations are null in the JSON and "–" in the reports, never 0.
  std::optional<Deviations> deviations;
  // None for a configured design without an identification window (JSON "tuning": null).
  std::optional<Tuning> tuning;
  // None without a turbine (torque_sine input) or without an evaluated cycle.
  std::optional<TurbineMeans> turbine;
};

// Flat JSON, keys as documented for `wtsim simulate --json`: stable, outcome, diverged_at_s,
// stop_reason, fault, fault_at_s (null when not applicable), preview, reference (absent in
// records before them: "none", "aligned"), cycles, evaluated_cycles, counters
// {...}, every Deviations field (null when there are none), and tuning (null, or {mode,
// configured, used: {k0, lambda, inertia_kgm2, multiple}, redesigns, redesigned_at_s, estimate,
// identification: null or {source, determined, refusal, reason, rows, rows_left_out, k0, lambda,
// inertia_kgm2, viscous_friction_nms, lambda_half_width, inertia_half_width}}; a record without
// reason, rows or rows_left_out, from before them, reads as "", 0 and 0), and turbine (null, or
// {wind_mps, rotor_rpm, pitch_deg, power_kw}; absent in records before it).
void to_json(nlohmann::json& j, const Metrics& m);
// The inverse; throws nlohmann::json::exception on a missing key or a wrong type.
void from_json(const nlohmann::json& j, Metrics& m);
// The tuning object alone (Metrics' "tuning"; wtsim-controller's summary), and its inverse.
void to_json(nlohmann::json& j, const Tuning& t);
void from_json(const nlohmann::json& j, Tuning& t);

// Zero-phase first-order low-pass (forward and backward) at cutoff_hz, sampled at dt.
std::vector<double> zero_phase_lowpass(const std::vector<double>& x, double dt, double cutoff_hz);
double rms(const std::vector<double>& x, std::size_t from);

struct MetricInputs {
  double dt;
  std::size_t settle_samples;  // samples skipped at the start
  double hf_cutoff_hz;
  const std::vector<double>* speed;
  const std::vector<double>* accel;
  const std::vector<double>* ref_speed;
  const std::vector<double>* ref_accel;
  const std::vector<double>* ref_aligned_speed;
  const std::vector<double>* ref_aligned_accel;
};

// The deviation metrics of in, over base (what the run already recorded: its outcome, counters).
Metrics compute_metrics(const MetricInputs& in, Metrics base = {});

}  // namespace wtsim::sim

namespace wtsim::canopen {
// The speed phases' figures, as the summaries give them: {"mode": "CSV" | "PV" | "none",
// "spun_up", "from_speed_radps", "spin_up_s", "speed_at_t0_radps", "holding_torque_nm",
// "preset_torque_nm", "torque_step_nm" (preset - holding), "ramped_to_rest", "disabled",
// "disable_speed_radps"}.
void to_json(nlohmann::json& j, const SpeedReport& r);
}  // namespace wtsim::canopen
