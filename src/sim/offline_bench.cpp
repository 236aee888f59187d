#include "wtsim/sim/offline_bench.hpp"

#include <cmath>
#include <cstdio>
#include <optional>

#include "wtsim/can/in_process_bus.hpp"
#include "wtsim/emulator/emulator_core.hpp"
#include "wtsim/model/reference_turbine.hpp"

namespace wtsim::sim {

using Dir = can::InProcessBus::Direction;

RunResult run_offline(const config::Scenario& s) {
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
  control::ControllerCore controller(cc, turbine ? &*turbine : nullptr, wind ? &*wind : nullptr);

  RunResult r;
  const double w0 = s.initial_speed_radps.value_or(
      wind_input ? turbine->optimal_shaft_speed(wind->speed(0.0)) : 0.0);
  r.initial_speed_radps = w0;
  const double u0 = controller.delta_torque(0.0, w0);
  controller.reset(0.0, w0);

  emulator::EmulatorConfig ec;
  ec.inertia_kgm2 = d.shaft_inertia_kgm2;
  ec.viscous_friction_nms = s.viscous_friction_nms;
  ec.delay_s = d.delay_s();
  ec.substep_s = s.substep_s;
  ec.initial_speed_radps = w0;
  ec.initial_torque_nm = u0;  // the steady state: the command held before t = 0
  emulator::EmulatorCore emu(ec);

  // References.
  const double jt = d.target_inertia_kgm2();
  std::optional<model::ReferenceTurbine> ref_raw, ref_aligned;
  std::optional<model::ContinuousPlant> lin_raw, lin_aligned;
  if (wind_input) {
    ref_raw.emplace(*turbine, *wind, jt, 0.0, s.reference_step_s, w0);
    ref_aligned.emplace(*turbine, *wind, jt, d.delay_s(), s.reference_step_s, w0);
  } else {
    lin_raw.emplace(jt, 0.0, period, w0, u0);
    lin_aligned.emplace(jt, 0.0, period, w0, u0);
  }

  can::InProcessBus bus;
  Telemetry& tel = r.telemetry;
  tel.records.reserve(cycles);
  for (auto* v : {&tel.ref_speed, &tel.ref_accel, &tel.ref_aligned_speed, &tel.ref_aligned_accel}) {
    v->reserve(cycles);
  }
  double prev_raw = w0, prev_aligned = w0;
  std::uint8_t counter = 0;
  for (std::size_t k = 0; k < cycles; ++k) {
    const double t = static_cast<double>(k) * period;
    // The conversation of one cycle.
    bus.send(Dir::kToDrive, can::SyncMsg{counter}, t);
    emu.advance_to(t);
    while (auto m = bus.receive(Dir::kToDrive, t)) {
      if (const auto* sync = std::get_if<can::SyncMsg>(&*m)) {
        bus.send(Dir::kToController, emu.on_sync(*sync, t), t);
      }
    }
    control::ControlRecord rec;
    while (auto m = bus.receive(Dir::kToController, t)) {
      if (const auto* fb = std::get_if<can::FeedbackMsg>(&*m)) {
        bus.send(Dir::kToDrive, controller.step(*fb, t, rec), t);
      }
    }
    while (auto m = bus.receive(Dir::kToDrive, t)) {
      if (const auto* cmd = std::get_if<can::CommandMsg>(&*m)) emu.on_command(*cmd, t);
    }
    counter = static_cast<std::uint8_t>(counter + 1);

    // References at t_k.
    double w_raw, w_aligned;
    if (wind_input) {
      ref_raw->advance_to(t);
      ref_aligned->advance_to(t);
      w_raw = ref_raw->speed();
      w_aligned = ref_aligned->speed();
    } else {
      lin_raw->advance_to(t);
      lin_aligned->advance_to(t);
      w_raw = lin_raw->speed();
      w_aligned = lin_aligned->speed();
      lin_raw->schedule(t, rec.delta_torque_nm);
      lin_aligned->schedule(t + d.delay_s(), rec.delta_torque_nm);
    }
    tel.ref_speed.push_back(w_raw);
    tel.ref_aligned_speed.push_back(w_aligned);
    tel.ref_accel.push_back(k == 0 ? 0.0 : (w_raw - prev_raw) / period);
    tel.ref_aligned_accel.push_back(k == 0 ? 0.0 : (w_aligned - prev_aligned) / period);
    prev_raw = w_raw;
    prev_aligned = w_aligned;
    tel.records.push_back(rec);

    if (!std::isfinite(rec.speed_radps) || !std::isfinite(rec.command_nm) ||
        std::abs(rec.speed_radps) > s.divergence_speed_radps) {
      r.metrics.stable = false;
      r.metrics.diverged_at_s = t;
      break;
    }
  }

  std::vector<double> speed, accel;
  speed.reserve(tel.records.size());
  accel.reserve(tel.records.size());
  for (const auto& rec : tel.records) {
    speed.push_back(rec.speed_radps);
    accel.push_back(rec.accel_radps2);
  }
  const bool stable = r.metrics.stable;
  const double diverged = r.metrics.diverged_at_s;
  MetricInputs in{period,
                  static_cast<std::size_t>(s.settle_s / period),
                  s.hf_cutoff_hz,
                  &speed,
                  &accel,
                  &tel.ref_speed,
                  &tel.ref_accel,
                  &tel.ref_aligned_speed,
                  &tel.ref_aligned_accel};
  r.metrics = compute_metrics(in);
  r.metrics.stable = stable;
  r.metrics.diverged_at_s = diverged;
  return r;
}

std::string telemetry_csv_header() {
  return "time_s,wind_mps,speed_radps,accel_radps2,aero_torque_nm,generator_torque_nm,"
         "delta_torque_nm,command_nm,drive_torque_nm,applied_torque_nm,ref_speed_radps,"
         "ref_accel_radps2,ref_aligned_speed_radps,ref_aligned_accel_radps2\n";
}

std::string telemetry_csv(const Telemetry& t) {
  std::string out = telemetry_csv_header();
  out.reserve(out.size() + t.records.size() * 200);
  char buf[512];
  for (std::size_t k = 0; k < t.records.size(); ++k) {
    const auto& r = t.records[k];
    const int n = std::snprintf(
        buf, sizeof buf,
        "%.6f,%.9g,%.12g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.12g,%.9g,%.12g,%.9g\n", r.time_s,
        r.wind_mps, r.speed_radps, r.accel_radps2, r.aero_torque_nm, r.generator_torque_nm,
        r.delta_torque_nm, r.command_nm, r.drive_torque_nm, r.applied_torque_nm, t.ref_speed[k],
        t.ref_accel[k], t.ref_aligned_speed[k], t.ref_aligned_accel[k]);
    out.append(buf, static_cast<std::size_t>(n));
  }
  return out;
}

}  // namespace wtsim::sim
