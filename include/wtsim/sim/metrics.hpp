#pragma once
// Deviation metrics of one run, computed after it (not real-time code).

#include <cstdint>
#include <string>
#include <vector>

namespace wtsim::sim {

struct Metrics {
  bool stable = true;           // ran to its end: neither diverged nor tripped
  double diverged_at_s = -1.0;  // when it stopped (diverged or tripped); < 0 when stable
  std::string stop_reason;      // why it stopped
  // What the controller's protection did: "completed" (within its bounds to the end),
  // "tripped" (a latched fault: fault, fault_at_s) or "diverged" (the offline bench stopped it).
  std::string outcome = "completed";
  std::string fault;  // the latched cause, when tripped
  double fault_at_s = -1.0;
  // Counters of the run (controller, bus, drive).
  std::uint64_t feedback_held = 0;     // cycles on the last good feedback
  std::uint64_t feedback_stale = 0;    // feedback with another cycle's counter, rejected
  std::uint64_t feedback_invalid = 0;  // non-finite feedback, rejected
  std::uint64_t limited_cycles = 0;    // torque or rate limit active
  std::uint64_t frames_rejected = 0;   // frames the codec refused (controller side)
  std::uint64_t frames_corrupted = 0;  // injected
  std::uint64_t commands_refused = 0;  // by the drive
  std::uint64_t watchdog_trips = 0;    // the drive's
  double acc_dev_rms = 0.0;            // against the delay-aligned reference
  double acc_dev_peak = 0.0;
  double acc_dev_rms_rel = 0.0;  // over the reference's acceleration RMS
  double acc_dev_rms_raw = 0.0;  // against the raw (undelayed) reference
  double acc_dev_peak_raw = 0.0;
  double acc_dev_rms_rel_raw = 0.0;
  double speed_dev_rms_radps = 0.0;
  double speed_dev_peak_radps = 0.0;
  double speed_dev_rms_radps_raw = 0.0;
  double speed_dev_peak_radps_raw = 0.0;
  double hf_speed_fluct_rms_radps = 0.0;      // bench speed minus its low-pass
  double ref_hf_speed_fluct_rms_radps = 0.0;  // the same of the delay-aligned reference
  double ref_hf_speed_fluct_rms_radps_raw = 0.0;
  double hf_speed_dev_rms_radps = 0.0;      // high-pass of (bench - aligned reference)
  double hf_speed_dev_rms_radps_raw = 0.0;  // high-pass of (bench - raw reference)
  double ref_acc_rms = 0.0;
  int cycles = 0;
  int evaluated_cycles = 0;  // after the settling time: those the deviations are taken over
};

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

#include <nlohmann/json_fwd.hpp>

namespace wtsim::sim {
// The metrics as JSON, keys as documented for `wtsim simulate --json`.
nlohmann::json metrics_json(const Metrics& m);
}  // namespace wtsim::sim
