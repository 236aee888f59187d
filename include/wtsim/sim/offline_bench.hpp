#pragma once
// The offline bench: a virtual clock runs the controller core and the emulator core over the
// in-process bus at the cycle timing of the theory note, with the real turbine alongside.
//
//   t_k: controller sends SYNC -> emulator samples omega(t_k), replies with feedback
//        controller computes u_k and sends the command -> emulator applies it at
//        t_k + (k0 + lambda0) T and holds it; the shaft is integrated in sub-steps.
//
// References: raw (undelayed) and delay-aligned. With the wind input these are the
// continuous turbine J_t fed the wind v(t) and v(t - d); with the linear torque_sine input they
// are the inertia J_t fed the sampled Delta T_k through a hold without, and with, the delay d
// (the latter is P/J_t, eq. 9).

#include <string>
#include <vector>

#include "wtsim/config/scenario.hpp"
#include "wtsim/sim/metrics.hpp"

namespace wtsim::sim {

struct Telemetry {
  // One entry per cycle.
  std::vector<control::ControlRecord> records;
  std::vector<double> ref_speed, ref_accel, ref_aligned_speed, ref_aligned_accel;
};

struct RunResult {
  Telemetry telemetry;
  Metrics metrics;
  double initial_speed_radps = 0.0;
};

// Throws std::runtime_error on a scenario that cannot be built (e.g. a wind file too short).
RunResult run_offline(const config::Scenario& s);

// For a process that does run after run (wtsim simulate/campaign, the benchmark): glibc's
// malloc keeps what a run frees for the next, instead of returning it to the kernel and taking
// page faults again (measured: a third of a 300 s run's wall time). Call once, before the runs.
void keep_freed_memory_between_runs();

// The columns of one cycle's control record, time first, units in the names: the first columns
// of every telemetry CSV, offline and real time.
const char* control_record_csv_header();
// Appends one record's columns (no newline); returns the characters written.
int format_control_record(const control::ControlRecord& r, char* buf, std::size_t size);

// The offline telemetry CSV: the control record, then the references.
std::string telemetry_csv_header();
std::string telemetry_csv(const Telemetry& t);

}  // namespace wtsim::sim
