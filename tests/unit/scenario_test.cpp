#include "wtsim/config/scenario.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "common.hpp"
#include "wtsim/config/yaml_reader.hpp"

namespace wtsim::config {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

using test::kTable1;

class TempDir {
 public:
  TempDir() : path_(fs::temp_directory_path() / ("wtsim-scn-" + std::to_string(::getpid()))) {
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path_ / name) << text;
    return (path_ / name).string();
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

constexpr const char* kMinimal = R"(duration_s: 10
bench:
  period_s: 0.04
  inertia_kgm2: 0.72
  delay: {k0: 4, lambda: 0.5}
  bus: ideal
compensation:
  strategy: suppressor
  multiple: 10
input:
  type: torque_sine
  frequency_hz: 1.0
  amplitude_nm: 2.0
)";

std::string error_of(const std::string& path, const std::vector<std::string>& sets = {}) {
  try {
    load_scenario(path, sets);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Scenario, Table1LoadsAsThePaperSays) {
  const Scenario s = load_scenario(kTable1);
  EXPECT_EQ(s.controller.design.period_s, 0.04);
  EXPECT_EQ(s.controller.design.shaft_inertia_kgm2, 0.72);
  EXPECT_EQ(s.controller.design.delay_cycles, 4);
  EXPECT_EQ(s.controller.design.delay_fraction, 0.5);
  EXPECT_EQ(s.wind.kind, model::WindConfig::Kind::kKaimal);
  EXPECT_EQ(s.controller.input, control::ControllerConfig::Input::kWind);
  EXPECT_EQ(s.turbine.name, "small-52kw");
}

TEST(Scenario, EveryDocumentedKeyIsSettable) {
  const Scenario s =
      load_scenario(kTable1, {"bench.period_s=0.02", "bench.inertia_kgm2=1.5", "bench.delay.k0=2",
                              "bench.delay.lambda=0.25", "compensation.strategy=corrector",
                              "compensation.multiple=3", "duration_s=20", "input.type=torque_sine",
                              "input.frequency_hz=2", "input.amplitude_nm=3", "wind.type=constant",
                              "wind.mean_mps=9", "wind.seed=4"});
  const auto& d = s.controller.design;
  EXPECT_EQ(d.period_s, 0.02);
  EXPECT_EQ(d.shaft_inertia_kgm2, 1.5);
  EXPECT_EQ(d.delay_cycles, 2);
  EXPECT_EQ(d.delay_fraction, 0.25);
  EXPECT_EQ(s.controller.strategy, control::StrategyKind::kCorrector);
  EXPECT_EQ(d.multiple, 3.0);
  EXPECT_EQ(s.duration_s, 20.0);
  EXPECT_EQ(s.controller.sine_frequency_hz, 2.0);
  EXPECT_EQ(s.controller.sine_amplitude_nm, 3.0);
  EXPECT_EQ(s.wind.mean_mps, 9.0);
}

TEST(Scenario, ProtectionPlantAndFaultKeys) {
  const Scenario s = load_scenario(
      kTable1, {"protection.torque_limit_nm=300", "protection.torque_rate_limit_nmps=1000",
                "protection.max_saturated_cycles=10", "protection.overspeed_radps=250",
                "protection.underspeed_radps=-5", "protection.max_missing_feedback=7",
                "protection.frozen_sensor_cycles=12", "protection.frozen_min_change_radps=0.5",
                "protection.fault_ramp_s=1.5", "plant.inertia_kgm2=0.8", "plant.delay.k0=5",
                "plant.delay.lambda=0.25", "emulator.faults.burst_start_s=3",
                "emulator.faults.burst_cycles=4", "emulator.faults.burst_every_s=2",
                "emulator.faults.corrupt_frame_fraction=0.2"});
  const control::ProtectionConfig& p = s.controller.protection;
  EXPECT_EQ(p.torque_limit_nm, 300.0);
  EXPECT_EQ(p.torque_rate_limit_nmps, 1000.0);
  EXPECT_EQ(p.max_saturated_cycles, 10);
  EXPECT_EQ(p.overspeed_radps, 250.0);
  EXPECT_EQ(p.underspeed_radps, -5.0);
  EXPECT_EQ(p.max_missing_feedback, 7);
  EXPECT_EQ(p.frozen_sensor_cycles, 12);
  EXPECT_EQ(p.frozen_min_change_radps, 0.5);
  EXPECT_EQ(p.fault_ramp_s, 1.5);
  // The plant goes to the emulator; the design keeps bench.*.
  const emulator::EmulatorConfig e = sim::emulator_config(s, sim::initial_operating_point(s));
  EXPECT_EQ(e.inertia_kgm2, 0.8);
  EXPECT_DOUBLE_EQ(e.delay_s, 5.25 * 0.04);
  EXPECT_EQ(s.controller.design.shaft_inertia_kgm2, 0.72);
  EXPECT_EQ(s.controller.design.delay_cycles, 4);
  EXPECT_EQ(e.faults.burst_start_s, 3.0);
  EXPECT_EQ(e.faults.burst_cycles, 4);
  EXPECT_EQ(e.faults.burst_every_s, 2.0);
  EXPECT_EQ(e.faults.corrupt_frame_fraction, 0.2);
  // Without a plant key the plant is the design.
  const Scenario d = load_scenario(kTable1);
  EXPECT_DOUBLE_EQ(d.emulator.delay_s, d.controller.design.delay_s());
  EXPECT_EQ(d.emulator.inertia_kgm2, d.controller.design.shaft_inertia_kgm2);

  EXPECT_THAT(error_of(kTable1, {"protection.underspeed_radps=300"}),
              HasSubstr("key 'protection.underspeed_radps': found '300'"));
  EXPECT_THAT(error_of(kTable1, {"protection.torque_limit_nm=0"}),
              HasSubstr("key 'protection.torque_limit_nm': found '0', expected a number in (0,"));
  EXPECT_THAT(error_of(kTable1, {"protection.max_missing_feedback=0"}),
              HasSubstr("key 'protection.max_missing_feedback': found '0'"));
  EXPECT_THAT(error_of(kTable1, {"protection.fault_ramp_s=.nan"}), HasSubstr("found '.nan'"));
  EXPECT_THAT(error_of(kTable1, {"plant.delay.lambda=1"}),
              HasSubstr("key 'plant.delay.lambda': found '1', expected a number in [0, 1)"));
  EXPECT_THAT(error_of(kTable1, {"plant.typo=1"}), HasSubstr("unknown key 'plant.typo'"));
  EXPECT_THAT(error_of(kTable1, {"emulator.faults.corrupt_frame_fraction=0.1", "bench.bus=ideal"}),
              HasSubstr("use bench.bus: canopen"));
  EXPECT_THAT(
      error_of(kTable1, {"emulator.faults.burst_cycles=30", "emulator.faults.burst_every_s=1"}),
      HasSubstr("longer than burst_cycles periods"));
}

// plant.delay_change: the plant's delay from a time on, all three keys required, the error
// naming the key.
TEST(Scenario, PlantDelayChange) {
  const Scenario s =
      load_scenario(kTable1, {"plant.delay_change.at_s=150.0", "plant.delay_change.k0=5",
                              "plant.delay_change.lambda=0.2"});
  ASSERT_TRUE(s.emulator.delay_change.has_value());
  EXPECT_EQ(s.emulator.delay_change->at_s, 150.0);
  EXPECT_DOUBLE_EQ(s.emulator.delay_change->delay_s, 5.2 * 0.04);
  EXPECT_DOUBLE_EQ(s.emulator.delay_s, 4.5 * 0.04);  // before the change: the plant's (design's)
  EXPECT_EQ(s.controller.design.delay_cycles, 4);    // the design is left alone
  const emulator::EmulatorConfig e = sim::emulator_config(s, sim::initial_operating_point(s));
  ASSERT_TRUE(e.delay_change.has_value());
  EXPECT_DOUBLE_EQ(e.delay_change->delay_s, 5.2 * 0.04);
  EXPECT_FALSE(load_scenario(kTable1).emulator.delay_change.has_value());
  // As one mapping, and with a plant.delay of its own.
  const Scenario m = load_scenario(
      kTable1, {"plant.delay_change={at_s: 20, k0: 2, lambda: 0}", "plant.delay.k0=6"});
  ASSERT_TRUE(m.emulator.delay_change.has_value());
  EXPECT_EQ(m.emulator.delay_change->at_s, 20.0);
  EXPECT_DOUBLE_EQ(m.emulator.delay_change->delay_s, 2.0 * 0.04);
  EXPECT_DOUBLE_EQ(m.emulator.delay_s, 6.5 * 0.04);
  // k0 = 0 is a delay the ideal bus's loader takes.
  EXPECT_NO_THROW(
      load_scenario(kTable1, {"bench.bus=ideal", "plant.delay_change.at_s=1",
                              "plant.delay_change.k0=0", "plant.delay_change.lambda=0.5"}));

  EXPECT_THAT(error_of(kTable1, {"plant.delay_change.at_s=150", "plant.delay_change.lambda=0.2"}),
              HasSubstr("key 'plant.delay_change.k0': found nothing, expected an integer in"));
  EXPECT_THAT(error_of(kTable1, {"plant.delay_change.k0=5", "plant.delay_change.lambda=0.2"}),
              HasSubstr("key 'plant.delay_change.at_s'"));
  EXPECT_THAT(error_of(kTable1, {"plant.delay_change.at_s=150", "plant.delay_change.k0=5"}),
              HasSubstr("key 'plant.delay_change.lambda'"));
  EXPECT_THAT(
      error_of(kTable1, {"plant.delay_change.at_s=300", "plant.delay_change.k0=5",
                         "plant.delay_change.lambda=0.2"}),
      HasSubstr("key 'plant.delay_change.at_s': found '300', expected a number in [0, 300)"));
  EXPECT_THAT(error_of(kTable1, {"plant.delay_change.at_s=-1", "plant.delay_change.k0=5",
                                 "plant.delay_change.lambda=0.2"}),
              HasSubstr("key 'plant.delay_change.at_s': found '-1'"));
  EXPECT_THAT(error_of(kTable1, {"plant.delay_change.at_s=150", "plant.delay_change.k0=0",
                                 "plant.delay_change.lambda=0.2"}),
              HasSubstr("key 'plant.delay_change.k0': found '0', expected a delay of at least one "
                        "cycle (k0 >= 1) with bench.bus: canopen"));
  EXPECT_THAT(error_of(kTable1, {"plant.delay_change.at_s=150", "plant.delay_change.k0=63",
                                 "plant.delay_change.lambda=0.2"}),
              HasSubstr("key 'plant.delay_change.k0': found '63'"));
  EXPECT_THAT(error_of(kTable1, {"plant.delay_change.at_s=150", "plant.delay_change.k0=5",
                                 "plant.delay_change.lambda=1"}),
              HasSubstr("key 'plant.delay_change.lambda': found '1', expected a number in [0, 1)"));
  EXPECT_THAT(error_of(kTable1, {"plant.delay_change.at_s=150", "plant.delay_change.k0=5",
                                 "plant.delay_change.lambda=0.2", "plant.delay_change.when=3"}),
              HasSubstr("unknown key 'plant.delay_change.when'"));
  EXPECT_THAT(error_of(kTable1, {"plant.delay_change=5"}),
              HasSubstr("key 'plant.delay_change': found '5', expected a mapping"));
  // From a file: its line and column.
  TempDir dir;
  const std::string f = dir.write("d.yaml", std::string(kMinimal) +
                                                "plant:\n  delay_change: {at_s: 20, k0: 5, "
                                                "lambda: 0.2}\n");
  EXPECT_THAT(error_of(f), HasSubstr("d.yaml:15:24: key 'plant.delay_change.at_s': found '20', "
                                     "expected a number in [0, 10)"));
}

// compensation.design and its tuning block, and the identification block: read into the
// controller's configuration.
TEST(Scenario, SelfTuningKeysAreRead) {
  const Scenario plain = load_scenario(kTable1);
  EXPECT_EQ(plain.controller.tuning.mode, control::DesignMode::kConfigured);
  EXPECT_FALSE(plain.controller.excitation.enabled());

  const Scenario s = load_scenario(kTable1, {"compensation.design=tracking",
                                             "compensation.tuning.k0_min=2",
                                             "compensation.tuning.k0_max=9",
                                             "compensation.tuning.forgetting=0.995",
                                             "compensation.tuning.estimate_friction=true",
                                             "compensation.tuning.min_rows=300",
                                             "compensation.tuning.max_lambda_half_width=0.04",
                                             "compensation.tuning.max_inertia_rel_half_width=0.03",
                                             "compensation.tuning.delay_tolerance_cycles=0.1",
                                             "compensation.tuning.inertia_tolerance=0.05",
                                             "compensation.tuning.min_interval_s=7.5",
                                             "compensation.tuning.switch_ramp_s=2",
                                             "identification.excitation=multisine",
                                             "identification.amplitude_nm=3",
                                             "identification.start_s=5",
                                             "identification.duration_s=20",
                                             "identification.max_duration_s=45",
                                             "identification.prbs_order=9",
                                             "identification.prbs_hold_cycles=3",
                                             "identification.components=12",
                                             "identification.min_frequency_hz=0.2",
                                             "identification.max_frequency_hz=4",
                                             "identification.seed=42"});
  const control::SelfTuningConfig& t = s.controller.tuning;
  EXPECT_EQ(t.mode, control::DesignMode::kTracking);
  EXPECT_EQ(t.k0_min, 2);
  EXPECT_EQ(t.k0_max, 9);
  EXPECT_EQ(t.forgetting, 0.995);
  EXPECT_TRUE(t.estimate_friction);
  EXPECT_EQ(t.min_rows, 300u);
  EXPECT_EQ(t.max_lambda_half_width, 0.04);
  EXPECT_EQ(t.max_inertia_rel_half_width, 0.03);
  EXPECT_EQ(t.delay_tolerance_cycles, 0.1);
  EXPECT_EQ(t.inertia_tolerance, 0.05);
  EXPECT_EQ(t.min_interval_s, 7.5);
  EXPECT_EQ(t.switch_ramp_s, 2.0);
  const control::ExcitationConfig& x = s.controller.excitation;
  EXPECT_EQ(x.kind, control::ExcitationConfig::Kind::kMultisine);
  EXPECT_EQ(x.amplitude_nm, 3.0);
  EXPECT_EQ(x.start_s, 5.0);
  EXPECT_EQ(x.duration_s, 20.0);
  EXPECT_EQ(x.max_duration_s, 45.0);
  EXPECT_EQ(x.latest_end_s(), 50.0);
  EXPECT_EQ(x.prbs_order, 9);
  EXPECT_EQ(x.prbs_hold_cycles, 3);
  EXPECT_EQ(x.components, 12);
  EXPECT_EQ(x.min_frequency_hz, 0.2);
  EXPECT_EQ(x.max_frequency_hz, 4.0);
  EXPECT_EQ(x.seed, 42u);
  EXPECT_TRUE(x.enabled());

  // identified with a PRBS block, as one mapping; the defaults of the keys not given.
  const Scenario i = load_scenario(
      kTable1, {"compensation.design=identified",
                "identification={excitation: prbs, amplitude_nm: 2, duration_s: 10}"});
  EXPECT_EQ(i.controller.tuning.mode, control::DesignMode::kIdentified);
  EXPECT_EQ(i.controller.excitation.kind, control::ExcitationConfig::Kind::kPrbs);
  EXPECT_EQ(i.controller.excitation.start_s, 0.0);
  EXPECT_EQ(i.controller.excitation.end_s(), 10.0);
  EXPECT_EQ(i.controller.excitation.latest_end_s(), 10.0);  // not extended unless asked
  EXPECT_FALSE(i.controller.excitation.extendable());
  const control::SelfTuningConfig defaults;
  EXPECT_EQ(i.controller.tuning.k0_min, defaults.k0_min);
  EXPECT_EQ(i.controller.tuning.k0_max, defaults.k0_max);
  EXPECT_EQ(i.controller.tuning.switch_ramp_s, defaults.switch_ramp_s);
  const control::ExcitationConfig xd;
  EXPECT_EQ(i.controller.excitation.prbs_order, xd.prbs_order);
  EXPECT_EQ(i.controller.excitation.max_frequency_hz, xd.max_frequency_hz);
  // The edges: a window to the end of the run, the Nyquist frequency, a band of one frequency,
  // the eight candidates k0_min .. k0_min + 7.
  EXPECT_NO_THROW(load_scenario(
      kTable1, {"identification.excitation=multisine", "identification.amplitude_nm=1",
                "identification.start_s=100", "identification.duration_s=200",
                "identification.max_frequency_hz=12.5"}));
  EXPECT_NO_THROW(load_scenario(
      kTable1, {"identification.excitation=multisine", "identification.amplitude_nm=1",
                "identification.duration_s=20", "identification.max_frequency_hz=0.1"}));
  EXPECT_NO_THROW(
      load_scenario(kTable1, {"compensation.tuning.k0_min=3", "compensation.tuning.k0_max=10"}));
  EXPECT_NO_THROW(
      load_scenario(kTable1, {"identification.excitation=prbs", "identification.amplitude_nm=2",
                              "identification.start_s=0", "identification.duration_s=10",
                              "compensation.tuning.max_lambda_half_width=1",
                              "compensation.tuning.max_inertia_rel_half_width=1"}));
}

TEST(Scenario, SelfTuningRefusalsNameTheKey) {
  const std::vector<std::string> prbs = {"identification.excitation=prbs",
                                         "identification.amplitude_nm=2",
                                         "identification.duration_s=10"};
  auto with = [&](std::vector<std::string> extra) {
    extra.insert(extra.begin(), prbs.begin(), prbs.end());
    return error_of(kTable1, extra);
  };
  EXPECT_EQ(with({}), "(no error)");
  EXPECT_THAT(error_of(kTable1, {"compensation.design=identified"}),
              HasSubstr("key 'identification': found nothing, expected an identification block"));
  EXPECT_THAT(error_of(kTable1, {"compensation.design=identified"}),
              HasSubstr("compensation.design identified"));
  EXPECT_THAT(error_of(kTable1, {"compensation.design=automatic"}),
              HasSubstr("key 'compensation.design': found 'automatic', expected one of "
                        "configured, identified, tracking"));
  // The window beyond the run (300 s).
  EXPECT_THAT(with({"identification.duration_s=301"}),
              HasSubstr("key 'identification.duration_s': found '301'"));
  EXPECT_THAT(with({"identification.start_s=295"}),
              HasSubstr("key 'identification.duration_s': found '10'"));
  EXPECT_THAT(with({"identification.start_s=300"}),
              HasSubstr("key 'identification.start_s': found '300'"));
  EXPECT_THAT(with({"identification.max_duration_s=9"}),
              HasSubstr("key 'identification.max_duration_s': found '9', expected a number in "
                        "[10, 300]"));
  EXPECT_THAT(with({"identification.start_s=280", "identification.max_duration_s=30"}),
              HasSubstr("key 'identification.max_duration_s': found '30'"));
  EXPECT_THAT(with({"identification.duration_s=0"}),
              HasSubstr("key 'identification.duration_s': found '0'"));
  EXPECT_THAT(with({"identification.amplitude_nm=0"}),
              HasSubstr("key 'identification.amplitude_nm': found '0'"));
  EXPECT_THAT(with({"identification.amplitude_nm=-1"}),
              HasSubstr("key 'identification.amplitude_nm': found '-1'"));
  // Nyquist at 40 ms: 12.5 Hz.
  EXPECT_THAT(with({"identification.max_frequency_hz=12.6"}),
              HasSubstr("key 'identification.max_frequency_hz': found '12.6', expected a number "
                        "in (0, 12.5]"));
  EXPECT_THAT(with({"identification.max_frequency_hz=0"}),
              HasSubstr("key 'identification.max_frequency_hz': found '0'"));
  EXPECT_THAT(with({"identification.min_frequency_hz=6"}),
              HasSubstr("key 'identification.min_frequency_hz': found '6'"));
  EXPECT_THAT(with({"identification.min_frequency_hz=0"}),
              HasSubstr("key 'identification.min_frequency_hz': found '0'"));
  EXPECT_THAT(with({"identification.prbs_order=25"}),
              HasSubstr("key 'identification.prbs_order': found '25'"));
  EXPECT_THAT(with({"identification.prbs_hold_cycles=0"}),
              HasSubstr("key 'identification.prbs_hold_cycles': found '0'"));
  EXPECT_THAT(with({"identification.components=33"}),
              HasSubstr("key 'identification.components': found '33'"));
  EXPECT_THAT(with({"identification.excitation=chirp"}),
              HasSubstr("key 'identification.excitation': found 'chirp', expected one of prbs, "
                        "multisine"));
  EXPECT_THAT(with({"identification.order=3"}), HasSubstr("unknown key 'identification.order'"));
  EXPECT_THAT(error_of(kTable1, {"identification.amplitude_nm=2", "identification.duration_s=10"}),
              HasSubstr("key 'identification.excitation': found nothing"));
  // The tuning block.
  EXPECT_THAT(error_of(kTable1, {"compensation.tuning.k0_min=4", "compensation.tuning.k0_max=3"}),
              HasSubstr("key 'compensation.tuning.k0_max': found '3', expected an integer in "
                        "[4, 11]"));
  EXPECT_THAT(error_of(kTable1, {"compensation.tuning.k0_max=9"}),
              HasSubstr("key 'compensation.tuning.k0_max': found '9', expected an integer in "
                        "[1, 8]"));
  EXPECT_THAT(error_of(kTable1, {"compensation.tuning.forgetting=0.8"}),
              HasSubstr("key 'compensation.tuning.forgetting': found '0.8'"));
  EXPECT_THAT(error_of(kTable1, {"compensation.tuning.max_lambda_half_width=0"}),
              HasSubstr("key 'compensation.tuning.max_lambda_half_width': found '0'"));
  EXPECT_THAT(error_of(kTable1, {"compensation.tuning.max_inertia_rel_half_width=0"}),
              HasSubstr("key 'compensation.tuning.max_inertia_rel_half_width': found '0'"));
  EXPECT_THAT(error_of(kTable1, {"compensation.tuning.min_interval_s=-1"}),
              HasSubstr("key 'compensation.tuning.min_interval_s': found '-1'"));
  EXPECT_THAT(error_of(kTable1, {"compensation.tuning.switch_ramp_s=601"}),
              HasSubstr("key 'compensation.tuning.switch_ramp_s': found '601'"));
  EXPECT_THAT(error_of(kTable1, {"compensation.tuning.min_rows=10"}),
              HasSubstr("key 'compensation.tuning.min_rows': found '10'"));
  EXPECT_THAT(error_of(kTable1, {"compensation.tuning.k0=3"}),
              HasSubstr("unknown key 'compensation.tuning.k0'"));
}

// The CANopen bus: the drive files the scenario names, their node ids overridable, the generator
// modes, and what cannot be a CANopen bench refused with the key.
TEST(Scenario, CanopenBusFromTheDriveFiles) {
  const Scenario s = load_scenario(kTable1);
  EXPECT_TRUE(s.canopen_bus);
  EXPECT_EQ(s.can.drive.plan.node_id, 1);
  EXPECT_EQ(s.can.drive.name, "wtsim emulated drive");
  ASSERT_TRUE(s.can.generator.has_value());
  EXPECT_EQ(s.can.generator->plan.node_id, 2);
  EXPECT_EQ(s.can.generator_mode, bench::GeneratorMode::kCommanded);
  EXPECT_EQ(s.can.master_node, 16);
  EXPECT_DOUBLE_EQ(s.can.drive.plan.units.rated_torque_nm, 100.0);
  const canopen::MasterConfig mc = bench::master_config(s.can);
  ASSERT_EQ(mc.nodes.size(), 2u);
  EXPECT_TRUE(mc.nodes[1].commanded);

  const Scenario m = load_scenario(
      kTable1, {"can.generator_mode=measured", "can.drive_node=5", "can.generator_node=6"});
  EXPECT_TRUE(m.controller.generator_measured);
  EXPECT_EQ(m.can.drive.plan.node_id, 5);
  EXPECT_EQ(m.can.generator->plan.node_id, 6);
  EXPECT_FALSE(bench::master_config(m.can).nodes[1].commanded);
  const Scenario n = load_scenario(kTable1, {"can.generator_mode=none"});
  EXPECT_FALSE(n.can.generator.has_value());
  EXPECT_EQ(bench::master_config(n.can).nodes.size(), 1u);

  EXPECT_THAT(error_of(kTable1, {"can.generator_mode=sometimes"}),
              HasSubstr("key 'can.generator_mode': found 'sometimes', expected one of commanded, "
                        "measured, none"));
  EXPECT_THAT(error_of(kTable1, {"can.generator_node=1"}), HasSubstr("key 'can.drive_node'"));
  EXPECT_THAT(error_of(kTable1, {"can.generator_node=1"}), HasSubstr("given twice"));
  EXPECT_THAT(error_of(kTable1, {"can.drive_file=nowhere.yaml"}), HasSubstr("nowhere.yaml"));
  EXPECT_THAT(error_of(kTable1, {"can.drive_consumer_ms=50"}),
              HasSubstr("key 'can.drive_consumer_ms': found '50'"));
  EXPECT_THAT(error_of(kTable1, {"bench.delay.k0=0", "plant.delay.k0=0"}),
              HasSubstr("at least one cycle"));
  // The ideal bus needs no drive file.
  TempDir dir;
  EXPECT_NO_THROW(load_scenario(dir.write("i.yaml", kMinimal)));
  EXPECT_THAT(error_of(dir.write(
                  "c.yaml", std::string(kMinimal).replace(std::string(kMinimal).find("bus: ideal"),
                                                          10, "bus: canopen"))),
              HasSubstr("key 'can': found nothing, expected a drive file"));
}

TEST(Scenario, ErrorsNameFileLineColumnAndKey) {
  TempDir dir;
  std::string text = kMinimal;
  const auto bad_type =
      dir.write("a.yaml", std::string(text).replace(text.find("0.72"), 4, "heavy"));
  const std::string e1 = error_of(bad_type);
  EXPECT_THAT(e1, HasSubstr("a.yaml:4:17: key 'bench.inertia_kgm2': found 'heavy'"));
  EXPECT_THAT(e1, HasSubstr("expected a number > 0"));

  const auto unknown = dir.write("b.yaml", text + "bnech: {}\n");
  EXPECT_THAT(error_of(unknown), HasSubstr("b.yaml:14:1: unknown key 'bnech'"));
  const auto nested = dir.write(
      "c.yaml", std::string(text).replace(text.find("bench:\n"), 7, "bench:\n  peroid_s: 1\n"));
  EXPECT_THAT(error_of(nested), HasSubstr("unknown key 'bench.peroid_s'"));

  const auto missing =
      dir.write("d.yaml", std::string(text).replace(text.find("  multiple: 10\n"), 15, ""));
  EXPECT_THAT(error_of(missing), HasSubstr("key 'compensation.multiple': found nothing"));
  EXPECT_THAT(error_of(missing), HasSubstr("required"));

  const auto nan = dir.write("e.yaml", std::string(text).replace(text.find("0.72"), 4, ".nan"));
  EXPECT_THAT(error_of(nan), HasSubstr("found '.nan'"));
  const auto huge = dir.write("f.yaml", std::string(text).replace(text.find("0.72"), 4, "1e400"));
  EXPECT_THAT(error_of(huge), HasSubstr("found '1e400'"));
  const auto lambda =
      dir.write("g.yaml", std::string(text).replace(text.find("lambda: 0.5"), 11, "lambda: 1"));
  EXPECT_THAT(error_of(lambda),
              HasSubstr("key 'bench.delay.lambda': found '1', expected a number in [0, 1)"));
  const auto strat =
      dir.write("h.yaml", std::string(text).replace(text.find("suppressor"), 10, "supressor"));
  EXPECT_THAT(error_of(strat),
              HasSubstr("expected one of none, conventional, corrector, suppressor"));

  EXPECT_THAT(error_of(dir.write("empty.yaml", "")), HasSubstr("empty.yaml: is empty"));
  EXPECT_THAT(error_of(dir.write("list.yaml", "- 1\n")), HasSubstr("expected a mapping"));
  EXPECT_THAT(error_of(dir.write("broken.yaml", "a: [1, 2\n")), HasSubstr("malformed YAML"));
  EXPECT_THAT(error_of(dir.path().string()), HasSubstr("is a directory"));
  EXPECT_THAT(error_of((dir.path() / "nope.yaml").string()), HasSubstr("no such file"));
}

TEST(Scenario, MissingListKeysAreConfigErrors) {
  // Found by fuzz_scenario: a missing generator.profile escaped as YAML::InvalidNode.
  TempDir dir;
  const std::string text = std::string(kMinimal) +
                           "turbine: {rotor_radius_m: 6.5, gearbox_ratio: 11, generator: "
                           "{law: profile, pvofile: [[0, 10]]}}\n";
  const std::string e = error_of(dir.write("p.yaml", text));
  EXPECT_THAT(e, HasSubstr("key 'turbine.generator.profile': found nothing"));
  EXPECT_THAT(e, HasSubstr("p.yaml:14:"));
}

TEST(Scenario, OverrideErrorsNameTheSetFlag) {
  EXPECT_THAT(error_of(kTable1, {"bench.delay.k0=-1"}),
              HasSubstr("--set bench.delay.k0=-1: key 'bench.delay.k0': found '-1'"));
  EXPECT_THAT(error_of(kTable1, {"bench.typo=1"}),
              HasSubstr("--set bench.typo=1: unknown key 'bench.typo'"));
  EXPECT_THAT(error_of(kTable1, {"no-equals"}), HasSubstr("expected key.path=value"));
  EXPECT_THAT(error_of(kTable1, {"duration_s.x=1"}), HasSubstr("is not a mapping"));
}

TEST(Scenario, WindFileMustCoverTheRun) {
  TempDir dir;
  const auto csv = dir.write("w.csv", "time_s,speed_mps\n0,8\n5,9\n");
  const auto scn =
      dir.write("s.yaml", std::string(kMinimal).replace(
                              std::string(kMinimal).find("type: torque_sine"), 17, "type: wind") +
                              "turbine: " + kTable1.substr(0, kTable1.rfind('/')) +
                              "/../turbines/small-52kw.yaml\nwind: {type: csv, file: w.csv}\n");
  EXPECT_THAT(error_of(scn), HasSubstr("key 'wind.file'"));
  EXPECT_THAT(error_of(scn), HasSubstr("ends at t = 5"));
  // A file that covers the run but not the preview's look-ahead past its end: not known ahead.
  // The table's (k0, lambda0) = (4, 0.5) at 40 ms reads up to (4 + 2) 40 ms = 0.24 s ahead.
  EXPECT_EQ(error_of(scn, {"duration_s=4.7", "compensation.preview=wind"}), "(no error)");
  EXPECT_THAT(error_of(scn, {"duration_s=4.8", "compensation.preview=wind"}),
              HasSubstr("key 'wind.file'"));
  // k0 = 2: (2 + 2) 40 ms = 0.16 s.
  EXPECT_EQ(error_of(scn, {"duration_s=4.8", "compensation.preview=wind", "bench.delay.k0=2"}),
            "(no error)");
  EXPECT_EQ(error_of(scn, {"duration_s=5"}), "(no error)");
  EXPECT_THAT(error_of(scn, {"duration_s=5", "compensation.preview=wind"}),
              HasSubstr("key 'wind.file'"));
  EXPECT_THAT(error_of(scn, {"duration_s=5", "compensation.preview=wind"}),
              HasSubstr("that compensation.preview: wind reads ahead"));
}

// compensation.preview: none by default, wind read; refused, naming the key, where the wind is
// not read ahead (torque_sine) or the turbine's own pitch loop would have to be predicted.
TEST(Scenario, PreviewIsReadAndRefusedWhereItCannotPredict) {
  EXPECT_EQ(load_scenario(kTable1).controller.preview, control::ControllerConfig::Preview::kNone);
  EXPECT_EQ(load_scenario(kTable1, {"compensation.preview=wind"}).controller.preview,
            control::ControllerConfig::Preview::kWind);
  EXPECT_THAT(error_of(kTable1, {"compensation.preview=model"}),
              HasSubstr("key 'compensation.preview': found 'model', expected one of none, wind"));
  EXPECT_THAT(error_of(kTable1, {"compensation.preview=wind", "input.type=torque_sine"}),
              HasSubstr("key 'compensation.preview': found 'wind', expected none with input.type "
                        "torque_sine"));
  EXPECT_THAT(
      error_of(test::kSource + "/config/scenarios/nrel-5mw.yaml", {"compensation.preview=wind"}),
      HasSubstr("key 'compensation.preview': found 'wind', expected none with a turbine "
                "that has its own controller"));
  // Every wind this program builds is known ahead (each built for the whole run).
  for (const char* type : {"constant", "step", "ramp", "sine", "kaimal"}) {
    SCOPED_TRACE(type);
    EXPECT_EQ(error_of(kTable1, {"compensation.preview=wind", std::string("wind.type=") + type,
                                 "wind.step_time_s=5", "wind.step_to_mps=9", "wind.ramp_start_s=5",
                                 "wind.ramp_end_s=9", "wind.ramp_to_mps=9",
                                 "wind.sine_amplitude_mps=1", "wind.sine_frequency_hz=0.1"}),
              "(no error)");
  }
  for (auto kind : {model::WindConfig::Kind::kOpenFast, model::WindConfig::Kind::kCsv}) {
    EXPECT_TRUE(model::known_ahead(kind));
  }
}

}  // namespace
}  // namespace wtsim::config
