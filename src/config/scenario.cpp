#include "wtsim/config/scenario.hpp"

#include <cmath>
#include <filesystem>
#include <system_error>

#include "wtsim/config/drive_file.hpp"
#include "wtsim/config/yaml_reader.hpp"
#include "wtsim/ident/recursive.hpp"
#include "wtsim/model/aero.hpp"
#include "wtsim/model/delay_schedule.hpp"

namespace wtsim::config {
namespace {

model::TurbineParams read_turbine(const MapReader& t) {
  model::TurbineParams p;
  p.name = t.string("name", p.name);
  p.rotor_radius_m = t.number("rotor_radius_m", positive());
  p.air_density_kgm3 = t.number("air_density_kgm3", positive(), p.air_density_kgm3);
  p.gearbox_ratio = t.number("gearbox_ratio", positive());
  p.capacity_scale = t.number("capacity_scale", positive(), p.capacity_scale);
  p.pitch_deg = t.number("pitch_deg", Range{-10.0, 90.0}, p.pitch_deg);
  p.drivetrain_inertia_kgm2 =
      t.number("drivetrain_inertia_kgm2", positive(), p.drivetrain_inertia_kgm2);
  if (auto cp = t.optional_map("cp")) {
    const std::string model = cp->choice("model", {"analytic", "rosco_table"}, "analytic");
    if (model == "rosco_table") {
      const std::string file = cp->path_value("file");
      try {
        p.cp = model::PowerCoefficient(model::read_rosco_cp_table(file));
      } catch (const std::runtime_error& e) {
        cp->fail("file", std::string("a readable ROSCO Cp_Ct_Cq table (") + e.what() + ")");
      }
    }
    cp->finish();
  }
  if (auto g = t.optional_map("generator")) {
    model::GeneratorLaw& law = p.generator;
    const std::string kind = g->choice("law", {"mppt", "constant", "profile", "baseline"}, "mppt");
    law.kind = kind == "mppt"       ? model::GeneratorLaw::Kind::kMppt
               : kind == "constant" ? model::GeneratorLaw::Kind::kConstant
               : kind == "profile"  ? model::GeneratorLaw::Kind::kProfile
                                    : model::GeneratorLaw::Kind::kBaseline;
    p.generator_efficiency =
        g->number("efficiency", Range{0.0, 1.0, false, true}, p.generator_efficiency);
    if (law.kind == model::GeneratorLaw::Kind::kBaseline) {
      // The baseline controller's torque law (baseline_controller.hpp), its published names in
      // the comments of config/turbines/nrel-5mw.yaml.
      model::BaselineParams& b = p.baseline;
      model::BaselineTorqueParams& tq = b.torque;
      b.filter_corner_hz = g->number("speed_filter_corner_hz", positive(), b.filter_corner_hz);
      tq.cut_in_speed_radps = g->number("cut_in_speed_radps", non_negative());
      tq.region2_speed_radps =
          g->number("region2_speed_radps", Range{tq.cut_in_speed_radps, 1e5, true, false});
      tq.region2_k_nms2 = g->number("region2_k_nms2", non_negative());
      tq.rated_speed_radps =
          g->number("rated_speed_radps", Range{tq.region2_speed_radps, 1e5, true, false});
      tq.rated_power_w = g->number("rated_power_w", positive());
      tq.slip_percent = g->number("slip_percent", Range{0.0, 100.0, true, false});
      tq.torque_rate_limit_nmps = g->number("torque_rate_limit_nmps", positive());
      tq.region3_min_pitch_deg = g->number("region3_min_pitch_deg", Range{-10.0, 90.0});
      if (!g->has("torque_max_nm")) {
        g->fail("torque_max_nm",
                "the generator's maximum torque (N m; required with law baseline)");
      }
    }
    law.k_opt_nms2 = g->number("k_opt_nms2", non_negative(), law.k_opt_nms2);
    if (law.kind == model::GeneratorLaw::Kind::kConstant) {
      law.torque_nm = g->number("torque_nm", Range{});
    }
    if (law.kind == model::GeneratorLaw::Kind::kProfile) {
      const YAML::Node pr = g->raw("profile");
      if (!pr.IsSequence() || pr.size() == 0) {
        g->fail("profile", "a list of [time_s, torque_nm] pairs with increasing time");
      }
      for (std::size_t i = 0; i < pr.size(); ++i) {
        const std::string kp = g->key_path("profile") + "[" + std::to_string(i) + "]";
        const std::string what = "a pair [time_s, torque_nm], time increasing";
        if (!pr[i].IsSequence() || pr[i].size() != 2) g->fail_node(pr[i], kp, what);
        double tt = 0, tq = 0;
        try {
          tt = pr[i][0].as<double>();
          tq = pr[i][1].as<double>();
        } catch (const YAML::Exception&) {
          g->fail_node(pr[i], kp, what);
        }
        if (!std::isfinite(tt) || !std::isfinite(tq) ||
            (!law.profile.empty() && !(tt > law.profile.back().first))) {
          g->fail_node(pr[i], kp, what);
        }
        law.profile.emplace_back(tt, tq);
      }
    }
    law.torque_min_nm = g->number("torque_min_nm", Range{}, law.torque_min_nm);
    law.torque_max_nm = g->number("torque_max_nm",
                                  Range{law.torque_min_nm, std::numeric_limits<double>::infinity()},
                                  law.torque_max_nm);
    if (law.kind == model::GeneratorLaw::Kind::kBaseline) {
      model::BaselineTorqueParams& tq = p.baseline.torque;
      tq.max_torque_nm = law.torque_max_nm;
      if (tq.max_torque_nm < tq.rated_power_w / tq.rated_speed_radps) {
        g->fail("torque_max_nm", "at least rated_power_w / rated_speed_radps (" +
                                     std::to_string(tq.rated_power_w / tq.rated_speed_radps) +
                                     " N m), the region 3 torque");
      }
    }
    g->finish();
  }
  if (auto c = t.optional_map("controller")) {
    // The turbine's controller: the built-in baseline (generator.law baseline's), or a DISCON
    // library's demands.
    const std::string type = c->choice("type", {"baseline", "discon"});
    if (type == "baseline") {
      if (!p.controlled()) {
        c->fail("type", "discon, or generator.law baseline (the built-in controller's torque law)");
      }
      c->raw("library");
      c->raw("infile");
    } else {
      model::TurbineParams::Discon d;
      d.library = c->path_value("library");
      d.infile = c->path_value("infile");
      std::error_code ec;
      if (!std::filesystem::is_regular_file(d.library, ec)) {
        c->fail("library", "a DISCON shared library (" + d.library + ": no such file)");
      }
      if (!std::filesystem::is_regular_file(d.infile, ec)) {
        c->fail("infile", "the controller's input file (" + d.infile + ": no such file)");
      }
      p.discon = d;
    }
    c->finish();
  }
  const bool controlled = p.controlled();
  const bool builtin = p.generator.kind == model::GeneratorLaw::Kind::kBaseline && !p.discon;
  if (auto pitch = t.optional_map("pitch")) {
    // The pitch actuator and the baseline's PI pitch controller (the built-in controller's).
    const MapReader a = pitch->map("actuator");
    model::PitchActuatorParams& pa = p.pitch_actuator;
    pa.rate_limit_degps = a.number("rate_limit_degps", positive());
    pa.time_constant_s = a.number("time_constant_s", Range{0.0, 10.0});
    pa.min_deg = a.number("min_deg", Range{-10.0, 90.0});
    pa.max_deg = a.number("max_deg", Range{pa.min_deg, 90.0, true, false});
    a.finish();
    if (auto c = pitch->optional_map("controller")) {
      model::BaselinePitchParams& pc = p.baseline.pitch;
      pc.reference_speed_radps = c->number("reference_speed_radps", positive());
      pc.kp_s = c->number("kp_s", non_negative());
      pc.ki = c->number("ki", positive());
      pc.kk_deg = c->number("kk_deg", positive());
      pc.min_deg = c->number("min_deg", Range{pa.min_deg, pa.max_deg});
      pc.max_deg = c->number("max_deg", Range{pc.min_deg, pa.max_deg, true, false});
      pc.rate_limit_degps = c->number("rate_limit_degps", positive());
      c->finish();
    } else if (builtin) {
      pitch->fail("controller",
                  "the pitch controller's parameters (required with generator.law "
                  "baseline, the built-in controller)");
    }
    pitch->finish();
  } else if (controlled) {
    t.fail("pitch",
           "a pitch actuator (and, for the built-in controller, its pitch controller): "
           "required with generator.law baseline or a controller");
  }
  if (controlled &&
      (p.pitch_deg < p.pitch_actuator.min_deg || p.pitch_deg > p.pitch_actuator.max_deg)) {
    t.fail("pitch_deg", "a start pitch within the actuator's [min_deg, max_deg]");
  }
  if (auto pub = t.optional_map("published")) {
    p.published_source = pub->string("source");
    const YAML::Node list = pub->raw("steady_states");
    const std::string what = "a list of {wind_mps, rotor_rpm, pitch_deg, power_kw} entries";
    if (!list.IsDefined() || !list.IsSequence() || list.size() == 0) {
      pub->fail("steady_states", what);
    }
    for (std::size_t i = 0; i < list.size(); ++i) {
      const MapReader e =
          pub->map_at(list[i], pub->key_path("steady_states") + "[" + std::to_string(i) + "]");
      model::TurbineParams::PublishedState st;
      st.wind_mps = e.number("wind_mps", positive());
      st.rotor_rpm = e.number("rotor_rpm", non_negative());
      st.pitch_deg = e.number("pitch_deg", Range{-10.0, 90.0});
      st.power_kw = e.number("power_kw", non_negative());
      e.finish();
      p.published.push_back(st);
    }
    pub->finish();
  }
  t.finish();
  return p;
}

// lookahead_s: how far past the run's end the controller reads the wind (compensation.preview:
// wind), which a file must cover too.
model::WindConfig read_wind(const MapReader& w, double duration_s, double lookahead_s) {
  using K = model::WindConfig::Kind;
  model::WindConfig c;
  const std::string type = w.choice(
      "type", {"constant", "step", "ramp", "sine", "kaimal", "openfast", "csv"}, "constant");
  c.kind = type == "constant"   ? K::kConstant
           : type == "step"     ? K::kStep
           : type == "ramp"     ? K::kRamp
           : type == "sine"     ? K::kSine
           : type == "kaimal"   ? K::kKaimal
           : type == "openfast" ? K::kOpenFast
                                : K::kCsv;
  // Every wind key is known whatever the type (so --set wind.type=... works on any base);
  // those the type needs are required, the others validated when present.
  auto need = [&](const char* key, bool required) {
    if (required && !w.has(key))
      w.fail(key, std::string("a value (required with type ") + type + ")");
  };
  const bool from_file = c.kind == K::kOpenFast || c.kind == K::kCsv;
  const Range speed{0.0, 100.0};
  need("mean_mps", !from_file);
  c.mean_mps = w.number("mean_mps", Range{0.0, 100.0, true, false}, c.mean_mps);
  need("step_time_s", c.kind == K::kStep);
  need("step_to_mps", c.kind == K::kStep);
  c.step_time_s = w.number("step_time_s", non_negative(), c.step_time_s);
  c.step_to_mps = w.number("step_to_mps", speed, c.step_to_mps);
  for (const char* k : {"ramp_start_s", "ramp_end_s", "ramp_to_mps"}) need(k, c.kind == K::kRamp);
  c.ramp_start_s = w.number("ramp_start_s", non_negative(), c.ramp_start_s);
  c.ramp_end_s = w.number("ramp_end_s", Range{c.ramp_start_s, 1e9, true, false}, c.ramp_end_s);
  c.ramp_to_mps = w.number("ramp_to_mps", speed, c.ramp_to_mps);
  need("sine_amplitude_mps", c.kind == K::kSine);
  need("sine_frequency_hz", c.kind == K::kSine);
  c.sine_amplitude_mps = w.number("sine_amplitude_mps", speed, c.sine_amplitude_mps);
  c.sine_frequency_hz = w.number("sine_frequency_hz", positive(), c.sine_frequency_hz);
  c.turbulence_class =
      w.choice("turbulence_class", {"A", "B", "C"}, std::string(1, c.turbulence_class))[0];
  c.turbulence_intensity =
      w.number("turbulence_intensity", Range{0.0, 1.0}, c.turbulence_intensity);
  c.hub_height_m = w.number("hub_height_m", positive(), c.hub_height_m);
  c.sample_s = w.number("sample_s", Range{1e-3, 1.0}, c.sample_s);
  c.seed = static_cast<std::uint64_t>(w.integer("seed", 0, 2147483647L, static_cast<int>(c.seed)));
  need("file", from_file);
  if (from_file) {
    c.file = w.path_value("file");
    try {
      model::Wind::build(c, duration_s + lookahead_s);
    } catch (const std::runtime_error& e) {
      w.fail("file",
             std::string("a wind file covering the run") +
                 (lookahead_s > 0.0 ? " and the " + std::to_string(lookahead_s) +
                                          " s past its end that compensation.preview: wind reads "
                                          "ahead (or a duration_s that much shorter)"
                                    : std::string()) +
                 " (" + e.what() + ")");
    }
  } else {
    w.string("file", "");
  }
  w.finish();
  return c;
}

}  // namespace

model::TurbineParams load_turbine(const std::string& path) {
  return read_turbine(MapReader::document(load_yaml_file(path), path));
}

Scenario read_scenario(const YAML::Node& root, const std::string& path,
                       const Overrides& overridden) {
  const MapReader doc = MapReader::document(root, path, overridden);
  Scenario s;
  s.source = path;
  s.duration_s = doc.number("duration_s", Range{0.0, 1e6, true, false});
  doc.string("name", "");  // optional label

  emulator::EmulatorConfig& e = s.emulator;
  const MapReader bench = doc.map("bench");
  model::CompensationDesign& d = s.controller.design;
  d.period_s = bench.number("period_s", Range{1e-4, 10.0});
  d.shaft_inertia_kgm2 = bench.number("inertia_kgm2", positive());
  e.viscous_friction_nms =
      bench.number("viscous_friction_nms", non_negative(), e.viscous_friction_nms);
  e.substep_s = bench.number("substep_s", Range{1e-6, d.period_s}, e.substep_s);
  s.canopen_bus =
      bench.choice("bus", {"canopen", "ideal"}, s.canopen_bus ? "canopen" : "ideal") == "canopen";
  if (bench.has("initial_speed_radps")) {
    s.initial_speed_radps = bench.number("initial_speed_radps", Range{-1e4, 1e4});
  } else {
    bench.number("initial_speed_radps", Range{}, 0.0);  // mark as known
  }
  const std::string start =
      bench.choice("start", {"at_rest", "at_speed"}, s.canopen_bus ? "at_rest" : "at_speed");
  if (start == "at_rest" && !s.canopen_bus) {
    bench.fail("start", "at_speed with bench.bus: ideal (only a CANopen bench spins up from rest)");
  }
  s.start =
      start == "at_rest" ? sim::BenchConfig::Start::kAtRest : sim::BenchConfig::Start::kAtSpeed;
  const MapReader delay = bench.map("delay");
  d.delay_cycles = delay.integer("k0", 0, model::kMaxDelayCycles);
  d.delay_fraction = delay.number("lambda", Range{0.0, 1.0, false, true});
  delay.finish();
  bench.finish();

  control::ControllerConfig& cc = s.controller;
  const MapReader comp = doc.map("compensation");
  const std::string strategy =
      comp.choice("strategy", {"none", "conventional", "corrector", "suppressor"});
  s.controller.strategy = *control::parse_strategy(strategy);
  // A number, or "turbine": J_t from the turbine file's drivetrain inertia (resolved below).
  bool multiple_from_turbine = false;
  if (comp.has("multiple") && comp.raw("multiple").IsScalar() &&
      comp.raw("multiple").Scalar() == "turbine") {
    multiple_from_turbine = true;
  } else {
    d.multiple = comp.number("multiple", Range{1.0, 1e4});
  }
  control::SelfTuningConfig& tu = s.controller.tuning;
  tu.mode = *control::parse_design_mode(comp.choice(
      "design", {"configured", "identified", "tracking"}, std::string(to_string(tu.mode))));
  if (auto t = comp.optional_map("tuning")) {
    tu.k0_min = t->integer("k0_min", 0, model::kMaxDelayCycles, tu.k0_min);
    tu.k0_max = t->integer("k0_max", tu.k0_min,
                           std::min(model::kMaxDelayCycles, tu.k0_min + ident::kMaxCandidates - 1),
                           tu.k0_max);
    tu.forgetting = t->number("forgetting", Range{0.9, 1.0, true, true}, tu.forgetting);
    tu.estimate_friction = t->boolean("estimate_friction", tu.estimate_friction);
    tu.min_rows = static_cast<std::size_t>(
        t->integer("min_rows", 20, 1000000, static_cast<int>(tu.min_rows)));
    tu.max_lambda_half_width =
        t->number("max_lambda_half_width", Range{0.0, 1.0, true, false}, tu.max_lambda_half_width);
    tu.max_inertia_rel_half_width = t->number(
        "max_inertia_rel_half_width", Range{0.0, 1.0, true, false}, tu.max_inertia_rel_half_width);
    tu.delay_tolerance_cycles =
        t->number("delay_tolerance_cycles", Range{0.0, 10.0}, tu.delay_tolerance_cycles);
    tu.inertia_tolerance = t->number("inertia_tolerance", Range{0.0, 1.0}, tu.inertia_tolerance);
    tu.min_interval_s = t->number("min_interval_s", non_negative(), tu.min_interval_s);
    tu.switch_ramp_s = t->number("switch_ramp_s", Range{0.0, 600.0}, tu.switch_ramp_s);
    t->finish();
  }
  // The preview over the command delay (ControllerConfig::Preview), checked below against the
  // input, the turbine and the wind.
  cc.preview = *control::parse_preview(
      comp.choice("preview", {"none", "wind"}, std::string(control::to_string(cc.preview))));
  comp.finish();

  const MapReader input = doc.map("input");
  const std::string type = input.choice("type", {"wind", "torque_sine"});
  cc.input = type == "wind" ? control::ControllerConfig::Input::kWind
                            : control::ControllerConfig::Input::kTorqueSine;
  const bool sine = cc.input == control::ControllerConfig::Input::kTorqueSine;
  // Known whatever the type (so --set input.type=... works on any base), used by torque_sine.
  cc.sine_frequency_hz =
      input.number("frequency_hz", Range{0.0, 0.5 / d.period_s, true, true}, cc.sine_frequency_hz);
  cc.sine_amplitude_nm = input.number("amplitude_nm", Range{0.0, 1e6}, cc.sine_amplitude_nm);
  cc.sine_offset_nm = input.number("offset_nm", Range{-1e6, 1e6}, cc.sine_offset_nm);
  input.finish();

  if (doc.has("turbine")) {
    const YAML::Node t = doc.raw("turbine");
    if (t.IsScalar()) {
      s.turbine_file = doc.path_value("turbine");
      s.turbine = load_turbine(s.turbine_file);
    } else if (t.IsMap()) {
      s.turbine = read_turbine(doc.map("turbine"));
    } else {
      doc.fail("turbine", "a turbine file name or a mapping");
    }
  } else if (!sine) {
    doc.fail("turbine", "a turbine file name or a mapping (required with input.type wind)");
  } else {
    doc.raw("turbine");
  }

  // The multiple and the turbine's inertia, when it gives one: J_t = J_drivetrain / (n_g^2 n_s).
  {
    const bool have_turbine = doc.has("turbine");
    const double jt = have_turbine ? model::Turbine(s.turbine).equivalent_inertia() : 0.0;
    if (multiple_from_turbine) {
      if (!(jt > 0.0)) {
        comp.fail(
            "multiple",
            "a number: 'turbine' takes J_t from the turbine file's "
            "drivetrain_inertia_kgm2, and " +
                std::string(have_turbine ? "this turbine gives none" : "there is no turbine"));
      }
      d.multiple = jt / d.shaft_inertia_kgm2;
      if (d.multiple < 1.0 || d.multiple > 1e4) {
        comp.fail("multiple", "a multiple J_t / J_s in [1, 10000]; the turbine's J_t " +
                                  std::to_string(jt) + " kg m^2 over J_s " +
                                  std::to_string(d.shaft_inertia_kgm2) + " kg m^2 gives " +
                                  std::to_string(d.multiple));
      }
    } else if (jt > 0.0 && std::abs(d.multiple * d.shaft_inertia_kgm2 - jt) > 0.01 * jt) {
      comp.fail(
          "multiple",
          "the turbine's multiple within 1 %: M = " + std::to_string(d.multiple) +
              " makes J_t = " + std::to_string(d.multiple * d.shaft_inertia_kgm2) +
              " kg m^2, but the turbine's drivetrain inertia gives J_t = " + std::to_string(jt) +
              " kg m^2 (M = " + std::to_string(jt / d.shaft_inertia_kgm2) +
              "; or write multiple: turbine)");
    }
  }

  if (auto w = doc.optional_map("wind")) {
    // The preview reads the wind up to (k0 + lambda0 + 1) T ahead, k0 the largest a redesign
    // may take.
    double lookahead_s = 0.0;
    if (cc.preview == control::ControllerConfig::Preview::kWind) {
      const int k0 = tu.mode == control::DesignMode::kConfigured
                         ? d.delay_cycles
                         : std::max(d.delay_cycles, tu.k0_max);
      lookahead_s = (k0 + 2) * d.period_s;
    }
    s.wind = read_wind(*w, s.duration_s, lookahead_s);
  } else if (!sine) {
    doc.fail("wind", "a mapping (required with input.type wind)");
  }
  if (cc.preview == control::ControllerConfig::Preview::kWind) {
    if (sine) {
      comp.fail("preview", "none with input.type torque_sine (preview: wind reads the wind ahead)");
    }
    if (s.turbine.controlled()) {
      comp.fail("preview",
                "none with a turbine that has its own controller (a baseline generator law or a "
                "DISCON library): preview: wind does not predict the pitch loop over the command "
                "delay");
    }
    if (!model::known_ahead(s.wind.kind)) {
      comp.fail("preview",
                "none with a wind that is not known ahead (preview: wind reads it over "
                "the command delay before it happens)");
    }
  }

  // The identification's excitation, added to the compensated command in its window.
  control::ExcitationConfig& x = cc.excitation;
  if (auto id = doc.optional_map("identification")) {
    x.kind = *control::parse_excitation(id->choice("excitation", {"prbs", "multisine"}));
    x.amplitude_nm = id->number("amplitude_nm", Range{0.0, 1e6, true, false});
    x.start_s = id->number("start_s", Range{0.0, s.duration_s, false, true}, x.start_s);
    x.duration_s = id->number("duration_s", Range{0.0, s.duration_s - x.start_s, true, false});
    x.max_duration_s =
        id->number("max_duration_s", Range{x.duration_s, s.duration_s - x.start_s}, x.duration_s);
    x.prbs_order = id->integer("prbs_order", 2, 24, x.prbs_order);
    x.prbs_hold_cycles = id->integer("prbs_hold_cycles", 1, 1000, x.prbs_hold_cycles);
    x.components = id->integer("components", 1, control::Excitation::kMaxComponents, x.components);
    const double nyquist = 0.5 / d.period_s;
    x.max_frequency_hz = id->number("max_frequency_hz", Range{0.0, nyquist, true, false},
                                    std::min(x.max_frequency_hz, nyquist));
    x.min_frequency_hz = id->number("min_frequency_hz", Range{0.0, x.max_frequency_hz, true, false},
                                    std::min(x.min_frequency_hz, x.max_frequency_hz));
    if (id->has("multiple")) {
      tu.window_multiple = id->number("multiple", Range{1.0, d.multiple});
    } else {
      id->raw("multiple");
    }
    x.seed =
        static_cast<std::uint32_t>(id->integer("seed", 0, 2147483647L, static_cast<int>(x.seed)));
    id->finish();
  } else if (tu.mode == control::DesignMode::kIdentified) {
    doc.fail("identification",
             "an identification block (excitation, amplitude_nm, duration_s): compensation.design "
             "identified starts with that phase");
  }

  if (auto r = doc.optional_map("reference")) {
    s.reference_step_s = r->number("step_s", Range{1e-5, d.period_s}, s.reference_step_s);
    r->finish();
  }
  s.reference_step_s = std::min(s.reference_step_s, d.period_s);
  if (auto m = doc.optional_map("metrics")) {
    s.settle_s = m->number("settle_s", Range{0.0, s.duration_s, false, true}, s.settle_s);
    s.hf_cutoff_hz =
        m->number("hf_cutoff_hz", Range{0.0, 0.5 / d.period_s, true, true}, s.hf_cutoff_hz);
    m->finish();
  }
  s.settle_s = std::min(s.settle_s, 0.5 * s.duration_s);
  {
    bench::BusConfig& bc = s.can;
    const std::optional<MapReader> can = doc.optional_map("can");
    const std::string mode_name =
        can ? can->choice("generator_mode", {"commanded", "measured", "none"},
                          bench::to_string(bc.generator_mode))
            : std::string(bench::to_string(bc.generator_mode));
    bc.generator_mode = *bench::parse_generator_mode(mode_name);
    const bool needs_generator = bc.generator_mode != bench::GeneratorMode::kNone;
    auto drive_file = [&](const char* key, const char* node_key, bench::BusNode& out) {
      if (!can || !can->has(key)) {
        if (s.canopen_bus) {
          (can ? *can : doc)
              .fail(can ? key : "can",
                    std::string("a drive file (config/drives/*.yaml) for ") +
                        (std::string(key) == "drive_file" ? "the drive motor" : "the generator") +
                        " (required with bench.bus: canopen)");
        }
        if (can) can->raw(key);
        return;
      }
      const DriveFile f = load_drive_file(can->path_value(key));
      out = f.bus_node();
      out.plan.node_id = static_cast<std::uint8_t>(can->integer(node_key, 1, 127, f.plan.node_id));
    };
    drive_file("drive_file", "drive_node", bc.drive);
    if (needs_generator) {
      bench::BusNode g;
      drive_file("generator_file", "generator_node", g);
      if (s.canopen_bus) bc.generator = g;
    } else if (can) {
      can->raw("generator_file");
      can->raw("generator_node");
    }
    if (can) {
      bc.master_node =
          static_cast<std::uint8_t>(can->integer("master_node", 1, 127, bc.master_node));
      bc.master_heartbeat_ms = static_cast<std::uint16_t>(
          can->integer("master_heartbeat_ms", 0, 65535, bc.master_heartbeat_ms));
      bc.drive_consumer_ms = static_cast<std::uint16_t>(
          can->integer("drive_consumer_ms", 0, 65535, bc.drive_consumer_ms));
      if (bc.drive_consumer_ms != 0 && bc.drive_consumer_ms <= bc.master_heartbeat_ms) {
        can->fail("drive_consumer_ms", "0 (not watched), or above master_heartbeat_ms (" +
                                           std::to_string(bc.master_heartbeat_ms) + ")");
      }
      bc.emulate_generator = can->boolean("emulate_generator", bc.emulate_generator);
      if (s.canopen_bus) {
        try {
          bench::validate(bc);
        } catch (const std::invalid_argument& ex) {
          can->fail("drive_node", std::string("a consistent CANopen bus (") + ex.what() + ")");
        }
      }
      can->finish();
    }
    s.controller.generator_measured = bc.generator_mode == bench::GeneratorMode::kMeasured;
  }
  {
    // The drive motor's spin-up before t = 0 and its stop (canopen::SpeedPhasesConfig).
    canopen::SpeedPhasesConfig& v = s.can.speed;
    if (auto u = doc.optional_map("startup")) {
      v.accel_radps2 = u->number("accel_radps2", Range{0.0, 1e5, true, false}, v.accel_radps2);
      v.tolerance_radps =
          u->number("speed_tolerance_radps", Range{0.0, 1e3, true, false}, v.tolerance_radps);
      v.hold_ns = std::llround(1e9 * u->number("hold_s", Range{0.0, 600.0}, v.hold_ns * 1e-9));
      v.margin_ns =
          std::llround(1e9 * u->number("timeout_margin_s", Range{0.0, 3600.0}, v.margin_ns * 1e-9));
      u->finish();
    }
    if (auto d2 = doc.optional_map("shutdown")) {
      v.ramp_stop = d2->choice("mode", {"ramp", "coast"}, v.ramp_stop ? "ramp" : "coast") == "ramp";
      v.decel_radps2 = d2->number("decel_radps2", Range{0.0, 1e5, true, false}, v.decel_radps2);
      d2->finish();
    }
  }
  if (auto em = doc.optional_map("emulator")) {
    s.power_up_speed_radps =
        em->number("initial_speed_radps", Range{-1e4, 1e4}, s.power_up_speed_radps);
    e.watchdog_cycles = em->integer("watchdog_cycles", 0, 100000, e.watchdog_cycles);
    if (em->has("torque_limit_nm")) {
      e.torque_limit_nm = em->number("torque_limit_nm", Range{0.0, 1e6, true, false});
    } else {
      em->raw("torque_limit_nm");
    }
    if (auto f = em->optional_map("faults")) {
      emulator::FaultInjection& fi = e.faults;
      fi.drop_feedback_fraction =
          f->number("drop_feedback_fraction", Range{0.0, 1.0}, fi.drop_feedback_fraction);
      fi.delay_jitter_s = f->number("delay_jitter_s", Range{0.0, d.period_s}, fi.delay_jitter_s);
      fi.freeze_speed_at_s = f->number("freeze_speed_at_s", Range{}, fi.freeze_speed_at_s);
      fi.burst_start_s = f->number("burst_start_s", Range{}, fi.burst_start_s);
      fi.burst_cycles = f->integer("burst_cycles", 0, 1000000, fi.burst_cycles);
      fi.burst_every_s = f->number("burst_every_s", non_negative(), fi.burst_every_s);
      if (fi.burst_every_s > 0.0 && fi.burst_every_s <= fi.burst_cycles * d.period_s) {
        f->fail("burst_every_s", "0 (one burst) or longer than burst_cycles periods");
      }
      fi.corrupt_frame_fraction =
          f->number("corrupt_frame_fraction", Range{0.0, 1.0}, fi.corrupt_frame_fraction);
      if (fi.corrupt_frame_fraction > 0.0 && !s.canopen_bus) {
        f->fail("corrupt_frame_fraction",
                "0 with bench.bus: ideal (there are no frames to "
                "corrupt; use bench.bus: canopen)");
      }
      fi.seed =
          static_cast<std::uint64_t>(f->integer("seed", 0, 2147483647L, static_cast<int>(fi.seed)));
      f->finish();
    }
    em->finish();
  }
  Scenario::Realtime& rt = s.realtime;
  if (auto r = doc.optional_map("realtime")) {
    rt.priority = r->integer("priority", 1, 99, rt.priority);
    rt.cpu = r->integer("cpu", -1, 1023, rt.cpu);
    rt.feedback_timeout_s =
        r->number("feedback_timeout_s", Range{0.0, d.period_s, true, true}, rt.feedback_timeout_s);
    rt.max_consecutive_overruns =
        r->integer("max_consecutive_overruns", 1, 100000, rt.max_consecutive_overruns);
    rt.telemetry_ring = r->integer("telemetry_ring", 16, 1 << 20, rt.telemetry_ring);
    r->finish();
  }
  if (auto l = doc.optional_map("limits")) {
    s.divergence_speed_radps =
        l->number("divergence_speed_radps", positive(), s.divergence_speed_radps);
    l->finish();
  }
  // The controller's protective limits; by default it trips where the offline bench would call
  // the run diverged, and limits torque where the drive would refuse it. The linear test input
  // runs about whatever speed it starts at (standstill by default): its speed trips are left
  // out, and the divergence limit still stops a runaway.
  control::ProtectionConfig& pc = cc.protection;
  if (s.canopen_bus) {  // the drive file's: the most the master sends the drive motor
    const canopen::DriveUnits& u = s.can.drive.plan.units;
    pc.torque_limit_nm = u.max_torque_permille * u.rated_torque_nm / 1000.0;
  }
  pc.overspeed_radps = s.divergence_speed_radps;
  pc.underspeed_radps = -s.divergence_speed_radps;
  pc.speed_trips = !sine;
  if (auto p = doc.optional_map("protection")) {
    pc.torque_limit_nm =
        p->number("torque_limit_nm", Range{0.0, 1e6, true, false}, pc.torque_limit_nm);
    pc.torque_rate_limit_nmps = p->number("torque_rate_limit_nmps", Range{0.0, 1e9, false, true},
                                          pc.torque_rate_limit_nmps);
    pc.max_saturated_cycles =
        p->integer("max_saturated_cycles", 0, 1000000, pc.max_saturated_cycles);
    pc.overspeed_radps = p->number("overspeed_radps", Range{-1e4, 1e4}, pc.overspeed_radps);
    pc.underspeed_radps = p->number(
        "underspeed_radps", Range{-1e4, pc.overspeed_radps, true, false}, pc.underspeed_radps);
    pc.max_missing_feedback =
        p->integer("max_missing_feedback", 1, 1000000, pc.max_missing_feedback);
    pc.frozen_sensor_cycles =
        p->integer("frozen_sensor_cycles", 0, 1000000, pc.frozen_sensor_cycles);
    pc.frozen_min_change_radps =
        p->number("frozen_min_change_radps", non_negative(), pc.frozen_min_change_radps);
    pc.fault_ramp_s = p->number("fault_ramp_s", Range{0.0, 60.0}, pc.fault_ramp_s);
    p->finish();
  }
  if (!(pc.underspeed_radps < pc.overspeed_radps)) {
    doc.fail("protection", "underspeed_radps below overspeed_radps");
  }
  // The plant as emulated: the design values unless the plant key says otherwise.
  e.period_s = d.period_s;
  e.inertia_kgm2 = d.shaft_inertia_kgm2;
  int plant_k0 = d.delay_cycles;
  double plant_lambda = d.delay_fraction;
  if (auto p = doc.optional_map("plant")) {
    e.inertia_kgm2 = p->number("inertia_kgm2", positive(), e.inertia_kgm2);
    if (auto pd = p->optional_map("delay")) {
      plant_k0 = pd->integer("k0", 0, model::kMaxDelayCycles, plant_k0);
      plant_lambda = pd->number("lambda", Range{0.0, 1.0, false, true}, plant_lambda);
      pd->finish();
    }
    if (auto dc = p->optional_map("delay_change")) {
      model::DelayChange change;
      change.at_s = dc->number("at_s", Range{0.0, s.duration_s, false, true});
      const int k0 = dc->integer("k0", 0, model::kMaxDelayCycles);
      const double lambda = dc->number("lambda", Range{0.0, 1.0, false, true});
      if (s.canopen_bus && k0 < 1) {
        dc->fail("k0",
                 "a delay of at least one cycle (k0 >= 1) with bench.bus: canopen: a "
                 "synchronous RPDO acts at the SYNC after the one of its cycle");
      }
      change.delay_s = (k0 + lambda) * d.period_s;
      e.delay_change = change;
      dc->finish();
    }
    p->finish();
  }
  e.delay_s = (plant_k0 + plant_lambda) * d.period_s;
  if (s.canopen_bus && plant_k0 < 1) {
    doc.fail(doc.has("plant") ? "plant" : "bench",
             "a delay of at least one cycle (delay.k0 >= 1) with bench.bus: canopen: a "
             "synchronous RPDO acts at the SYNC after the one of its cycle");
  }
  doc.finish();
  try {
    model::validate(d);
  } catch (const model::ParameterError& ex) {
    throw ConfigError(path + ": " + ex.what());
  }
  return s;
}

Scenario load_scenario(const std::string& path, const std::vector<std::string>& sets) {
  YAML::Node root = load_yaml_file(path);
  const Overrides overridden = apply_overrides(root, sets);
  return read_scenario(root, path, overridden);
}

}  // namespace wtsim::config
