#pragma once
// The identification's outputs, beside its records (metrics.hpp's Tuning): the estimate as JSON
// (wtsim identify --json, identification.json) and the bench as identified, a scenario fragment
// in YAML (wtsim identify --out, identified-bench.yaml), written by wtsim identify, wtsim
// simulate --out and wtsim-controller --identify alike; and the span of records an
// identification window's estimate takes (identify_window in offline_bench.hpp). Not real-time
// code.

#include <nlohmann/json.hpp>
#include <string>

#include "wtsim/control/controller_core.hpp"
#include "wtsim/ident/identify.hpp"

namespace wtsim::sim {

// The estimate as `wtsim identify --json` prints it: the keys (k0, lambda, inertia_kgm2,
// viscous_friction_nms, lambda_ci, inertia_ci, friction_ci, k0_margin, residual_rms, cycles),
// how they came about (residual_rms_by_k0 keyed from k0_min, the covariance's name as given, the
// torque quantum regressed on), the rows excluded, and determined / refused / reason.
nlohmann::json identify_json(const ident::Result& r, const std::string& run, int k0_min,
                             double torque_quantum_nm, const std::string& covariance);

// The bench as identified, for a scenario (bench: delay.k0, delay.lambda, inertia_kgm2,
// viscous_friction_nms; lambda clamped into [0, 1), friction to >= 0, as the scenario takes
// them), the intervals and the same as --set options in comments naming the run.
std::string bench_fragment_yaml(const ident::Estimate& e, const std::string& run);

// An identification run's outputs (wtsim simulate --out, wtsim-controller --identify), each
// written atomically (io::write_file_atomically): the estimate as JSON (identify_json with the
// default Newey-West covariance and no quantum; json_path, none when empty) and, when it is
// determined, the design fragment (fragment_path; none when empty). Throws what the writes throw.
void write_identification(const ident::Result& r, const std::string& run, int k0_min,
                          const std::string& json_path, const std::string& fragment_path);

// The records an identification window's estimate may take: from k0_max + 2 cycles before the
// excitation's start (the taps' history) to its latest end (an extendable window closes when
// it has its rows: identify_window takes the records up to the last excited one), with a
// tolerance of 1e-6 of a period at both ends. Meaningful when cc.excitation.enabled().
struct IdentificationSpan {
  double from_s = 0.0;
  double to_s = 0.0;
  double tolerance_s = 0.0;
  bool holds(double t) const noexcept {
    return t >= from_s - tolerance_s && t < to_s - tolerance_s;
  }
};
IdentificationSpan identification_span(const control::ControllerConfig& cc);

}  // namespace wtsim::sim
