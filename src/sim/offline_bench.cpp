#include "wtsim/sim/offline_bench.hpp"

#include <malloc.h>

#include <algorithm>

#include <cmath>
#include <cstdio>
#include <istream>
#include <limits>
#include <numbers>
#include <optional>
#include <utility>

#include <stdexcept>

#include "wtsim/bench/controller_node.hpp"
#include "wtsim/bench/emulator_node.hpp"
#include "wtsim/can/corrupting_transport.hpp"
#include "wtsim/can/in_process_bus.hpp"
#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/control/telemetry.hpp"
#include "wtsim/discon/discon.hpp"
#include "wtsim/emulator/emulator_core.hpp"
#include "wtsim/model/reference_turbine.hpp"
#include "wtsim/model/turbine_control.hpp"
#include "wtsim/sim/identification.hpp"

namespace wtsim::sim {

bool starts_at_rest(const BenchConfig& b) {
  return b.canopen_bus && b.start == BenchConfig::Start::kAtRest;
}

OperatingPoint reference_start(const BenchConfig& b, double first_speed_radps) {
  if (!starts_at_rest(b)) return initial_operating_point(b);
  BenchConfig at_t0 = b;
  at_t0.initial_speed_radps = first_speed_radps;
  return initial_operating_point(at_t0);
}

bench::BusConfig bus_config(const BenchConfig& b, const OperatingPoint& op, bool spin_up) {
  bench::BusConfig c = b.can;
  c.speed.spin_up = spin_up;
  c.speed.target_radps = op.speed_radps;
  return c;
}

OperatingPoint initial_operating_point(const BenchConfig& b) {
  const control::ControllerConfig& cc = b.controller;
  OperatingPoint op;
  if (cc.input == control::ControllerConfig::Input::kWind) {
    const model::Turbine turbine(b.turbine);
    const model::Wind wind = model::Wind::build(b.wind, b.duration_s);
    const double v0 = wind.speed(0.0);
    if (turbine.params().controlled()) {
      // The turbine's controller's steady state at the first wind, started as the core starts
      // it (ControllerCore::reset): the pitch there, its law's torque at the start speed.
      const model::TurbineSteadyState ss = model::steady_state(turbine, v0);
      op.speed_radps = b.initial_speed_radps.value_or(ss.speed_radps);
      const std::unique_ptr<model::TurbineController> library =
          discon::make_controller(b.turbine, "start");
      model::TurbineControl control(turbine, library.get());
      if (!control.start(0.0, cc.design.period_s, op.speed_radps, v0, ss.pitch_deg,
                         ss.generator_torque_nm)) {
        throw std::runtime_error("the turbine's controller failed at initialisation: " +
                                 std::string(control.message()));
      }
      op.generator_nm = turbine.bench_torque(control.torque_demand_nm());
      op.delta_torque_nm =
          turbine.aero_torque_bench(v0, op.speed_radps, control.pitch_deg()) - op.generator_nm;
    } else {
      op.speed_radps = b.initial_speed_radps.value_or(turbine.optimal_shaft_speed(v0));
      op.delta_torque_nm = turbine.delta_torque(v0, op.speed_radps, 0.0);
      op.generator_nm = turbine.generator_torque_bench(op.speed_radps, 0.0);
    }
  } else {
    op.speed_radps = b.initial_speed_radps.value_or(0.0);
    op.delta_torque_nm = cc.sine_offset_nm;  // Delta T(0)
  }
  op.command_nm =
      control::Strategy(cc.strategy, cc.design).steady_state(op.delta_torque_nm).command_nm;
  return op;
}

emulator::EmulatorConfig emulator_config(const BenchConfig& b, const OperatingPoint& op) {
  emulator::EmulatorConfig e = b.emulator;
  e.period_s = b.controller.design.period_s;
  // A CANopen bench that starts at rest powers up with its shaft at power_up_speed_radps.
  e.initial_speed_radps = starts_at_rest(b) ? b.power_up_speed_radps : op.speed_radps;
  // The ideal bus: the steady state's command held before t = 0 (net u: the drive u + T_g against
  // the generator's T_g when there is one). CANopen: no torque before the drives are enabled and
  // their first target takes effect (a measured generator's own controller brakes from the
  // start).
  const bool generator = b.can.generator_mode != bench::GeneratorMode::kNone;
  e.initial_torque_nm = b.canopen_bus ? 0.0 : op.command_nm + (generator ? op.generator_nm : 0.0);
  e.initial_generator_torque_nm = b.canopen_bus || !generator ? 0.0 : op.generator_nm;
  return e;
}

namespace {

double generator_law(const void* turbine, double speed_radps, double t) {
  return static_cast<const model::Turbine*>(turbine)->generator_torque_bench(speed_radps, t);
}

// One cycle's conversation. The ideal bus: the core's messages as they are, with the CANopen
// bus's timing (a command computed at t_k is actuated at t_{k+1}, EmulatorCore::on_actuated).
class IdealBus {
 public:
  IdealBus(control::ControllerCore& core, emulator::EmulatorCore& emu, bench::GeneratorMode mode,
           const model::Turbine* turbine)
      : core_(core), emu_(emu), mode_(mode), turbine_(turbine) {}
  void cycle(double t, control::ControlRecord& rec) {
    const std::optional<emulator::ShaftSample> s = emu_.on_sync(t);
    if (mode_ == bench::GeneratorMode::kMeasured) {
      emu_.set_now(emulator::kGenerator, generator_law(turbine_, emu_.speed(), t), t);
    }
    if (have_) {
      const bool on = (cmd_.control & model::kControlEnable) != 0;
      double d = on ? cmd_.drive_torque_nm : 0.0, g = on ? cmd_.generator_torque_nm : 0.0;
      unsigned mask = emulator::kDrive | emulator::kGenerator;
      if (mode_ == bench::GeneratorMode::kNone) {
        d -= g;
        g = 0.0;
      } else if (mode_ == bench::GeneratorMode::kMeasured) {
        mask = emulator::kDrive;
      }
      emu_.on_actuated(d, g, mask, t);
    }
    model::FeedbackMsg fb;
    if (s) {
      fb.speed_radps = s->speed_radps;
      fb.applied_torque_nm = s->drive_torque_nm - s->generator_torque_nm;
      fb.generator_torque_nm = emu_.generator_torque();
      fb.status = model::kStatusEnabled;
    }
    cmd_ = core_.step(fb, s.has_value(), t, rec);
    have_ = true;
  }

 private:
  control::ControllerCore& core_;
  emulator::EmulatorCore& emu_;
  bench::GeneratorMode mode_;
  const model::Turbine* turbine_;
  model::CommandMsg cmd_;
  bool have_ = false;
};

// The CANopen bus: the controller's master and the emulated drives over the in-process frame
// bus, in virtual time (nothing waits: every frame sent is there for the other side at once).
class CanopenBus {
 public:
  CanopenBus(const BenchConfig& s, const OperatingPoint& op, control::ControllerCore& core,
             emulator::EmulatorCore& emu, const model::Turbine* turbine)
      : period_ns_(std::llround(s.controller.design.period_s * 1e9)),
        wire_(frames_.drive(), s.emulator.faults.corrupt_frame_fraction, s.emulator.faults.seed),
        master_(bench::master_config(bus_config(s, op, starts_at_rest(s)))),
        node_(core, master_, frames_.controller(), s.can.generator_mode),
        drive_(bench::emulated_device_config(s.can.drive, s.can.master_node,
                                             s.can.drive_consumer_ms, s.emulator.torque_limit_nm,
                                             s.emulator.inertia_kgm2)) {
    const bench::GeneratorMode mode = s.can.generator_mode;
    if (mode != bench::GeneratorMode::kNone && s.can.emulate_generator) {
      generator_.emplace(bench::emulated_generator_config(s.can, s.emulator.torque_limit_nm,
                                                          s.emulator.inertia_kgm2));
    }
    bench::GeneratorLaw law;
    if (mode == bench::GeneratorMode::kMeasured) law = {&generator_law, turbine};
    emulator_.emplace(emu, drive_, generator_ ? &*generator_ : nullptr, wire_,
                      std::numeric_limits<std::int64_t>::max(), law);
    // From rest: the shaft runs from power-up, as the pair's; at speed it waits for t = 0.
    if (starts_at_rest(s)) emulator_->run_from_power_on();
  }

  // The start-up, from power on to every drive in Operation enabled (and, from rest, through
  // the spin-up to the switch to CST); throws std::runtime_error with the master's error when it
  // fails.
  void start_up() {
    wire_.set_active(false);  // the injected faults act on the run, not on the configuration
    std::int64_t now = 0;
    emulator_->power_on(now);
    drain_controller_side();  // boot-ups before the master listens: NMT reset asks again
    node_.start(now);
    const std::int64_t limit = 600'000'000'000;  // 10 min of virtual time: far beyond timeouts
    while (!master_.failed() && master_.phase() < canopen::MasterPhase::kEnabling && now < limit) {
      exchange(now);
      now += 1'000'000;  // 1 ms
    }
    while (!master_.failed() && !master_.ready() && now < limit) {
      now += period_ns_;
      cycle_frames(now, 0.0, nullptr);
    }
    if (!master_.ready()) {
      throw std::runtime_error(
          "CANopen start-up failed: " +
          (master_.failed() ? canopen::describe(master_.error()) : std::string("no progress")));
    }
    epoch_ = now + period_ns_;
    emulator_->set_epoch(epoch_);
    wire_.set_active(true);
  }

  void cycle(std::size_t k, double t, control::ControlRecord& rec) {
    const std::int64_t now = epoch_ + static_cast<std::int64_t>(k) * period_ns_;
    // Between the cycles, the timers of both sides (heartbeats, their consumers, a drive's stop
    // ramp) at kPollNs steps, as the real-time programs run them between their cycles.
    if (k > 0) {
      for (std::int64_t at = now - period_ns_ + kPollNs; at < now; at += kPollNs) {
        auto clock = [at] { return at; };
        emulator_->pump(at, clock);
        node_.pump(at, clock);
      }
    }
    cycle_frames(now, t, &rec);
  }
  const bench::ControllerNode& node() const { return node_; }
  const bench::EmulatorNode& emulator() const { return *emulator_; }
  const can::CorruptingTransport& wire() const { return wire_; }
  const canopen::Master& master() const { return master_; }
  std::vector<std::string> notes() const {
    std::vector<std::string> out = bench::emulation_notes(drive_);
    if (generator_) {
      for (std::string& n : bench::emulation_notes(*generator_)) out.push_back(std::move(n));
    }
    return out;
  }

 private:
  // rec null: a start-up cycle (torque 0, the core left alone).
  void cycle_frames(std::int64_t now, double t, control::ControlRecord* rec) {
    auto clock = [now] { return now; };
    node_.begin_cycle(now);
    emulator_->pump(now, clock);
    node_.receive(now, clock);
    if (rec != nullptr) {
      node_.finish_cycle(t, *rec, now);
    } else {
      node_.finish_startup_cycle(now);
    }
    emulator_->pump(now, clock);
  }
  void exchange(std::int64_t now) {
    auto clock = [now] { return now; };
    for (int i = 0; i < 4; ++i) {  // request, answer, and the next request
      emulator_->pump(now, clock);
      node_.pump(now, clock);
    }
  }
  void drain_controller_side() {
    can::Frame f;
    std::int64_t rx = 0;
    while (frames_.controller().receive(f, 0, rx) == can::RecvStatus::kMessage) {
    }
  }

  static constexpr std::int64_t kPollNs = 10'000'000;
  std::int64_t period_ns_;
  std::int64_t epoch_ = 0;
  can::InProcessFrameBus frames_;
  can::CorruptingTransport wire_;  // the drives' frames pass the fault injector
  canopen::Master master_;
  bench::ControllerNode node_;
  canopen::DriveDevice drive_;
  std::optional<canopen::DriveDevice> generator_;
  std::optional<bench::EmulatorNode> emulator_;
};

}  // namespace

References::References(const BenchConfig& s, const OperatingPoint& op,
                       const model::Turbine* turbine, const model::Wind* wind)
    : period_(s.controller.design.period_s),
      delay_(emulator::delay_schedule(s.emulator)),
      prev_raw_(op.speed_radps),
      prev_aligned_(op.speed_radps) {
  const double jt = s.controller.design.target_inertia_kgm2();
  const double w0 = op.speed_radps;
  if (s.controller.input == control::ControllerConfig::Input::kWind) {
    if (turbine == nullptr || wind == nullptr) {
      throw std::invalid_argument("the wind input's references need the turbine and the wind");
    }
    raw_control_ = discon::make_controller(turbine->params(), "reference");
    aligned_control_ = discon::make_controller(turbine->params(), "aligned-reference");
    raw_.emplace(*turbine, *wind, jt, model::DelaySchedule{0.0, std::nullopt}, s.reference_step_s,
                 w0, period_, raw_control_.get());
    aligned_.emplace(*turbine, *wind, jt, delay_, s.reference_step_s, w0, period_,
                     aligned_control_.get());
  } else {
    // Delta T held before t = 0 at its value then: the turbine's steady state, as the bench's.
    lin_raw_.emplace(jt, 0.0, period_, w0, op.delta_torque_nm);
    lin_aligned_.emplace(jt, 0.0, period_, w0, op.delta_torque_nm);
  }
}

void References::reserve(Telemetry& tel, std::size_t cycles) const {
  tel.records.reserve(cycles);
  for (auto* v : {&tel.ref_speed, &tel.ref_accel, &tel.ref_aligned_speed, &tel.ref_aligned_accel}) {
    v->reserve(cycles);
  }
}

void References::add(const control::ControlRecord& rec, Telemetry& tel) {
  const double t = rec.time_s;
  double w_raw = 0.0, w_aligned = 0.0;
  if (raw_) {
    raw_->advance_to(t);
    aligned_->advance_to(t);
    w_raw = raw_->speed();
    w_aligned = aligned_->speed();
  } else {
    lin_raw_->advance_to(t);
    lin_aligned_->advance_to(t);
    w_raw = lin_raw_->speed();
    w_aligned = lin_aligned_->speed();
    lin_raw_->schedule(t, rec.delta_torque_nm);
    // With the delay of this cycle; a newer command supersedes, as on the bench.
    const double at = t + delay_.for_cycle(t);
    lin_aligned_->drop_after(at);
    lin_aligned_->schedule(at, rec.delta_torque_nm);
  }
  const bool first = tel.ref_speed.empty();
  tel.ref_speed.push_back(w_raw);
  tel.ref_aligned_speed.push_back(w_aligned);
  tel.ref_accel.push_back(first ? 0.0 : (w_raw - prev_raw_) / period_);
  tel.ref_aligned_accel.push_back(first ? 0.0 : (w_aligned - prev_aligned_) / period_);
  prev_raw_ = w_raw;
  prev_aligned_ = w_aligned;
}

Metrics deviation_metrics(const BenchConfig& s, const Telemetry& tel, Metrics base) {
  std::vector<double> speed, accel;
  speed.reserve(tel.records.size());
  accel.reserve(tel.records.size());
  for (const auto& rec : tel.records) {
    speed.push_back(rec.speed_radps);
    accel.push_back(rec.accel_radps2);
  }
  const MetricInputs in{s.controller.design.period_s,
                        metrics_settle_samples(s),
                        s.hf_cutoff_hz,
                        &speed,
                        &accel,
                        &tel.ref_speed,
                        &tel.ref_accel,
                        &tel.ref_aligned_speed,
                        &tel.ref_aligned_accel};
  Metrics m = compute_metrics(in, std::move(base));
  const bool preview = s.controller.preview == control::ControllerConfig::Preview::kWind;
  m.preview = std::string(control::to_string(s.controller.preview));
  m.reference = preview ? "raw" : "aligned";  // what the run is to be held against
  const std::size_t from = in.settle_samples;
  if (s.controller.input == control::ControllerConfig::Input::kWind && from < tel.records.size()) {
    const model::TurbineParams& p = s.turbine;
    TurbineMeans t;
    for (std::size_t k = from; k < tel.records.size(); ++k) {
      const control::ControlRecord& r = tel.records[k];
      t.wind_mps += r.wind_mps;
      t.rotor_rpm += r.speed_radps / p.gearbox_ratio * 60.0 / (2.0 * std::numbers::pi);
      t.pitch_deg += r.pitch_deg;
      t.power_kw += p.generator_efficiency * r.generator_torque_nm * p.capacity_scale *
                    r.speed_radps / 1000.0;
    }
    const auto n = static_cast<double>(tel.records.size() - from);
    m.turbine = TurbineMeans{t.wind_mps / n, t.rotor_rpm / n, t.pitch_deg / n, t.power_kw / n};
  }
  return m;
}

RunResult recorded_run(const BenchConfig& s, std::vector<control::ControlRecord> records) {
  std::optional<model::Turbine> turbine;
  std::optional<model::Wind> wind;
  if (s.controller.input == control::ControllerConfig::Input::kWind) {
    turbine.emplace(s.turbine);
    wind.emplace(model::Wind::build(s.wind, s.duration_s));
  }
  RunResult r;
  const OperatingPoint op = reference_start(s, records.empty() ? 0.0 : records.front().speed_radps);
  r.initial_speed_radps = op.speed_radps;
  References refs(s, op, turbine ? &*turbine : nullptr, wind ? &*wind : nullptr);
  refs.reserve(r.telemetry, records.size());
  for (const control::ControlRecord& rec : records) refs.add(rec, r.telemetry);
  r.telemetry.records = std::move(records);
  Metrics& m = r.metrics;
  for (const control::ControlRecord& rec : r.telemetry.records) {
    if ((rec.flags & control::kRecordFeedbackHeld) != 0) ++m.feedback_held;
    if ((rec.flags & control::kRecordLimited) != 0) ++m.limited_cycles;
    if (rec.fault != control::FaultCause::kNone && m.fault == control::FaultCause::kNone) {
      m.fault = rec.fault;
      m.fault_at_s = rec.time_s;
    }
  }
  m = deviation_metrics(s, r.telemetry, std::move(m));
  return r;
}

RunResult run_offline(const BenchConfig& s) {
  const control::ControllerConfig& cc = s.controller;
  const model::CompensationDesign& d = cc.design;
  const bool wind_input = cc.input == control::ControllerConfig::Input::kWind;
  const double period = d.period_s;
  const auto cycles = static_cast<std::size_t>(std::floor(s.duration_s / period + 1e-9)) + 1;

  std::optional<model::Turbine> turbine;
  std::optional<model::Wind> wind;
  if (wind_input) {
    turbine.emplace(s.turbine);
    wind.emplace(model::Wind::build(s.wind, s.duration_s));
  }
  const std::unique_ptr<model::TurbineController> turbine_control =
      wind_input ? discon::make_controller(s.turbine, "bench") : nullptr;
  control::ControllerCore controller(cc, turbine ? &*turbine : nullptr, wind ? &*wind : nullptr,
                                     turbine_control.get());

  RunResult r;
  const OperatingPoint op = initial_operating_point(s);
  const double w0 = op.speed_radps;
  r.initial_speed_radps = w0;
  controller.reset(0.0, w0);
  emulator::EmulatorCore emu(emulator_config(s, op));

  // The bus: CANopen, or ideal.
  std::optional<IdealBus> ideal;
  std::optional<CanopenBus> bus;
  if (s.canopen_bus) {
    bus.emplace(s, op, controller, emu, turbine ? &*turbine : nullptr);
    bus->start_up();
  } else {
    ideal.emplace(controller, emu, s.can.generator_mode, turbine ? &*turbine : nullptr);
  }
  if (bus && starts_at_rest(s)) r.spin_up = bus->master().speed_report();

  // From rest the run begins where the spin-up left the shaft (within its tolerance of w0): the
  // references start at the first cycle's measured speed (reference_start).
  std::optional<References> refs;

  Telemetry& tel = r.telemetry;

  for (std::size_t k = 0; k < cycles; ++k) {
    const double t = static_cast<double>(k) * period;
    // One cycle of the conversation, in virtual time: nothing waits, every frame is there.
    control::ControlRecord rec;
    if (bus) {
      bus->cycle(k, t, rec);
    } else {
      ideal->cycle(t, rec);
    }

    if (!refs) {
      const OperatingPoint op0 = reference_start(s, rec.speed_radps);
      r.initial_speed_radps = op0.speed_radps;
      refs.emplace(s, op0, turbine ? &*turbine : nullptr, wind ? &*wind : nullptr);
      refs->reserve(tel, cycles);
    }
    refs->add(rec, tel);
    tel.records.push_back(rec);

    // The controller's protection latched a fault: the run ends once its ramp is over.
    if (controller.faulted() && r.metrics.fault == control::FaultCause::kNone) {
      r.metrics.fault = controller.fault();
      r.metrics.fault_at_s = controller.fault_time();
    }
    if (controller.stopped()) {
      r.metrics.outcome = Outcome::kTripped;
      r.metrics.stopped_at_s = t;
      r.metrics.stop_reason =
          "controller tripped: " + std::string(control::to_string(r.metrics.fault));
      if (r.metrics.fault == control::FaultCause::kTurbineController &&
          controller.turbine_control() != nullptr) {
        r.metrics.stop_reason += " (" + std::string(controller.turbine_control()->message()) + ")";
      }
      break;
    }
    // Divergence the protection did not catch (its speed limits set beyond the bench's): the
    // shaft runs away. (A command the drive will not take is the drive's to refuse: its
    // refusals are counted, and its watchdog trips on a run of them.)
    const char* reason = nullptr;
    if (!std::isfinite(emu.speed()) || std::abs(emu.speed()) > s.divergence_speed_radps) {
      reason = "speed beyond limits.divergence_speed_radps";
    }
    if (reason != nullptr) {
      r.metrics.outcome = Outcome::kDiverged;
      r.metrics.stopped_at_s = t;
      r.metrics.stop_reason = reason;
      break;
    }
  }

  Metrics& m = r.metrics;  // the outcome, so far; the counters and the deviations follow
  const control::ProtectionStats& ps = controller.protection_stats();
  m.feedback_held = ps.feedback_held;
  m.feedback_invalid = ps.feedback_invalid;
  m.limited_cycles = ps.limited_cycles;
  if (bus) {
    const bench::ControllerNodeStats& ns = bus->node().stats();
    m.feedback_late = ns.feedback_late;
    std::uint64_t length_errors = 0;
    for (std::size_t i = 0; i < bus->master().node_count(); ++i) {
      length_errors += bus->master().status(i).tpdo_length_errors;
    }
    m.frames_rejected = ns.frames_rejected + length_errors;
    m.frames_corrupted = bus->wire().corrupted();
    m.commands_refused = ns.drive_limited_cycles;
    m.watchdog_trips = bus->emulator().stats().watchdog_trips;
    r.warnings = bus->notes();
  }
  m = deviation_metrics(s, tel, std::move(m));
  if (cc.excitation.enabled()) r.identification = identify_window(tel.records, cc);
  m.tuning = tuning_record(controller, r.identification ? &*r.identification : nullptr);
  return r;
}

ident::Result identify_window(std::span<const control::ControlRecord> records,
                              const control::ControllerConfig& cc) {
  // The span, up to the window's last excited cycle: an extended window closes when it has
  // its rows (control::SelfTuning), at its latest end otherwise.
  const IdentificationSpan span = identification_span(cc);
  double last = -1.0;
  for (const control::ControlRecord& r : records) {
    if (span.holds(r.time_s) && (r.flags & control::kRecordExcited) != 0) last = r.time_s;
  }
  const double to =
      last >= 0.0 ? last + span.tolerance_s : cc.excitation.end_s() - span.tolerance_s;
  std::vector<ident::CycleSample> samples;
  for (const control::ControlRecord& r : records) {
    if (span.holds(r.time_s) && r.time_s < to) samples.push_back(control::cycle_sample(r));
  }
  ident::IdentifyOptions o;
  o.k0_min = cc.tuning.k0_min;
  o.k0_max = cc.tuning.k0_max;
  o.min_rows = cc.tuning.min_rows;
  o.period_s = cc.design.period_s;
  return ident::identify(samples, o);
}

namespace {

DesignRecord design_record(const model::CompensationDesign& d) {
  return {d.delay_cycles, d.delay_fraction, d.shaft_inertia_kgm2, d.multiple};
}

}  // namespace

std::size_t metrics_settle_samples(const BenchConfig& s) {
  const control::ControllerConfig& cc = s.controller;
  double from = s.settle_s;
  if (cc.excitation.enabled()) {
    from = std::max(from, cc.excitation.latest_end_s() + cc.tuning.switch_ramp_s);
  }
  return static_cast<std::size_t>(from / cc.design.period_s);
}

std::optional<Tuning> tuning_record(const control::ControllerCore& core,
                                    const ident::Result* batch) {
  const control::ControllerConfig& cc = core.config();
  const control::SelfTuning& st = core.tuning();
  const bool window = cc.excitation.enabled();
  if (cc.tuning.mode == control::DesignMode::kConfigured && !window) return std::nullopt;
  Tuning t;
  t.mode = std::string(control::to_string(cc.tuning.mode));
  t.configured = design_record(cc.design);
  t.used = design_record(st.design());
  const control::SelfTuningStats& ss = st.stats();
  if (ss.window_end_s >= 0.0) t.window_end_s = ss.window_end_s;
  t.redesigns = ss.redesigns;
  for (std::uint32_t i = 0; i < std::min<std::uint32_t>(ss.redesigns, ss.kMaxLogged); ++i) {
    t.redesigned_at_s.push_back(ss.log[i].time_s);
  }
  if (cc.tuning.mode != control::DesignMode::kConfigured) {
    const bool identified = cc.tuning.mode == control::DesignMode::kIdentified;
    const ident::RecursiveEstimate& e = identified ? ss.identification : ss.last;
    // identified: why the window's estimate was not applied (none before the window's end);
    // tracking: why its latest was not, the estimate not determined also between decisions.
    control::TuningRefusal why = identified ? ss.identification_refusal : ss.last_refusal;
    if (!identified && why == control::TuningRefusal::kNone) why = st.refusal(e);
    EstimateRecord& r = t.estimate.emplace();
    r.source = "recursive";
    r.determined = st.determined(e);
    r.refusal = std::string(control::to_string(why));
    r.reason = st.refusal_text(why, e);
    if (identified && !ss.identification_done) {
      r.reason = "the run ended before the identification window's end";
    }
    r.rows = e.rows;
    r.rows_left_out = e.excluded.total();
    r.k0 = e.k0;
    r.lambda = e.lambda;
    r.inertia_kgm2 = e.inertia_kgm2;
    r.viscous_friction_nms = e.viscous_friction_nms;
    r.lambda_half_width = e.lambda_half_width;
    r.inertia_half_width = e.inertia_half_width;
  }
  if (batch != nullptr) {
    const ident::Result& b = *batch;
    EstimateRecord& r = t.identification.emplace();
    r.source = "batch";
    r.determined = b.ok();
    r.refusal = std::string(ident::to_string(b.refusal));
    r.reason = b.reason;
    r.rows_left_out = b.excluded.total();
    if (b.estimate) {
      const ident::Estimate& e = *b.estimate;
      r.rows = e.cycles;
      r.k0 = e.k0;
      r.lambda = e.lambda;
      r.inertia_kgm2 = e.inertia_kgm2;
      r.viscous_friction_nms = e.viscous_friction_nms;
      r.lambda_half_width = (e.lambda_ci.high - e.lambda_ci.low) / 2.0;
      r.inertia_half_width = (e.inertia_ci.high - e.inertia_ci.low) / 2.0;
    }
  }
  return t;
}

void keep_freed_memory_between_runs() {
  mallopt(M_TRIM_THRESHOLD, 512 << 20);  // keep up to 512 MiB of freed memory
  mallopt(M_MMAP_THRESHOLD, 32 << 20);   // the largest allowed: a run's buffers stay on the heap
}

std::string telemetry_csv_header() {
  return std::string(control::control_record_csv_header()) +
         ",ref_speed_radps,ref_accel_radps2,ref_aligned_speed_radps,ref_aligned_accel_radps2\n";
}

std::string telemetry_csv(const Telemetry& t) {
  std::string out = telemetry_csv_header();
  out.reserve(out.size() + t.records.size() * 200);
  char buf[512];
  for (std::size_t k = 0; k < t.records.size(); ++k) {
    int n = control::format_control_record(t.records[k], buf, sizeof buf);
    n += std::snprintf(buf + n, sizeof buf - static_cast<std::size_t>(n),
                       ",%.12g,%.9g,%.12g,%.9g\n", t.ref_speed[k], t.ref_accel[k],
                       t.ref_aligned_speed[k], t.ref_aligned_accel[k]);
    out.append(buf, static_cast<std::size_t>(n));
  }
  return out;
}

Telemetry parse_telemetry_csv(std::istream& in, const std::string& name) {
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(name + ": empty, expected a header");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  const std::string record_header = control::control_record_csv_header();
  if (line.compare(0, record_header.size(), record_header) != 0) {
    throw std::runtime_error(name + ":1: expected a telemetry header starting '" + record_header +
                             "'");
  }
  std::string with_refs = telemetry_csv_header();
  with_refs.pop_back();  // the newline
  const bool refs = line == with_refs;
  Telemetry t;
  for (std::size_t n = 2; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::string error;
    const auto rec = control::parse_control_record(line, &error);
    if (!rec) throw std::runtime_error(name + ":" + std::to_string(n) + ": " + error);
    t.records.push_back(*rec);
    if (!refs) continue;
    // The four columns after the record's.
    std::size_t pos = 0;
    for (std::size_t c = 0; c < control::kControlRecordColumns && pos != std::string::npos; ++c) {
      pos = line.find(',', pos + (c > 0 ? 1 : 0));
    }
    double v[4];
    const char* p = pos == std::string::npos ? nullptr : line.c_str() + pos;
    for (double& x : v) {
      char* end = nullptr;
      if (p == nullptr || *p != ',') {
        throw std::runtime_error(name + ":" + std::to_string(n) +
                                 ": expected the 4 reference columns after the record's");
      }
      x = std::strtod(p + 1, &end);
      if (end == p + 1) {
        throw std::runtime_error(name + ":" + std::to_string(n) +
                                 ": a reference column is not a number");
      }
      p = end;
    }
    t.ref_speed.push_back(v[0]);
    t.ref_accel.push_back(v[1]);
    t.ref_aligned_speed.push_back(v[2]);
    t.ref_aligned_accel.push_back(v[3]);
  }
  return t;
}

}  // namespace wtsim::sim
