#pragma once
// The offline bench: a virtual clock runs the controller core and the emulator core over the
// in-process bus at the cycle timing of the theory note, with the real turbine alongside.
//
//   t_k: controller sends SYNC -> emulator samples omega(t_k), replies with feedback
//        controller computes u_k and sends the command -> emulator applies it at
//        t_k + (k0 + lambda0) T and holds it; the shaft is integrated in sub-steps.
//
// On the CANopen bus the start-up (boot-up, SDO configuration, NMT start, the 402 walk to
// Operation enabled) runs first, in virtual time before t = 0 with the shaft waiting; the drives
// then make no torque until the first command takes effect (CiA 402: torque only from Operation
// enabled on). On the ideal bus the drive holds the steady state's command from before t = 0.
//
// References: raw (undelayed) and delay-aligned. With the wind input these are the
// continuous turbine J_t fed the wind v(t) and v(t - d); with the linear torque_sine input they
// are the inertia J_t fed the sampled Delta T_k through a hold without, and with, the delay d
// (the latter is P/J_t, eq. 9).

#include <iosfwd>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "wtsim/bench/bus_config.hpp"
#include "wtsim/control/controller_core.hpp"
#include "wtsim/emulator/emulator_core.hpp"
#include "wtsim/ident/identify.hpp"
#include "wtsim/model/delay_schedule.hpp"
#include "wtsim/model/reference_turbine.hpp"
#include "wtsim/model/turbine.hpp"
#include "wtsim/model/wind.hpp"
#include "wtsim/sim/metrics.hpp"

namespace wtsim::sim {

// Everything the offline bench needs, as plain values (config::Scenario is one, read from YAML;
// its defaults are these).
struct BenchConfig {
  double duration_s = 60.0;
  control::ControllerConfig controller;  // design (bench + multiple), strategy, input, protection
  // The start speed; default: the turbine's steady state at the first wind sample (the MPPT
  // speed; with a controller, where its torque balances the rotor's), 0 for torque_sine.
  std::optional<double> initial_speed_radps;
  model::TurbineParams turbine;  // the wind input only
  model::WindConfig wind;
  // The emulated drive and shaft as they are (inertia, friction, delay: the design's unless a
  // mismatch is studied), its watchdog, limits and injected faults. The bench sets its period
  // and initial state (emulator_config).
  emulator::EmulatorConfig emulator;
  double reference_step_s = 0.01;  // RK4 step of the real turbine
  double settle_s = 5.0;           // skipped before the metrics
  double hf_cutoff_hz = 1.0;
  double divergence_speed_radps = 1000.0;
  // true: the bus is CANopen, every cycle through the controller's master and the emulated CiA
  // 402 drives (the wire's quantisation, per-thousand torque and the velocity unit, included);
  // false: the ideal bus, the core's messages as they are (the algorithm alone).
  bool canopen_bus = true;
  bench::BusConfig can;
  // How a CANopen run begins (bench.start): at_rest, as a bench does (the shaft at
  // power_up_speed_radps, the master's spin-up to the start speed, the run from its switch to
  // CST), or at_speed, the paper's idealised start (the shaft waits at the start speed until
  // t = 0; the paper's figures and the exactness tests). The ideal bus always starts at speed.
  enum class Start : std::uint8_t { kAtRest, kAtSpeed };
  Start start = Start::kAtRest;
  double power_up_speed_radps = 0.0;  // emulator.initial_speed_radps: the shaft at power-up
};

// The operating point a run starts from: its speed, the unbalanced torque there, and the net
// command of the compensated loop's steady state under it (Strategy::steady_state: Delta T/M for
// the compensating strategies), which the drive holds before the first command takes effect.
struct OperatingPoint {
  double speed_radps = 0.0;
  double delta_torque_nm = 0.0;
  double command_nm = 0.0;
  double generator_nm = 0.0;  // the generator law's torque there (0 for torque_sine)
};
OperatingPoint initial_operating_point(const BenchConfig& b);
// b's run begins from rest (a CANopen bench with bench.start: at_rest).
bool starts_at_rest(const BenchConfig& b);
// The operating point the references of b's run start from: initial_operating_point(b), or, from
// rest, the same at the run's first measured speed (where the spin-up left the shaft). One rule
// for the offline bench, a recorded run and the live page.
OperatingPoint reference_start(const BenchConfig& b, double first_speed_radps);
// The bus of b's run (b.can), with the drive motor's spin-up to op's speed when spin_up: the
// offline bench's from rest (starts_at_rest), the real-time controller's always (its shaft is
// wherever the drive has it).
bench::BusConfig bus_config(const BenchConfig& b, const OperatingPoint& op, bool spin_up);
// The emulator's configuration for b, starting at op: shaft speed and held net torque.
emulator::EmulatorConfig emulator_config(const BenchConfig& b, const OperatingPoint& op);

struct Telemetry {
  // One entry per cycle.
  std::vector<control::ControlRecord> records;
  std::vector<double> ref_speed, ref_accel, ref_aligned_speed, ref_aligned_accel;
};

struct RunResult {
  Telemetry telemetry;
  Metrics metrics;
  double initial_speed_radps = 0.0;
  // The batch identification of the identification window (identify_window), when there is one.
  std::optional<ident::Result> identification;
  // What the run's owner should say (once): the emulated drives' writes taken without effect
  // (bench::emulation_notes).
  std::vector<std::string> warnings;
  // From rest: the spin-up's figures (canopen::Master::speed_report at t = 0).
  std::optional<canopen::SpeedReport> spin_up;
};

// Throws std::runtime_error on a scenario that cannot be built (e.g. a wind file too short).
RunResult run_offline(const BenchConfig& s);

// The real turbine beside a run, cycle by cycle: raw, and delay-aligned by the plant's delay
// (its schedule, with plant.delay_change). The wind input: the continuous turbine J_t fed the
// wind v(t) and v(t - d(t)); torque_sine: J_t fed the recorded Delta T_k through a hold, without
// and with the delay. The same for the offline bench and a recorded run (recorded_run).
class References {
 public:
  // turbine and wind (the wind input) must outlive it.
  References(const BenchConfig& s, const OperatingPoint& op, const model::Turbine* turbine,
             const model::Wind* wind);
  void reserve(Telemetry& tel, std::size_t cycles) const;
  // The references at rec.time_s into tel (not the record itself); cycles in time order.
  void add(const control::ControlRecord& rec, Telemetry& tel);

 private:
  double period_;
  model::DelaySchedule delay_;
  // A DISCON turbine's: a library of its own for each reference turbine (before them: they use it).
  std::unique_ptr<model::TurbineController> raw_control_, aligned_control_;
  std::optional<model::ReferenceTurbine> raw_, aligned_;
  std::optional<model::ContinuousPlant> lin_raw_, lin_aligned_;
  double prev_raw_, prev_aligned_;
};

// The deviations of tel's records from its references over the metrics window, over base.
Metrics deviation_metrics(const BenchConfig& s, const Telemetry& tel, Metrics base = {});
// A run recorded elsewhere (wtsim-controller --telemetry): its references computed from the
// scenario's wind as offline, its deviations by the same metrics, the fault and the counters
// the records show (held feedback, limited cycles). The outcome is the caller's to set.
RunResult recorded_run(const BenchConfig& s, std::vector<control::ControlRecord> records);

// The batch identification (ident::identify, as `wtsim identify` on the telemetry) of a run's
// identification window: the records from the k0_max + 2 cycles before its start (the taps'
// history) to its last excited cycle (an extendable window's end is the run's: records before
// start_s + duration_s when none is flagged excited), over the self-tuning's k0 range and with
// its min_rows.
ident::Result identify_window(std::span<const control::ControlRecord> records,
                              const control::ControllerConfig& cc);
// The run's design and estimates (batch: identify_window's result, when there is a window): none
// for a configured design without an identification window. The same offline and in real time
// (wtsim-controller's summary).
std::optional<Tuning> tuning_record(const control::ControllerCore& core,
                                    const ident::Result* batch);
// The metrics window's first sample: after settle_s, and after the identification window (its
// latest end, an extendable one's included: the window is known before the run) and the
// switch's ramp (the excitation is not the turbine's).
std::size_t metrics_settle_samples(const BenchConfig& s);

// For a process that does run after run (wtsim simulate/campaign, the benchmark): glibc's
// malloc keeps what a run frees for the next, instead of returning it to the kernel and taking
// page faults again (measured: a third of a 300 s run's wall time). Call once, before the runs.
void keep_freed_memory_between_runs();

// The offline telemetry CSV: the control record, then the references.
std::string telemetry_csv_header();
std::string telemetry_csv(const Telemetry& t);
// The inverse, and the reader of wtsim-controller's --telemetry CSV too: the control record's
// columns first (the header's, in order), then either the references (telemetry_csv_header's
// names: the offline bench's, read into t's reference vectors) or other columns (the real-time
// figures: ignored; the references are then empty). Throws std::runtime_error "name:line: ..."
// on a header or a line it cannot read.
Telemetry parse_telemetry_csv(std::istream& in, const std::string& name);

}  // namespace wtsim::sim
