#include "wtsim/sim/identification.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "wtsim/io/atomic_file.hpp"

namespace wtsim::sim {
namespace {

nlohmann::json finite_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

}  // namespace

nlohmann::json identify_json(const ident::Result& r, const std::string& run, int k0_min,
                             double torque_quantum_nm, const std::string& covariance) {
  nlohmann::json j;
  j["run"] = run;
  if (r.estimate) {
    const ident::Estimate& e = *r.estimate;
    j["k0"] = e.k0;
    j["lambda"] = e.lambda;
    j["inertia_kgm2"] = e.inertia_kgm2;
    j["viscous_friction_nms"] = e.viscous_friction_nms;
    j["lambda_ci"] = {e.lambda_ci.low, e.lambda_ci.high};
    j["inertia_ci"] = {e.inertia_ci.low, e.inertia_ci.high};
    j["friction_ci"] = {e.friction_ci.low, e.friction_ci.high};
    j["k0_margin"] = finite_or_null(e.k0_margin);
    j["residual_rms"] = e.residual_rms;
    j["cycles"] = e.cycles;
    // More than the keys: how the figures came about.
    j["k0_next"] = e.k0_next;
    j["k0_log_likelihood_ratio"] = finite_or_null(e.k0_log_likelihood_ratio);
    nlohmann::json by_k0 = nlohmann::json::object();
    for (std::size_t i = 0; i < e.rms_by_k0.size(); ++i) {
      by_k0[std::to_string(k0_min + static_cast<int>(i))] = finite_or_null(e.rms_by_k0[i]);
    }
    j["residual_rms_by_k0"] = by_k0;
    j["residual_torque_rms_nm"] = e.residual_torque_rms_nm;
    j["lambda_se"] = e.lambda_se;
    j["inertia_se"] = e.inertia_se;
    j["friction_se"] = e.friction_se;
    j["confidence"] = 0.95;
    j["interval"] = "student-t";
    j["covariance"] = covariance;
    if (e.covariance == ident::Covariance::kNeweyWest) j["hac_lag"] = e.hac_lag;
    j["t_quantile"] = e.t_quantile;
    j["period_s"] = e.period_s;
    j["common_rows"] = e.common_rows;
    j["record_cycles"] = e.record_cycles;
    j["condition_number"] = finite_or_null(e.condition_number);
    j["lag_condition_number"] = finite_or_null(e.lag_condition_number);
    j["command_sd_nm"] = e.command_sd_nm;
    j["applied_mismatch_rms_nm"] =
        e.applied_mismatch_rms_nm ? nlohmann::json(*e.applied_mismatch_rms_nm) : nullptr;
    if (e.applied_shift_known) {
      j["applied_shift"] = {{"lambda", e.applied_shift_lambda},
                            {"inertia_kgm2", e.applied_shift_inertia_kgm2},
                            {"viscous_friction_nms", e.applied_shift_friction_nms}};
    }
  }
  j["excluded"] = {{"gaps", r.excluded.gaps},
                   {"held_feedback", r.excluded.held},
                   {"faulted", r.excluded.faulted},
                   {"limited", r.excluded.limited},
                   {"late", r.excluded.late}};
  j["torque_quantum_nm"] = torque_quantum_nm;
  j["determined"] = r.ok();
  if (!r.ok()) {
    j["refused"] = std::string(ident::to_string(r.refusal));
    j["reason"] = r.reason;
  }
  return j;
}

std::string bench_fragment_yaml(const ident::Estimate& e, const std::string& run) {
  // The scenario's ranges: lambda in [0, 1), friction >= 0.
  const double lambda = std::clamp(e.lambda, 0.0, std::nextafter(1.0, 0.0));
  const double friction = std::max(e.viscous_friction_nms, 0.0);
  char buf[2048];
  std::snprintf(buf, sizeof buf,
                "# The bench as identified by wtsim identify from %s (%zu cycles, T = %g s).\n"
                "# k0 = %d (next best k0 = %d fits %.4g times worse in residual RMS)\n"
                "# lambda %.6f, 95 %% interval [%.6f, %.6f]\n"
                "# inertia_kgm2 %.6f, 95 %% interval [%.6f, %.6f]\n"
                "# viscous_friction_nms %.6g, 95 %% interval [%.6g, %.6g]%s\n"
                "# As options: --set bench.delay.k0=%d --set bench.delay.lambda=%.9g "
                "--set bench.inertia_kgm2=%.9g --set bench.viscous_friction_nms=%.9g\n"
                "bench:\n"
                "  delay:\n"
                "    k0: %d\n"
                "    lambda: %.9g\n"
                "  inertia_kgm2: %.9g\n"
                "  viscous_friction_nms: %.9g\n",
                run.c_str(), e.cycles, e.period_s, e.k0, e.k0_next, e.k0_margin, e.lambda,
                e.lambda_ci.low, e.lambda_ci.high, e.inertia_kgm2, e.inertia_ci.low,
                e.inertia_ci.high, e.viscous_friction_nms, e.friction_ci.low, e.friction_ci.high,
                e.viscous_friction_nms < 0.0 ? " (written as 0: friction is not negative)" : "",
                e.k0, lambda, e.inertia_kgm2, friction, e.k0, lambda, e.inertia_kgm2, friction);
  return buf;
}

void write_identification(const ident::Result& r, const std::string& run, int k0_min,
                          const std::string& json_path, const std::string& fragment_path) {
  if (!json_path.empty()) {
    io::write_file_atomically(json_path,
                              identify_json(r, run, k0_min, 0.0, "newey-west").dump(2) + "\n");
  }
  if (!fragment_path.empty() && r.ok()) {
    io::write_file_atomically(fragment_path, bench_fragment_yaml(*r.estimate, run));
  }
}

IdentificationSpan identification_span(const control::ControllerConfig& cc) {
  const control::ExcitationConfig& x = cc.excitation;
  IdentificationSpan s;
  s.from_s = x.start_s - (cc.tuning.k0_max + 2) * cc.design.period_s;
  s.to_s = x.latest_end_s();
  s.tolerance_s = 1e-6 * cc.design.period_s;
  return s;
}

}  // namespace wtsim::sim
