// The operator page's data (web::LiveFeed, web::LiveStatus, series_json, the recorded run's
// points and status) and the telemetry CSV reader they are fed from (sim::parse_telemetry_csv),
// against closed forms and against the offline bench's own metrics of the same records.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "common.hpp"
#include "wtsim/bench/bus_config.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/control/telemetry.hpp"
#include "wtsim/sim/offline_bench.hpp"
#include "wtsim/web/live.hpp"
#include "wtsim/web/recorded.hpp"
#include "wtsim/web/server.hpp"

namespace wtsim::web {
namespace {

using nlohmann::json;
using std::chrono::milliseconds;

using test::kTable1;

// The linear input: the references need neither the turbine nor the wind.
config::Scenario sine_scenario() {
  return config::load_scenario(kTable1, {"input.type=torque_sine", "duration_s=20"});
}

LiveSample sample_at(std::uint64_t k, double period) {
  LiveSample x;
  x.rec.time_s = static_cast<double>(k) * period;
  x.rec.speed_radps = 100.0 + 0.01 * static_cast<double>(k);
  x.rec.delta_torque_nm = 1.0;
  return x;
}

std::vector<double> times_of(const json& series) {
  std::vector<double> t;
  for (const json& v : series.at("t")) t.push_back(v.get<double>());
  return t;
}

// --- parse_address -------------------------------------------------------------------------

TEST(WebAddress, ParsesHostPortAndTheDefaults) {
  const Address a = parse_address("127.0.0.1:8080");
  EXPECT_EQ(a.host, "127.0.0.1");
  EXPECT_EQ(a.port, 8080);
  const Address b = parse_address(":9000");
  EXPECT_EQ(b.host, "127.0.0.1");
  EXPECT_EQ(b.port, 9000);
  const Address c = parse_address("8080");
  EXPECT_EQ(c.host, "127.0.0.1");
  EXPECT_EQ(c.port, 8080);
  const Address d = parse_address("0.0.0.0:0");
  EXPECT_EQ(d.host, "0.0.0.0");
  EXPECT_EQ(d.port, 0);
  const Address e = parse_address("localhost:65535");
  EXPECT_EQ(e.host, "localhost");
  EXPECT_EQ(e.port, 65535);
}

TEST(WebAddress, RefusesWhatIsNoAddress) {
  for (const char* bad : {"", "host:", "x:70000", "a:b", "-1", "65536", ":", "1:2x", "80 "}) {
    SCOPED_TRACE(bad);
    try {
      parse_address(bad);
      ADD_FAILURE() << "accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("HOST:PORT"), std::string::npos) << e.what();
    }
  }
}

// --- LiveFeed's ring -------------------------------------------------------------------------

TEST(WebLiveFeed, KeepsTheLastHistoryAndHandsOutWhatIsNew) {
  const config::Scenario s = sine_scenario();
  const double period = s.controller.design.period_s;
  ASSERT_DOUBLE_EQ(period, 0.04);
  // capacity ceil(0.4 / 0.04) + 1 = 11 points.
  LiveFeed feed(s, nullptr, nullptr, nullptr, 0.4);
  constexpr std::size_t kCapacity = 11;
  std::uint64_t last = 12345;
  EXPECT_EQ(json::parse(feed.points_json(0, &last)).at("t").size(), 0u);
  EXPECT_EQ(last, 0u);
  for (std::uint64_t k = 1; k <= 100; ++k) feed.push(sample_at(k, period));
  EXPECT_EQ(feed.last_seq(), 100u);

  const json all = json::parse(feed.points_json(0, &last));
  EXPECT_EQ(last, 100u);
  const std::vector<double> t = times_of(all);
  ASSERT_EQ(t.size(), kCapacity);
  for (std::size_t i = 0; i < t.size(); ++i) {
    EXPECT_NEAR(t[i], static_cast<double>(100 - kCapacity + 1 + i) * period, 1e-9) << i;
  }
  const json speed = all.at("speed");
  EXPECT_NEAR(speed.back().get<double>(), 101.0, 1e-5);

  const std::vector<double> t95 = times_of(json::parse(feed.points_json(95, &last)));
  EXPECT_EQ(last, 100u);
  ASSERT_EQ(t95.size(), 5u);
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_NEAR(t95[i], static_cast<double>(96 + i) * period, 1e-9);
  }
  EXPECT_EQ(times_of(json::parse(feed.points_json(100, &last))).size(), 0u);
  EXPECT_EQ(last, 100u);
  // A cursor beyond the last point (a reader of an earlier feed): nothing, and the last.
  EXPECT_EQ(times_of(json::parse(feed.points_json(1000, &last))).size(), 0u);
  EXPECT_EQ(last, 100u);
  // Fallen behind by more than the history: the newest 11, the rest dropped for it.
  const std::vector<double> t3 = times_of(json::parse(feed.points_json(3, nullptr)));
  ASSERT_EQ(t3.size(), kCapacity);
  EXPECT_NEAR(t3.front(), 90.0 * period, 1e-9);
  EXPECT_NEAR(t3.back(), 100.0 * period, 1e-9);
  // Exactly at the edge of the history: the 11 after 89.
  EXPECT_EQ(times_of(json::parse(feed.points_json(89, nullptr))).size(), kCapacity);
  EXPECT_EQ(times_of(json::parse(feed.points_json(90, nullptr))).size(), kCapacity - 1);
}

TEST(WebLiveFeed, WaitNewerReturnsAtOnceWhenThereIsSomethingOrTheFeedIsClosed) {
  const config::Scenario s = sine_scenario();
  const double period = s.controller.design.period_s;
  LiveFeed feed(s, nullptr, nullptr, nullptr, 1.0);
  for (std::uint64_t k = 1; k <= 3; ++k) feed.push(sample_at(k, period));
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(feed.wait_newer(2, milliseconds(20000)));
  EXPECT_TRUE(feed.wait_newer(0, milliseconds(20000)));
  EXPECT_FALSE(feed.wait_newer(3, milliseconds(1)));  // nothing newer: the timeout
  EXPECT_FALSE(feed.closed());

  // A waiter is woken by a push (true) ...
  auto woken =
      std::async(std::launch::async, [&] { return feed.wait_newer(3, milliseconds(20000)); });
  feed.push(sample_at(4, period));
  ASSERT_EQ(woken.wait_for(std::chrono::seconds(20)), std::future_status::ready);
  EXPECT_TRUE(woken.get());
  // ... and by close() (false: nothing newer).
  auto closing =
      std::async(std::launch::async, [&] { return feed.wait_newer(4, milliseconds(60000)); });
  feed.close();
  ASSERT_EQ(closing.wait_for(std::chrono::seconds(30)), std::future_status::ready);
  EXPECT_FALSE(closing.get());
  EXPECT_TRUE(feed.closed());
  EXPECT_FALSE(feed.wait_newer(4, milliseconds(60000)));
  EXPECT_TRUE(feed.wait_newer(3, milliseconds(60000)));  // closed, but there is something newer
  // None of the waits above ran into its 60 s timeout (generous: the closed feed returns at once).
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(50));
}

// --- series_json ------------------------------------------------------------------------------

TEST(WebSeries, HasEveryColumnOnePerPointWithNullWhereThereIsNoValue) {
  std::vector<Point> points(4);
  for (std::size_t i = 0; i < points.size(); ++i) {
    control::ControlRecord& r = points[i].rec;
    r.time_s = 0.04 * static_cast<double>(i);
    r.wind_mps = 8.0 + static_cast<double>(i);
    r.speed_radps = 100.0 + static_cast<double>(i);
    r.accel_radps2 = -1.5 * static_cast<double>(i);
    r.drive_torque_nm = 10.0 + static_cast<double>(i);
    r.generator_torque_nm = 20.0 + static_cast<double>(i);
    r.command_nm = 30.0 + static_cast<double>(i);
    r.applied_torque_nm = 40.0 + static_cast<double>(i);
  }
  points[0].ref_speed = 99.5;
  points[0].ref_accel = 0.25;
  points[0].ref_aligned_speed = 99.25;
  points[0].ref_aligned_accel = 0.125;
  points[0].predicted_speed = 101.5;
  points[2].ref_speed = 1.0 / 3.0;  // the others of point 2 missing
  points[1].rec.speed_radps = std::numeric_limits<double>::quiet_NaN();  // no value either
  points[1].rec.fault = control::FaultCause::kStopRequested;
  points[2].rec.fault = control::FaultCause::kOverspeed;
  points[3].rec.fault = control::FaultCause::kNone;

  const json j = json::parse(series_json(points));
  const std::set<std::string> keys = {"t",
                                      "wind",
                                      "speed",
                                      "ref_speed",
                                      "ref_aligned_speed",
                                      "accel",
                                      "ref_accel",
                                      "ref_aligned_accel",
                                      "drive_torque",
                                      "generator_torque",
                                      "net_torque",
                                      "applied_torque",
                                      "predicted_speed",
                                      "fault"};
  std::set<std::string> found;
  for (const auto& [k, v] : j.items()) {
    found.insert(k);
    ASSERT_TRUE(v.is_array()) << k;
    EXPECT_EQ(v.size(), points.size()) << k;
  }
  EXPECT_EQ(found, keys);

  for (std::size_t i = 0; i < points.size(); ++i) {
    const double d = static_cast<double>(i);
    EXPECT_NEAR(j["t"][i].get<double>(), 0.04 * d, 1e-9);
    EXPECT_NEAR(j["wind"][i].get<double>(), 8.0 + d, 1e-9);
    EXPECT_NEAR(j["accel"][i].get<double>(), -1.5 * d, 1e-9);
    EXPECT_NEAR(j["drive_torque"][i].get<double>(), 10.0 + d, 1e-9);
    EXPECT_NEAR(j["generator_torque"][i].get<double>(), 20.0 + d, 1e-9);
    EXPECT_NEAR(j["net_torque"][i].get<double>(), 30.0 + d, 1e-9);
    EXPECT_NEAR(j["applied_torque"][i].get<double>(), 40.0 + d, 1e-9);
  }
  EXPECT_TRUE(j["speed"][1].is_null());
  EXPECT_NEAR(j["speed"][3].get<double>(), 103.0, 1e-9);
  EXPECT_NEAR(j["ref_speed"][0].get<double>(), 99.5, 1e-9);
  EXPECT_NEAR(j["ref_accel"][0].get<double>(), 0.25, 1e-9);
  EXPECT_NEAR(j["ref_aligned_speed"][0].get<double>(), 99.25, 1e-9);
  EXPECT_NEAR(j["ref_aligned_accel"][0].get<double>(), 0.125, 1e-9);
  EXPECT_NEAR(j["predicted_speed"][0].get<double>(), 101.5, 1e-9);
  EXPECT_NEAR(j["ref_speed"][2].get<double>(), 1.0 / 3.0, 1e-6);  // printed to 7 digits
  for (const char* k : {"ref_accel", "ref_aligned_speed", "ref_aligned_accel", "predicted_speed"}) {
    for (std::size_t i = 1; i < points.size(); ++i) EXPECT_TRUE(j[k][i].is_null()) << k << i;
  }
  EXPECT_TRUE(j["ref_speed"][1].is_null());
  EXPECT_TRUE(j["ref_speed"][3].is_null());
  EXPECT_TRUE(j["fault"][0].is_null());
  EXPECT_TRUE(j["fault"][1].is_null());  // a stop is no fault
  EXPECT_EQ(j["fault"][2], std::string(control::to_string(control::FaultCause::kOverspeed)));
  EXPECT_TRUE(j["fault"][3].is_null());

  // Every latched cause by its name (the stop request excepted).
  std::vector<Point> one(1);
  for (control::FaultCause c : control::kAllFaultCauses) {
    one[0].rec.fault = c;
    const json f = json::parse(series_json(one))["fault"][0];
    if (c == control::FaultCause::kStopRequested) {
      EXPECT_TRUE(f.is_null());
    } else {
      EXPECT_EQ(f, std::string(control::to_string(c)));
    }
  }
  // No points: every column empty.
  const json empty = json::parse(series_json({}));
  for (const std::string& k : keys) EXPECT_EQ(empty.at(k).size(), 0u) << k;
}

// --- LiveFeed against the offline bench ---------------------------------------------------------

struct OfflineRun {
  config::Scenario s = config::load_scenario(kTable1, {"duration_s=20"});
  model::Turbine turbine{s.turbine};
  model::Wind wind = model::Wind::build(s.wind, s.duration_s);
  sim::RunResult run = sim::run_offline(s);
};

const OfflineRun& offline_run() {
  static const OfflineRun r;
  return r;
}

// The live references are the offline ones: the same References on the same records.
TEST(WebLiveFeed, PointsCarryTheOfflineReferences) {
  const OfflineRun& o = offline_run();
  const sim::Telemetry& tel = o.run.telemetry;
  ASSERT_GT(tel.records.size(), 400u);
  LiveFeed feed(o.s, &o.turbine, &o.wind, nullptr, o.s.duration_s + 1.0);
  for (const control::ControlRecord& r : tel.records) feed.push({r, 0.0, 0.0, true});
  const json j = json::parse(feed.points_json(0, nullptr));
  ASSERT_EQ(j.at("t").size(), tel.records.size());
  // series_json prints 7 significant digits.
  auto near = [](double got, double want) {
    return std::abs(got - want) <= 1e-6 * std::abs(want) + 1e-9;
  };
  std::size_t bad_speed = 0, bad_aligned_speed = 0, bad_accel = 0, bad_aligned_accel = 0;
  for (std::size_t k = 0; k < tel.records.size(); ++k) {
    bad_speed += near(j["ref_speed"][k].get<double>(), tel.ref_speed[k]) ? 0 : 1;
    bad_aligned_speed +=
        near(j["ref_aligned_speed"][k].get<double>(), tel.ref_aligned_speed[k]) ? 0 : 1;
    bad_accel += near(j["ref_accel"][k].get<double>(), tel.ref_accel[k]) ? 0 : 1;
    bad_aligned_accel +=
        near(j["ref_aligned_accel"][k].get<double>(), tel.ref_aligned_accel[k]) ? 0 : 1;
  }
  EXPECT_EQ(bad_speed, 0u);
  EXPECT_EQ(bad_aligned_speed, 0u);
  EXPECT_EQ(bad_accel, 0u) << "ref_accel differs from the offline reference in " << bad_accel
                           << " of " << tel.records.size() << " cycles, e.g. cycle 100: live "
                           << j["ref_accel"][100] << ", offline " << tel.ref_accel[100];
  EXPECT_EQ(bad_aligned_accel, 0u)
      << "ref_aligned_accel differs in " << bad_aligned_accel << " cycles, e.g. cycle 100: live "
      << j["ref_aligned_accel"][100] << ", offline " << tel.ref_aligned_accel[100];
}

TEST(WebLiveFeed, RunningDeviationsAreTheOfflineMetrics) {
  const OfflineRun& o = offline_run();
  const sim::Telemetry& tel = o.run.telemetry;
  const sim::Metrics& m = o.run.metrics;
  ASSERT_TRUE(m.deviations);
  ASSERT_GT(m.evaluated_cycles, 300);
  LiveFeed feed(o.s, &o.turbine, &o.wind, nullptr);
  for (const control::ControlRecord& r : tel.records) feed.push({r, 0.0, 0.0, true});
  const RunningDeviations d = feed.deviations();
  const sim::Deviations& want = *m.deviations;
  EXPECT_EQ(d.evaluated_cycles, static_cast<std::uint64_t>(m.evaluated_cycles));
  auto expect_rel = [](double got, double w, const char* what) {
    EXPECT_NEAR(got, w, 1e-9 * std::abs(w)) << what;
  };
  expect_rel(d.speed_dev_rms_radps, want.speed_dev_rms_radps, "speed_dev_rms_radps");
  expect_rel(d.speed_dev_peak_radps, want.speed_dev_peak_radps, "speed_dev_peak_radps");
  expect_rel(d.speed_dev_rms_radps_raw, want.speed_dev_rms_radps_raw, "speed_dev_rms_radps_raw");
  expect_rel(d.speed_dev_peak_radps_raw, want.speed_dev_peak_radps_raw, "speed_dev_peak_radps_raw");
  expect_rel(d.acc_dev_rms, want.acc_dev_rms, "acc_dev_rms");
  expect_rel(d.acc_dev_peak, want.acc_dev_peak, "acc_dev_peak");
  expect_rel(d.acc_dev_rms_raw, want.acc_dev_rms_raw, "acc_dev_rms_raw");
  expect_rel(d.acc_dev_peak_raw, want.acc_dev_peak_raw, "acc_dev_peak_raw");
  expect_rel(d.ref_acc_rms, want.ref_acc_rms, "ref_acc_rms");

  // The status JSON carries the same numbers.
  const json st = feed.status();
  EXPECT_EQ(st["deviations"]["evaluated_cycles"], m.evaluated_cycles);
  EXPECT_DOUBLE_EQ(st["deviations"]["speed_dev_rms_radps"].get<double>(), d.speed_dev_rms_radps);
  if (d.ref_acc_rms > 0) {
    EXPECT_DOUBLE_EQ(st["deviations"]["acc_dev_rms_rel"].get<double>(),
                     d.acc_dev_rms / d.ref_acc_rms);
  } else {
    EXPECT_TRUE(st["deviations"]["acc_dev_rms_rel"].is_null());
  }
}

TEST(WebLiveFeed, NoDeviationsBeforeTheMetricsWindow) {
  const config::Scenario s = sine_scenario();
  const double period = s.controller.design.period_s;
  const std::size_t settle = sim::metrics_settle_samples(s);
  ASSERT_GT(settle, 10u);
  LiveFeed feed(s, nullptr, nullptr, nullptr);
  for (std::uint64_t k = 0; k < settle; ++k) feed.push(sample_at(k, period));
  EXPECT_EQ(feed.deviations().evaluated_cycles, 0u);
  EXPECT_EQ(feed.deviations().speed_dev_rms_radps, 0.0);
  EXPECT_TRUE(feed.status()["deviations"]["acc_dev_rms_rel"].is_null());
  for (std::uint64_t k = settle; k < settle + 7; ++k) feed.push(sample_at(k, period));
  EXPECT_EQ(feed.deviations().evaluated_cycles, 7u);
}

// --- LiveFeed's status -------------------------------------------------------------------------

// The turbine's DISCON call, timed by the harness: its percentiles beside the latencies, over the
// cycles that timed one (< 0: none).
TEST(WebLiveFeed, StatusGivesTheTurbineControllersCallTime) {
  const config::Scenario s = sine_scenario();
  LiveFeed feed(s, nullptr, nullptr, nullptr, 2.0);
  for (std::uint64_t k = 1; k <= 100; ++k) {
    LiveSample x = sample_at(k, s.controller.design.period_s);
    x.controller_call_us = k <= 80 ? 2.0 * static_cast<double>(k) : -1.0;  // 2 .. 160 µs
    feed.push(x);
  }
  const json c = feed.status()["latency"]["controller_call_us"];
  ASSERT_TRUE(c.is_object()) << c;
  EXPECT_EQ(c["count"], 80);
  EXPECT_NEAR(c["p50"].get<double>(), 80.0, 1.0 + 1e-6);
  EXPECT_NEAR(c["max"].get<double>(), 160.0, 1e-6);
}

TEST(WebLiveFeed, StatusCountsTheCyclesTheHeldFeedbackAndTheLatencies) {
  const config::Scenario s = sine_scenario();
  const double period = s.controller.design.period_s;
  LiveFeed feed(s, nullptr, nullptr, nullptr, 2.0);
  std::uint64_t held = 0;
  for (std::uint64_t k = 1; k <= 100; ++k) {
    LiveSample x = sample_at(k, period);
    x.wakeup_latency_us = static_cast<double>(k);                   // 1 .. 100 µs
    x.sync_to_command_us = 1000.0 + 10.0 * static_cast<double>(k);  // 1010 .. 2000 µs
    x.feedback_ok = k % 7 != 0;
    held += x.feedback_ok ? 0 : 1;
    if (k == 30) x.rec.fault = control::FaultCause::kStopRequested;  // no fault
    if (k == 40) x.rec.fault = control::FaultCause::kSensorFrozen;
    if (k == 41) x.rec.fault = control::FaultCause::kOverspeed;  // the first one stays
    feed.push(x);
  }
  ASSERT_EQ(held, 14u);
  const json j = feed.status();
  EXPECT_EQ(j["mode"], "live");
  EXPECT_EQ(j["cycles"], 100);
  EXPECT_EQ(j["records"], 100);
  EXPECT_EQ(j["feedback_missing"], held);
  EXPECT_NEAR(j["time_s"].get<double>(), 100 * period, 1e-12);
  EXPECT_EQ(j["state"], "running");
  EXPECT_EQ(j["history_s"], 2.0);
  EXPECT_TRUE(j["master_phase"].is_null());
  EXPECT_EQ(j["nodes"].size(), 0u);
  ASSERT_TRUE(j["fault"].is_object()) << j["fault"];
  EXPECT_EQ(j["fault"]["cause"],
            std::string(control::to_string(control::FaultCause::kSensorFrozen)));
  EXPECT_NEAR(j["fault"]["at_s"].get<double>(), 40 * period, 1e-12);
  EXPECT_EQ(j["scenario"]["period_s"], period);
  EXPECT_EQ(j["scenario"]["duration_s"], 20.0);
  EXPECT_NEAR(j["scenario"]["settle_s"].get<double>(),
              static_cast<double>(sim::metrics_settle_samples(s)) * period, 1e-12);

  const json& lat = j["latency"];
  // Histograms of 1 µs bins: the percentiles are upper bin edges, within 1 µs of the rank's value.
  EXPECT_EQ(lat["wakeup_us"]["count"], 100);
  EXPECT_NEAR(lat["wakeup_us"]["p99"].get<double>(), 99.0, 1.0 + 1e-6);
  EXPECT_NEAR(lat["wakeup_us"]["p50"].get<double>(), 50.0, 1.0 + 1e-6);
  EXPECT_NEAR(lat["wakeup_us"]["max"].get<double>(), 100.0, 1e-6);
  EXPECT_EQ(lat["sync_to_command_us"]["count"], 100);
  EXPECT_NEAR(lat["sync_to_command_us"]["p99"].get<double>(), 1990.0, 1.0 + 1e-6);
  EXPECT_NEAR(lat["sync_to_command_us"]["max"].get<double>(), 2000.0, 1e-6);
  EXPECT_TRUE(lat["controller_call_us"].is_null());  // no turbine controller timed

  // The page's bins, edges kLatencyEdgesUs: 1..9 | 10..19 | 20..49 | 50..99 | 100 for the wake-up,
  // 1010..1990 below 2000 and 2000 below 5000 for the sync to command.
  const json& bins = lat["bins"];
  ASSERT_EQ(bins.size(), kLatencyEdgesUs.size());
  std::uint64_t wake_sum = 0, s2c_sum = 0;
  for (std::size_t i = 0; i < bins.size(); ++i) {
    wake_sum += bins[i]["wakeup"].get<std::uint64_t>();
    s2c_sum += bins[i]["sync_to_command"].get<std::uint64_t>();
    if (i + 1 < bins.size()) {
      EXPECT_EQ(bins[i]["to_us"].get<double>(), kLatencyEdgesUs[i]);
    } else {
      EXPECT_TRUE(bins[i]["to_us"].is_null());
    }
  }
  EXPECT_EQ(wake_sum, 100u);
  EXPECT_EQ(s2c_sum, 100u);
  const std::uint64_t want_wake[] = {9, 10, 30, 50, 1, 0, 0, 0, 0, 0, 0, 0, 0};
  const std::uint64_t want_s2c[] = {0, 0, 0, 0, 0, 0, 0, 99, 1, 0, 0, 0, 0};
  for (std::size_t i = 0; i < bins.size(); ++i) {
    EXPECT_EQ(bins[i]["wakeup"].get<std::uint64_t>(), want_wake[i]) << "bin " << i;
    EXPECT_EQ(bins[i]["sync_to_command"].get<std::uint64_t>(), want_s2c[i]) << "bin " << i;
  }

  feed.close();
  EXPECT_EQ(feed.status()["state"], "stopped");
  EXPECT_EQ(feed.status()["closed"], true);
}

TEST(WebLiveFeed, APercentileBeyondTheHistogramsRangeIsTheMaxAndSaysSo) {
  const config::Scenario s = sine_scenario();
  const double period = s.controller.design.period_s;
  LiveFeed feed(s, nullptr, nullptr, nullptr, 2.0);
  // 97 cycles at 100 µs, 3 overruns of 50, 60 and 70 ms: rank ceil(0.99 * 100) = 99 is the
  // 60 ms one, above the 1 µs bins' 40 ms, where only the max (70 ms) bounds it.
  for (std::uint64_t k = 1; k <= 100; ++k) {
    LiveSample x = sample_at(k, period);
    x.wakeup_latency_us = k <= 97 ? 100.0 : 50000.0 + 10000.0 * static_cast<double>(k - 98);
    x.sync_to_command_us = 2000.0;
    feed.push(x);
  }
  const json lat = feed.status()["latency"];
  for (const char* h : {"wakeup_us", "sync_to_command_us"}) {
    EXPECT_EQ(lat[h]["range_us"].get<double>(), 40000.0) << h;
  }
  EXPECT_EQ(lat["wakeup_us"]["p99"].get<double>(), lat["wakeup_us"]["max"].get<double>());
  EXPECT_NEAR(lat["wakeup_us"]["max"].get<double>(), 70000.0, 1e-6);
  EXPECT_GT(lat["wakeup_us"]["p99"].get<double>(), lat["wakeup_us"]["range_us"].get<double>());
  EXPECT_NEAR(lat["wakeup_us"]["p50"].get<double>(), 100.0, 1.0 + 1e-6);  // within the range
  EXPECT_LE(lat["sync_to_command_us"]["p99"].get<double>(), 2000.0 + 1e-6);
}

// --- LiveStatus ---------------------------------------------------------------------------------

struct Controller {
  config::Scenario s = config::load_scenario(kTable1, {"duration_s=20"});
  model::Turbine turbine{s.turbine};
  model::Wind wind = model::Wind::build(s.wind, s.duration_s);
  control::ControllerCore core{s.controller, &turbine, &wind};
  canopen::Master master{bench::master_config(s.can)};
  Controller() { core.reset(0.0, sim::initial_operating_point(s).speed_radps); }
};

TEST(WebLiveStatus, PublishAllocatesNothingAndShowsTheMasterAndTheCycles) {
  Controller c;
  ASSERT_GE(c.master.node_count(), 1u);
  LiveStatus st;
  st.publish_master(c.master);  // warm
  st.publish_cycle(0, 0, c.core);
  {
    test::AllocationGuard guard;
    for (std::uint64_t k = 1; k <= 1000; ++k) {
      st.publish_master(c.master);
      st.publish_cycle(k, k / 100, c.core);
    }
    EXPECT_EQ(guard.count(), 0u);
  }
  EXPECT_EQ(st.cycles.load(), 1000u);
  EXPECT_EQ(st.overruns.load(), 10u);
  EXPECT_EQ(st.master_phase.load(), canopen::MasterPhase::kIdle);
  ASSERT_EQ(st.node_count.load(), c.master.node_count());
  for (std::size_t i = 0; i < c.master.node_count(); ++i) {
    EXPECT_EQ(st.node_id[i].load(), c.master.plan(i).node_id);
    EXPECT_EQ(st.drive_state[i].load(), LiveStatus::kNoState);  // no statusword yet
  }
  EXPECT_EQ(st.fault.load(), control::FaultCause::kNone);
  EXPECT_EQ(st.state.load(), RunState::kStarting);  // publish_cycle never sets running

  c.master.start(0);
  {
    test::AllocationGuard guard;
    st.publish_master(c.master);
    EXPECT_EQ(guard.count(), 0u);
  }
  EXPECT_EQ(st.master_phase.load(), c.master.phase());
  EXPECT_NE(st.master_phase.load(), canopen::MasterPhase::kIdle);

  // The feed's status reads it.
  const config::Scenario s = sine_scenario();
  LiveFeed feed(s, nullptr, nullptr, &st);
  const json j = feed.status();
  EXPECT_EQ(j["cycles"], 1000);
  EXPECT_EQ(j["overruns"], 10);
  EXPECT_EQ(j["state"], "starting");
  EXPECT_EQ(j["master_phase"], std::string(canopen::to_string(c.master.phase())));
  ASSERT_EQ(j["nodes"].size(), c.master.node_count());
  EXPECT_EQ(j["nodes"][0]["node"], c.master.plan(0).node_id);
  EXPECT_EQ(j["nodes"][0]["drive_state"], "none");
  EXPECT_TRUE(j["fault"].is_null());
}

TEST(WebLiveStatus, ALatchedFaultShowsWithItsTimeAndTheRunRamps) {
  Controller c;
  LiveStatus st;
  st.state.store(RunState::kRunning);
  st.publish_cycle(10, 0, c.core);
  EXPECT_EQ(st.state.load(), RunState::kRunning);
  c.core.raise_fault(control::FaultCause::kOverspeed, 12.5);
  {
    test::AllocationGuard guard;
    st.publish_cycle(11, 0, c.core);
    EXPECT_EQ(guard.count(), 0u);
  }
  EXPECT_EQ(st.fault.load(), control::FaultCause::kOverspeed);
  EXPECT_EQ(st.fault_at_s.load(), 12.5);
  EXPECT_EQ(st.state.load(), RunState::kRamping);

  // The feed's status takes the cyclic thread's fault.
  const config::Scenario s = sine_scenario();
  LiveFeed feed(s, nullptr, nullptr, &st);
  const json j = feed.status();
  EXPECT_EQ(j["state"], "ramping");
  ASSERT_TRUE(j["fault"].is_object());
  EXPECT_EQ(j["fault"]["cause"], std::string(control::to_string(control::FaultCause::kOverspeed)));
  EXPECT_EQ(j["fault"]["at_s"], 12.5);

  // The first fault stays (cleared and latched again with another cause).
  ASSERT_TRUE(c.core.reset_fault(15.0));
  c.core.raise_fault(control::FaultCause::kUnderspeed, 20.0);
  st.publish_cycle(12, 0, c.core);
  EXPECT_EQ(st.fault.load(), control::FaultCause::kOverspeed);
  EXPECT_EQ(st.fault_at_s.load(), 12.5);
}

TEST(WebLiveStatus, AStopRequestRampsButIsNoFault) {
  Controller c;
  LiveStatus st;
  st.state.store(RunState::kRunning);
  c.core.raise_fault(control::FaultCause::kStopRequested, 3.0);
  ASSERT_TRUE(c.core.faulted());
  st.publish_cycle(5, 0, c.core);
  EXPECT_EQ(st.fault.load(), control::FaultCause::kNone);
  EXPECT_EQ(st.fault_at_s.load(), -1.0);
  EXPECT_EQ(st.state.load(), RunState::kRamping);
  const config::Scenario s = sine_scenario();
  LiveFeed feed(s, nullptr, nullptr, &st);
  EXPECT_TRUE(feed.status()["fault"].is_null());
  EXPECT_EQ(feed.status()["state"], "ramping");
}

// --- The telemetry CSV
// ----------------------------------------------------------------------------

// |got - want| within the rounding of printf's %.Ng (half a unit in the Nth digit, relative).
void expect_printed(double got, double want, int digits, const char* what, std::size_t k) {
  EXPECT_NEAR(got, want, std::pow(10.0, 1 - digits) * std::abs(want)) << what << " at " << k;
}

void expect_record_printed(const control::ControlRecord& got, const control::ControlRecord& want,
                           std::size_t k) {
  EXPECT_NEAR(got.time_s, want.time_s, 5e-7 + 1e-12) << k;  // %.6f
  expect_printed(got.wind_mps, want.wind_mps, 9, "wind", k);
  expect_printed(got.speed_radps, want.speed_radps, 12, "speed", k);
  expect_printed(got.accel_radps2, want.accel_radps2, 9, "accel", k);
  expect_printed(got.aero_torque_nm, want.aero_torque_nm, 9, "aero", k);
  expect_printed(got.generator_torque_nm, want.generator_torque_nm, 9, "generator", k);
  expect_printed(got.delta_torque_nm, want.delta_torque_nm, 9, "delta", k);
  expect_printed(got.command_nm, want.command_nm, 9, "command", k);
  expect_printed(got.drive_torque_nm, want.drive_torque_nm, 9, "drive", k);
  expect_printed(got.applied_torque_nm, want.applied_torque_nm, 9, "applied", k);
  EXPECT_EQ(got.flags, want.flags) << k;
  EXPECT_EQ(got.fault, want.fault) << k;
}

TEST(TelemetryCsv, RoundTripsTheOfflineTelemetry) {
  const sim::Telemetry& tel = offline_run().run.telemetry;
  const std::string csv = sim::telemetry_csv(tel);
  std::istringstream in(csv);
  const sim::Telemetry back = sim::parse_telemetry_csv(in, "run.csv");
  ASSERT_EQ(back.records.size(), tel.records.size());
  ASSERT_EQ(back.ref_speed.size(), tel.records.size());
  ASSERT_EQ(back.ref_accel.size(), tel.records.size());
  ASSERT_EQ(back.ref_aligned_speed.size(), tel.records.size());
  ASSERT_EQ(back.ref_aligned_accel.size(), tel.records.size());
  for (std::size_t k = 0; k < tel.records.size(); ++k) {
    expect_record_printed(back.records[k], tel.records[k], k);
    expect_printed(back.ref_speed[k], tel.ref_speed[k], 12, "ref_speed", k);
    expect_printed(back.ref_accel[k], tel.ref_accel[k], 9, "ref_accel", k);
    expect_printed(back.ref_aligned_speed[k], tel.ref_aligned_speed[k], 12, "ref_aligned_speed", k);
    expect_printed(back.ref_aligned_accel[k], tel.ref_aligned_accel[k], 9, "ref_aligned_accel", k);
    if (::testing::Test::HasFailure()) break;
  }
  // What was read prints as what was written: nothing lost beyond the printed digits.
  EXPECT_EQ(sim::telemetry_csv(back), csv);
}

TEST(TelemetryCsv, ReadsTheControllersCsvWithoutReferences) {
  std::string csv = std::string(control::control_record_csv_header()) +
                    ",wakeup_latency_us,sync_to_command_us,compute_us,feedback_ok\n";
  std::vector<control::ControlRecord> recs(5);
  for (std::size_t k = 0; k < recs.size(); ++k) {
    control::ControlRecord& r = recs[k];
    const double d = static_cast<double>(k);
    r.time_s = 0.04 * d;
    r.wind_mps = 8.0 + d / 7.0;
    r.speed_radps = 120.0 + d / 3.0;
    r.accel_radps2 = -d / 9.0;
    r.aero_torque_nm = 50.0 + d;
    r.generator_torque_nm = 40.0 + d / 11.0;
    r.delta_torque_nm = 10.0 - d;
    r.command_nm = 1.0 + d / 13.0;
    r.drive_torque_nm = 41.0 + d;
    r.applied_torque_nm = 0.5 * d;
    r.flags = static_cast<std::uint8_t>(k == 2 ? control::kRecordFeedbackHeld : 0);
    r.fault = k == 4 ? control::FaultCause::kDriveFault : control::FaultCause::kNone;
    char buf[512];
    const int n = control::format_control_record(r, buf, sizeof buf);
    ASSERT_GT(n, 0);
    csv.append(buf, static_cast<std::size_t>(n));
    csv += ",1.0,2.0,3.0,1\n";
  }
  std::istringstream in(csv);
  const sim::Telemetry t = sim::parse_telemetry_csv(in, "controller.csv");
  ASSERT_EQ(t.records.size(), recs.size());
  for (std::size_t k = 0; k < recs.size(); ++k) expect_record_printed(t.records[k], recs[k], k);
  EXPECT_TRUE(t.ref_speed.empty());
  EXPECT_TRUE(t.ref_accel.empty());
  EXPECT_TRUE(t.ref_aligned_speed.empty());
  EXPECT_TRUE(t.ref_aligned_accel.empty());

  // CRLF line ends and blank lines read the same.
  std::string crlf;
  for (char ch : csv) crlf += ch == '\n' ? std::string("\r\n") : std::string(1, ch);
  crlf.insert(crlf.find("\r\n") + 2, "\r\n");  // a blank line after the header
  std::istringstream in2(crlf);
  const sim::Telemetry t2 = sim::parse_telemetry_csv(in2, "controller.csv");
  ASSERT_EQ(t2.records.size(), recs.size());
  for (std::size_t k = 0; k < recs.size(); ++k) expect_record_printed(t2.records[k], recs[k], k);
}

std::string parse_error(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  try {
    sim::parse_telemetry_csv(in, name);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(TelemetryCsv, ErrorsNameTheFileAndTheLine) {
  const std::string header = sim::telemetry_csv_header();  // with its newline
  const std::string good = "0.040000,8,100,0,0,0,0,0,0,0,0,none,0,100,0,100,0\n";
  {
    std::istringstream in(header + good);
    ASSERT_EQ(sim::parse_telemetry_csv(in, "ok.csv").records.size(), 1u);
  }
  const std::string empty = parse_error("", "empty.csv");
  EXPECT_NE(empty.find("empty.csv"), std::string::npos) << empty;
  EXPECT_NE(empty.find("empty"), std::string::npos) << empty;

  const std::string wrong = parse_error("a,b,c\n1,2,3\n", "wrong.csv");
  EXPECT_NE(wrong.find("wrong.csv:1:"), std::string::npos) << wrong;

  // A record that is not one, on line 3 (after the header and a good line).
  const std::string bad =
      parse_error(header + good + "0.08,8,abc,0,0,0,0,0,0,0,0,none,0,1,2,3,4\n", "bad.csv");
  EXPECT_NE(bad.find("bad.csv:3:"), std::string::npos) << bad;
  EXPECT_NE(bad.find("speed_radps"), std::string::npos) << bad;

  // Line numbers count blank lines too (line 4 here).
  const std::string blank =
      parse_error(header + good + "\n0.08,8,1,0,0,0,0,0,0,0,0,melted,0,1,2,3,4\n", "blank.csv");
  EXPECT_NE(blank.find("blank.csv:4:"), std::string::npos) << blank;

  // The offline header promises the 4 references: a line without them, or with a bad one.
  const std::string short_refs =
      parse_error(header + good + "0.08,8,1,0,0,0,0,0,0,0,0,none,0,1,2\n", "refs.csv");
  EXPECT_NE(short_refs.find("refs.csv:3:"), std::string::npos) << short_refs;
  const std::string bad_ref =
      parse_error(header + "0.04,8,1,0,0,0,0,0,0,0,0,none,0,1,x,3,4\n", "refs.csv");
  EXPECT_NE(bad_ref.find("refs.csv:2:"), std::string::npos) << bad_ref;
  const std::string no_refs = parse_error(header + "0.04,8,1,0,0,0,0,0,0,0,0,none\n", "refs.csv");
  EXPECT_NE(no_refs.find("refs.csv:2:"), std::string::npos) << no_refs;
}

// --- A recorded run
// ---------------------------------------------------------------------------------

sim::Telemetry small_telemetry(bool with_refs) {
  sim::Telemetry t;
  for (std::size_t k = 0; k < 6; ++k) {
    control::ControlRecord r;
    r.time_s = 0.04 * static_cast<double>(k);
    r.speed_radps = 100.0 + static_cast<double>(k);
    t.records.push_back(r);
    if (with_refs) {
      t.ref_speed.push_back(200.0 + static_cast<double>(k));
      t.ref_accel.push_back(300.0 + static_cast<double>(k));
      t.ref_aligned_speed.push_back(400.0 + static_cast<double>(k));
      t.ref_aligned_accel.push_back(500.0 + static_cast<double>(k));
    }
  }
  t.records[1].flags = control::kRecordFeedbackHeld;
  t.records[2].flags = control::kRecordLimited;  // not held
  t.records[3].flags = control::kRecordFeedbackHeld | control::kRecordFaulted;
  t.records[4].flags = control::kRecordFeedbackHeld | control::kRecordFaulted;
  t.records[2].fault = control::FaultCause::kStopRequested;  // a stop: no fault
  t.records[3].fault = control::FaultCause::kFeedbackMissing;
  t.records[4].fault = control::FaultCause::kOverspeed;
  return t;
}

TEST(WebRecorded, PointsOfCarryTheReferencesAndThePrediction) {
  const sim::Telemetry t = small_telemetry(true);
  sim::Telemetry predicted = small_telemetry(false);
  predicted.records.resize(4);
  for (std::size_t k = 0; k < predicted.records.size(); ++k) {
    predicted.records[k].speed_radps = 600.0 + static_cast<double>(k);
  }
  const std::vector<Point> p = points_of(t, &predicted);
  ASSERT_EQ(p.size(), t.records.size());
  for (std::size_t k = 0; k < p.size(); ++k) {
    const double d = static_cast<double>(k);
    EXPECT_EQ(p[k].rec.time_s, t.records[k].time_s);
    EXPECT_EQ(p[k].rec.speed_radps, 100.0 + d);
    EXPECT_EQ(p[k].ref_speed, 200.0 + d);
    EXPECT_EQ(p[k].ref_accel, 300.0 + d);
    EXPECT_EQ(p[k].ref_aligned_speed, 400.0 + d);
    EXPECT_EQ(p[k].ref_aligned_accel, 500.0 + d);
    if (k < 4) {
      EXPECT_EQ(p[k].predicted_speed, 600.0 + d);
    } else {
      EXPECT_FALSE(p[k].predicted_speed) << k;  // beyond the prediction
    }
  }
  for (const Point& q : points_of(small_telemetry(false))) {
    EXPECT_FALSE(q.ref_speed || q.ref_accel || q.ref_aligned_speed || q.ref_aligned_accel ||
                 q.predicted_speed);
  }
  // References of another length are none (not read out of range).
  sim::Telemetry partial = small_telemetry(true);
  partial.ref_aligned_accel.pop_back();
  for (const Point& q : points_of(partial)) EXPECT_FALSE(q.ref_speed || q.ref_aligned_accel);
}

TEST(WebRecorded, StatusOfARecordedRun) {
  const sim::Telemetry t = small_telemetry(true);
  sim::Metrics m;
  m.outcome = sim::Outcome::kTripped;
  m.cycles = 6;
  m.evaluated_cycles = 3;
  sim::Deviations& d = m.deviations.emplace();
  d.acc_dev_rms = 0.125;
  d.acc_dev_peak = 0.5;
  d.acc_dev_rms_rel = 0.25;
  d.acc_dev_rms_raw = 1.25;
  d.ref_acc_rms = 0.5;
  d.speed_dev_rms_radps = 2.5;
  d.speed_dev_peak_radps_raw = 7.0;
  d.hf_speed_dev_rms_radps = 0.0625;
  const json mj = m;
  const json j = recorded_status(t, mj, "run 7");
  EXPECT_EQ(j["mode"], "run");
  EXPECT_EQ(j["state"], "recorded");
  EXPECT_EQ(j["title"], "run 7");
  EXPECT_EQ(j["cycles"], 6);
  EXPECT_NEAR(j["time_s"].get<double>(), 0.2, 1e-12);
  EXPECT_EQ(j["feedback_missing"], 3);  // records 1, 3 and 4
  ASSERT_TRUE(j["fault"].is_object()) << j["fault"];
  EXPECT_EQ(j["fault"]["cause"],
            std::string(control::to_string(control::FaultCause::kFeedbackMissing)));
  EXPECT_NEAR(j["fault"]["at_s"].get<double>(), 0.12, 1e-12);
  EXPECT_EQ(j["references"], true);
  EXPECT_EQ(j["outcome"], "tripped");
  ASSERT_TRUE(j["deviations"].is_object());
  EXPECT_EQ(j["deviations"]["evaluated_cycles"], 3);
  for (const sim::DeviationField& f : sim::deviation_fields()) {
    const std::optional<double> want = f.get(d);
    if (want) {
      EXPECT_EQ(j["deviations"][f.key], *want) << f.key;
    } else {
      EXPECT_TRUE(j["deviations"][f.key].is_null()) << f.key;
    }
  }
  EXPECT_TRUE(j["deviations"]["acc_dev_rms_rel_raw"].is_null());
  EXPECT_EQ(j["deviations"]["acc_dev_rms_rel"], 0.25);
  EXPECT_EQ(j["deviations"].size(), sim::deviation_fields().size() + 1);

  // Without metrics, without references, without records.
  const json none = recorded_status(small_telemetry(false), json(), "bare");
  EXPECT_TRUE(none["deviations"].is_null());
  EXPECT_TRUE(none["outcome"].is_null());
  EXPECT_EQ(none["references"], false);
  const json empty = recorded_status(sim::Telemetry{}, json(), "empty");
  EXPECT_EQ(empty["cycles"], 0);
  EXPECT_EQ(empty["time_s"], 0.0);
  EXPECT_TRUE(empty["fault"].is_null());
  EXPECT_EQ(empty["feedback_missing"], 0);
}

}  // namespace
}  // namespace wtsim::web
