#include "report.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <sstream>
#include <tuple>

namespace wtsim::campaign {
namespace fs = std::filesystem;

namespace {

std::string fmt(double v, int digits = 4) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

// A deviation metric for a report cell: "–" when the run has none (it stopped before its
// metrics window) or the value is undefined.
std::string cell(const sim::Metrics& m, double sim::Deviations::*v) {
  return m.deviations ? fmt((*m.deviations).*v) : "–";
}
std::string cell(const sim::Metrics& m, std::optional<double> sim::Deviations::*v) {
  return m.deviations && ((*m.deviations).*v) ? fmt(*((*m.deviations).*v)) : "–";
}

std::string csv_number(double v) {
  return fmt(v, 12);
}
std::string csv_optional(const std::optional<double>& v) {
  return v ? csv_number(*v) : "";
}

// "completed", "tripped (cause) at t s", "diverged at t s (reason)".
std::string what_happened(const sim::Metrics& m) {
  switch (m.outcome) {
    case sim::Outcome::kTripped:
      return "tripped (" + std::string(control::to_string(m.fault)) + ") at " +
             fmt(m.fault_at_s, 4) + " s";
    case sim::Outcome::kDiverged:
      return "diverged at " + fmt(m.stopped_at_s, 4) + " s (" + m.stop_reason + ")";
    case sim::Outcome::kCompleted:
      break;
  }
  return "completed";
}

// The protective-behaviour table: every run with an expectation, against it.
void protection_table(std::ostringstream& os, const Campaign& c,
                      const std::vector<RunRecord>& rows) {
  std::map<std::string, const Run*> by_id;
  for (const Run& r : c.runs) by_id[r.id] = &r;
  bool any = false;
  for (const RunRecord& r : rows) any = any || by_id.at(r.id)->expect.present;
  if (!any) return;
  os << "## Protective behaviour\n\n";
  os << "What the controller did under each injected fault, against what the campaign file "
        "expects. Deviation metrics are those of the run up to its end (a tripped run's only "
        "until its trip; – when it stopped before its metrics window); counters: cycles on held "
        "feedback, feedback that came after its deadline (late), frames "
        "rejected by the CANopen master, cycles torque-limited, the drives' watchdog trips.\n\n";
  os << "| run | fault injected | expected | controller | as expected | acc. dev. RMS rel. "
        "(aligned) | speed dev. peak aligned (rad/s) | held | late | rejected | limited | drive "
        "watchdog |\n";
  os << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const RunRecord& r : rows) {
    const Run& run = *by_id.at(r.id);
    if (!run.expect.present) continue;
    const sim::Metrics& m = r.metrics;
    std::string why;
    const bool ok = meets(run.expect, m, &why);
    std::string expected(sim::to_string(run.expect.outcome));
    if (run.expect.fault != control::FaultCause::kNone) {
      expected += " (" + std::string(control::to_string(run.expect.fault)) + ")";
    }
    if (run.expect.fault_min_s > -1e299) {
      expected +=
          " in [" + fmt(run.expect.fault_min_s) + ", " + fmt(run.expect.fault_max_s) + "] s";
    }
    os << "| " << run.id << " | " << (run.description.empty() ? "–" : run.description) << " | "
       << expected << " | " << what_happened(m) << " | " << (ok ? "yes" : "**NO**: " + why) << " | "
       << cell(m, &sim::Deviations::acc_dev_rms_rel) << " | "
       << cell(m, &sim::Deviations::speed_dev_peak_radps) << " | " << m.feedback_held << " | "
       << m.feedback_late << " | " << m.frames_rejected << " | " << m.limited_cycles << " | "
       << m.watchdog_trips << " |\n";
  }
  os << "\n";
}

bool has_tuning(const std::vector<const RunRecord*>& rows) {
  return std::any_of(rows.begin(), rows.end(),
                     [](const RunRecord* r) { return r->metrics.tuning.has_value(); });
}
std::vector<const RunRecord*> pointers(const std::vector<RunRecord>& rows) {
  std::vector<const RunRecord*> p;
  p.reserve(rows.size());
  for (const RunRecord& r : rows) p.push_back(&r);
  return p;
}

std::string triple(int k0, double lambda, double inertia_kgm2) {
  return "(" + std::to_string(k0) + ", " + fmt(lambda) + ", " + fmt(inertia_kgm2) + ")";
}
std::string plant_cell(const RunRecord& r) {
  return r.plant ? triple(r.plant->k0, r.plant->lambda, r.plant->inertia_kgm2) : "–";
}
// A refusal before any estimate (too short, saturated, ...) leaves it zero.
bool has_estimate(const sim::EstimateRecord& e) {
  return e.inertia_kgm2 > 0.0;
}
// The identified plant; "rec." marks the loop's recursive estimate, a refusal its name.
std::string identified_cell(const RunRecord& r) {
  const sim::EstimateRecord* e = identified(r);
  if (!e) return "–";
  std::string s = has_estimate(*e) ? triple(e->k0, e->lambda, e->inertia_kgm2) : "–";
  if (e->source == "recursive") s += " rec.";
  if (!e->determined) s += " (" + e->refusal + ")";
  return s;
}
std::string used_cell(const RunRecord& r) {
  if (!r.metrics.tuning) return "–";
  const sim::DesignRecord& d = r.metrics.tuning->used;
  return "(" + std::to_string(d.k0) + ", " + fmt(d.lambda) + ", " + fmt(d.inertia_kgm2) + ", " +
         fmt(d.multiple) + ")";
}
// The aligned relative acceleration deviation, when the run has one.
std::optional<double> deviation(const RunRecord& r) {
  const sim::Metrics& m = r.metrics;
  if (!m.stable() || !m.deviations) return std::nullopt;
  return m.deviations->acc_dev_rms_rel;
}

// Per plant, the deviation under each design against the matched design's (the runs with
// tuning: compensation.design or an identification window).
void design_table(std::ostringstream& os, const std::vector<RunRecord>& rows) {
  static const char* const kDesigns[] = {"configured", "identified", "tracking", "matched"};
  using Key = std::tuple<int, double, double>;  // the plant
  std::map<Key, std::map<std::string, const RunRecord*>> by_plant;
  std::vector<std::string> shadowed;
  for (const RunRecord& r : rows) {
    if (!r.metrics.tuning || !r.plant) continue;
    auto& slot = by_plant[Key{r.plant->k0, r.plant->lambda, r.plant->inertia_kgm2}];
    const std::string label = design_label(r);
    if (slot.count(label)) {
      shadowed.push_back(r.id);
    } else {
      slot[label] = &r;
    }
  }
  if (by_plant.empty()) return;
  os << "## Design against the plant\n\n";
  os << "Per plant (k0, λ0, J_s): the aligned acceleration deviation RMS (relative) under the "
        "configured design, the identified one (the identification window's estimate, then "
        "fixed), the tracking one (redesigned as the loop's recursive estimate moves) and the "
        "matched one (configured with the plant's true values), and each over the matched. "
        "Identified: the batch estimate over the identification window of the identified run "
        "(else the tracking run's); – where a run has no score.\n\n";
  os << "| plant (k0, λ0, J_s) | identified (k0, λ0, J_s) | configured | identified | tracking "
        "| matched | configured / matched | identified / matched | tracking / matched |\n";
  os << "|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& [key, runs] : by_plant) {
    const auto find = [&runs = runs](const char* d) -> const RunRecord* {
      const auto it = runs.find(d);
      return it == runs.end() ? nullptr : it->second;
    };
    const RunRecord* any = runs.begin()->second;
    const RunRecord* ident = find("identified") ? find("identified") : find("tracking");
    os << "| " << plant_cell(*any) << " | " << (ident ? identified_cell(*ident) : "–");
    for (const char* d : kDesigns) {
      const RunRecord* r = find(d);
      if (!r) {
        os << " | –";
      } else if (const auto v = deviation(*r)) {
        os << " | " << fmt(*v);
      } else {
        os << " | " << what_happened(r->metrics);
      }
    }
    const RunRecord* matched = find("matched");
    const std::optional<double> ref = matched ? deviation(*matched) : std::nullopt;
    for (int i = 0; i < 3; ++i) {
      const RunRecord* r = find(kDesigns[i]);
      const std::optional<double> v = r ? deviation(*r) : std::nullopt;
      os << " | " << (v && ref && *ref > 0.0 ? fmt(*v / *ref, 3) + "×" : "–");
    }
    os << " |\n";
  }
  if (!shadowed.empty()) {
    os << "\nNot in the table (another run has the same plant and design): ";
    for (std::size_t i = 0; i < shadowed.size(); ++i) os << (i ? ", " : "") << shadowed[i];
    os << ".\n";
  }
  os << "\n";
}

bool has_realtime(const std::vector<RunRecord>& rows) {
  return std::any_of(rows.begin(), rows.end(), [](const RunRecord& r) { return r.realtime; });
}

// The real-time runs: the loop's figures from wtsim-controller's summary, the prediction error
// against the offline bench and whether it is within the campaign's tolerance.
void realtime_table(std::ostream& os, const Campaign& c, const std::vector<RunRecord>& rows) {
  if (!has_realtime(rows)) return;
  std::map<std::string, const Run*> runs;
  for (const Run& r : c.runs) runs[r.id] = &r;
  os << "## On the real-time pair\n\n";
  os << "Each run on wtsim-controller (and a fresh wtsim-emulator with --emulator), its metrics "
        "computed from its telemetry as offline. Prediction error: the RMS and the peak of the "
        "real speed minus the offline bench's for the same scenario, over the metrics window. "
        "Wake-up latency and SYNC-to-command are the controller's; bus errors are send errors, "
        "error frames, bus-off and receive overflows.\n\n";
  os << "| run | interface | controller | wall (s) / duration (s) | wake-up p50 / p99 / max (µs) "
        "| SYNC-to-command p99 (µs) | overruns | feedback missing | bus errors | prediction "
        "error RMS / peak (rad/s) | within tolerance |\n";
  os << "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const RunRecord& r : rows) {
    if (!r.realtime) continue;
    const RealtimeRecord& t = *r.realtime;
    const auto it = runs.find(r.id);
    std::string within = "–";
    if (it != runs.end() && it->second->expect.prediction_error_radps) {
      within = meets_prediction(it->second->expect, r, nullptr)
                   ? "yes (≤ " + fmt(*it->second->expect.prediction_error_radps) + ")"
                   : "**no** (> " + fmt(*it->second->expect.prediction_error_radps) + ")";
    }
    os << "| " << r.id << " | " << t.interface << (t.emulator ? " (emulator)" : "") << " | "
       << what_happened(r.metrics) << " | " << fmt(r.wall_s, 3) << " / " << fmt(r.duration_s, 3)
       << " | " << fmt(t.wakeup_p50_us, 3) << " / " << fmt(t.wakeup_p99_us, 3) << " / "
       << fmt(t.wakeup_max_us, 3) << " | " << fmt(t.sync_to_command_p99_us, 3) << " | "
       << t.overruns << " | " << t.feedback_missing << " | " << t.bus_errors << " | "
       << (t.prediction_rms_radps
               ? fmt(*t.prediction_rms_radps) + " / " + fmt(t.prediction_peak_radps.value_or(0.0))
               : "– (" + t.prediction_missing + ")")
       << " | " << within << " |\n";
  }
  os << "\n";
}

}  // namespace

std::string summary_csv(const std::vector<RunRecord>& rows) {
  std::ostringstream os;
  const bool tuned = has_tuning(pointers(rows));
  os << "id,group,strategy,multiple,k0,lambda,";
  if (tuned) {
    os << "inertia_kgm2,plant_k0,plant_lambda,plant_inertia_kgm2,design,ident_source,"
          "ident_refusal,ident_k0,ident_lambda,ident_inertia_kgm2,used_k0,used_lambda,"
          "used_inertia_kgm2,used_multiple,redesigns,";
  }
  os << "input,duration_s,stable,diverged_at_s,outcome,fault,fault_at_s";
  for (const sim::DeviationField& f : sim::deviation_fields()) os << ',' << f.key;
  os << ",wall_s";
  const bool rt = has_realtime(rows);
  if (rt) {
    os << ",wakeup_p50_us,wakeup_p99_us,wakeup_max_us,sync_to_command_p99_us,overruns,"
          "feedback_missing,bus_errors,prediction_rms_radps,prediction_peak_radps";
  }
  os << '\n';
  for (const RunRecord& r : rows) {
    const sim::Metrics& m = r.metrics;
    const bool faulted = m.fault != control::FaultCause::kNone;
    os << r.id << ',' << r.group << ',' << r.strategy << ',' << csv_number(r.multiple) << ','
       << r.k0 << ',' << csv_number(r.lambda) << ',';
    if (tuned) {
      os << csv_number(r.inertia_kgm2) << ',';
      if (r.plant) {
        os << r.plant->k0 << ',' << csv_number(r.plant->lambda) << ','
           << csv_number(r.plant->inertia_kgm2) << ',';
      } else {
        os << ",,,";
      }
      os << design_label(r) << ',';
      if (const sim::EstimateRecord* e = identified(r)) {
        os << e->source << ',' << e->refusal << ',';
        if (has_estimate(*e)) {
          os << e->k0 << ',' << csv_number(e->lambda) << ',' << csv_number(e->inertia_kgm2) << ',';
        } else {
          os << ",,,";
        }
      } else {
        os << ",,,,,";
      }
      if (m.tuning) {
        const sim::DesignRecord& d = m.tuning->used;
        os << d.k0 << ',' << csv_number(d.lambda) << ',' << csv_number(d.inertia_kgm2) << ','
           << csv_number(d.multiple) << ',' << m.tuning->redesigns << ',';
      } else {
        os << ",,,,,";
      }
    }
    os << r.input << ',' << csv_number(r.duration_s) << ',' << (m.stable() ? "true" : "false")
       << ',' << (m.stable() ? "" : csv_number(m.stopped_at_s)) << ',' << sim::to_string(m.outcome)
       << ',' << (faulted ? control::to_string(m.fault) : "") << ','
       << (faulted ? csv_number(m.fault_at_s) : "");
    for (const sim::DeviationField& f : sim::deviation_fields()) {
      os << ',' << (m.deviations ? csv_optional(f.get(*m.deviations)) : "");
    }
    os << ',' << csv_number(r.wall_s);
    if (rt && r.realtime) {
      const RealtimeRecord& t = *r.realtime;
      os << ',' << csv_number(t.wakeup_p50_us) << ',' << csv_number(t.wakeup_p99_us) << ','
         << csv_number(t.wakeup_max_us) << ',' << csv_number(t.sync_to_command_p99_us) << ','
         << t.overruns << ',' << t.feedback_missing << ',' << t.bus_errors << ','
         << (t.prediction_rms_radps ? csv_number(*t.prediction_rms_radps) : "") << ','
         << (t.prediction_peak_radps ? csv_number(*t.prediction_peak_radps) : "");
    } else if (rt) {
      os << ",,,,,,,,,";
    }
    os << '\n';
  }
  return os.str();
}

std::string report_md(const Campaign& c, const std::vector<RunRecord>& rows, std::size_t missing,
                      const fs::path& out) {
  std::ostringstream os;
  os << "# Campaign " << c.name << "\n\n";
  os << "Base scenario `" << c.base << "`; " << rows.size() << " of " << c.runs.size()
     << " runs complete" << (missing ? " (the rest are in other shards or not yet run)" : "")
     << ".\n\n";
  os << "Acceleration deviation RMS is relative to the reference's own acceleration RMS; "
        "*aligned* compares with the real turbine fed the wind delayed by (k0 + lambda0) T "
        "(what eq. 9 promises), *raw* with the undelayed turbine. HF = speed minus its "
        "zero-phase low-pass. – marks a run with no score: one that tripped, diverged or "
        "stopped before its metrics window.\n\n";
  protection_table(os, c, rows);
  realtime_table(os, c, rows);
  design_table(os, rows);
  std::map<std::string, std::vector<const RunRecord*>> by_group;
  std::vector<std::string> order;
  for (const RunRecord& r : rows) {
    if (!by_group.count(r.group)) order.push_back(r.group);
    by_group[r.group].push_back(&r);
  }
  using D = sim::Deviations;
  for (const std::string& g : order) {
    os << "## " << g << "\n\n";
    // A group with tuning: the plant, the design mode, what was identified (the batch estimate
    // of the identification window, else the recursive; "rec."), the design in effect at the end.
    const bool tuned = has_tuning(by_group[g]);
    os << "| run | strategy | M | "
       << (tuned ? "design configured (k0, λ0, J_s)" : "delay (k0, λ0)") << " | "
       << (tuned ? "plant (k0, λ0, J_s) | design | identified (k0, λ0, J_s) | design used (k0, "
                   "λ0, J_s, M) | "
                 : "")
       << "controller | acc. dev. RMS rel. (aligned) | "
          "acc. dev. RMS rel. (raw) | speed dev. RMS aligned (rad/s) | speed dev. RMS raw "
          "(rad/s) | HF speed fluct. RMS (rad/s) | reference HF (rad/s) |\n";
    os << "|---|---|---|---|" << (tuned ? "---|---|---|---|" : "")
       << "---|---|---|---|---|---|---|\n";
    for (const RunRecord* r : by_group[g]) {
      const sim::Metrics& m = r->metrics;
      os << "| " << r->id << " | " << r->strategy << " | " << fmt(r->multiple) << " | ";
      if (tuned) {
        os << triple(r->k0, r->lambda, r->inertia_kgm2) << " | " << plant_cell(*r) << " | "
           << design_label(*r) << " | " << identified_cell(*r) << " | " << used_cell(*r) << " | ";
      } else {
        os << "(" << r->k0 << ", " << fmt(r->lambda) << ") | ";
      }
      os << what_happened(m);
      if (m.stable() && m.deviations) {
        os << " | " << cell(m, &D::acc_dev_rms_rel) << " | " << cell(m, &D::acc_dev_rms_rel_raw)
           << " | " << cell(m, &D::speed_dev_rms_radps) << " | "
           << cell(m, &D::speed_dev_rms_radps_raw) << " | " << cell(m, &D::hf_speed_fluct_rms_radps)
           << " | " << cell(m, &D::ref_hf_speed_fluct_rms_radps_raw) << " |\n";
      } else {
        os << " | – | – | – | – | – | – |\n";
      }
    }
    // Corrector against suppressor at the same other parameters.
    std::map<std::string, std::pair<double, double>> pairs;  // key -> (corrector, suppressor)
    for (const RunRecord* r : by_group[g]) {
      const sim::Metrics& m = r->metrics;
      if (!m.stable() || !m.deviations || !m.deviations->acc_dev_rms_rel) continue;
      std::string key;
      for (const auto& [k, v] : r->params) {
        if (k != "compensation.strategy") key += k + "=" + v + " ";
      }
      const double v = *m.deviations->acc_dev_rms_rel;
      if (r->strategy == "corrector") pairs[key].first = v;
      if (r->strategy == "suppressor") pairs[key].second = v;
    }
    bool header = false;
    for (const auto& [k, p] : pairs) {
      if (p.first > 0 && p.second > 0) {
        if (!header) {
          os << "\nCorrector over suppressor, aligned acceleration deviation:\n\n";
          header = true;
        }
        os << "- " << (k.empty() ? "(all)" : k) << ": " << fmt(p.first / p.second, 3) << "×\n";
      }
    }
    os << "\n";
  }
  if (fs::exists(out / "figures")) {
    os << "## Figures\n\n";
    std::vector<std::string> figs;
    for (const auto& e : fs::directory_iterator(out / "figures")) {
      if (e.path().extension() == ".png") figs.push_back(e.path().filename().string());
    }
    std::sort(figs.begin(), figs.end());
    for (const auto& f : figs) os << "![" << f << "](figures/" << f << ")\n\n";
  }
  return os.str();
}

}  // namespace wtsim::campaign
