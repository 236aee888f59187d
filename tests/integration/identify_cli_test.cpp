#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "../support/process.hpp"
#include "common.hpp"

namespace {

using ::testing::HasSubstr;
using wtsim::test::run_process;
using wtsim::test::slurp;
namespace fs = std::filesystem;

using wtsim::test::kTable1;
const std::vector<std::string> kMismatch = {
    "--set", "plant.delay.k0=3",        "--set", "plant.delay.lambda=0.7",
    "--set", "plant.inertia_kgm2=0.80", "--set", "emulator.faults.drop_feedback_fraction=0.01"};

class IdentifyCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("wtsim-identify-cli-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // The acceptance run: 60 s of the Table 1 bench, the plant off the design.
    std::vector<std::string> argv = {WTSIM_BIN, "simulate", kTable1, "--set", "duration_s=60"};
    argv.insert(argv.end(), kMismatch.begin(), kMismatch.end());
    argv.insert(argv.end(), {"--json", "--out", (dir_ / "run").string()});
    const auto r = run_process(argv);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    mismatched_ = nlohmann::json::parse(r.out);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string run_csv() { return (dir_ / "run" / "telemetry.csv").string(); }
  static std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  static inline fs::path dir_;
  static inline nlohmann::json mismatched_;
};

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream ss(line);
  for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
  return f;
}

std::string join(const std::vector<std::string>& f) {
  std::string s;
  for (std::size_t i = 0; i < f.size(); ++i) s += (i ? "," : "") + f[i];
  return s;
}

TEST_F(IdentifyCli, AcceptanceJsonKeysAndFigures) {
  const auto r = run_process({WTSIM_BIN, "identify", run_csv(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"k0", "lambda", "inertia_kgm2", "viscous_friction_nms", "lambda_ci",
                        "inertia_ci", "friction_ci", "k0_margin", "residual_rms", "cycles"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_EQ(j["k0"].get<int>(), 3);
  EXPECT_LE(std::abs(j["lambda"].get<double>() - 0.7), 0.02);
  EXPECT_LE(std::abs(j["inertia_kgm2"].get<double>() / 0.8 - 1.0), 0.01);
  for (const char* k : {"lambda_ci", "inertia_ci", "friction_ci"}) {
    ASSERT_TRUE(j[k].is_array() && j[k].size() == 2) << k;
    EXPECT_LT(j[k][0].get<double>(), j[k][1].get<double>()) << k;
  }
  EXPECT_LE(j["lambda_ci"][0].get<double>(), j["lambda"].get<double>());
  EXPECT_GE(j["lambda_ci"][1].get<double>(), j["lambda"].get<double>());
  EXPECT_GT(j["k0_margin"].get<double>(), 3.0);
  EXPECT_GT(j["cycles"].get<int>(), 1400);
  EXPECT_NEAR(j["period_s"].get<double>(), 0.04, 1e-12);
  EXPECT_TRUE(j["determined"].get<bool>());
  EXPECT_FALSE(j.contains("refused"));
  // The text form.
  const auto t = run_process({WTSIM_BIN, "identify", run_csv()});
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_THAT(t.out, HasSubstr("k0                    3 (next best k0 = 4"));
  EXPECT_THAT(t.out, HasSubstr("95 % Student-t intervals"));
}

TEST_F(IdentifyCli, OutFragmentMatchesTheDesignToThePlant) {
  const auto frag = dir_ / "bench.yaml";
  const auto r = run_process({WTSIM_BIN, "identify", run_csv(), "--out", frag.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const YAML::Node y = YAML::LoadFile(frag.string());
  ASSERT_TRUE(y["bench"].IsMap());
  EXPECT_EQ(y["bench"]["delay"]["k0"].as<int>(), 3);
  const double lambda = y["bench"]["delay"]["lambda"].as<double>();
  const double inertia = y["bench"]["inertia_kgm2"].as<double>();
  const double friction = y["bench"]["viscous_friction_nms"].as<double>();
  EXPECT_NEAR(lambda, 0.7, 0.02);
  EXPECT_NEAR(inertia, 0.8, 0.008);
  EXPECT_GE(friction, 0.0);  // a scenario takes no negative friction
  const std::string text = slurp(frag);
  EXPECT_THAT(text, HasSubstr("# As options: --set bench.delay.k0=3 --set bench.delay.lambda="));
  // The design set to the estimate: the suppressor as good as with the design set to the true
  // plant (a run of the same wind), and better than the mismatched design. The designs are
  // compared on the plant without the injected feedback loss: where its 1 % of drops land costs
  // more than the design does (acc_dev_rms_rel 0.15 to 0.25 over seeds 1 to 5 with the true
  // design), and it does not depend on the design.
  auto acc_dev = [](const std::vector<std::string>& design) {
    std::vector<std::string> argv = {WTSIM_BIN, "simulate", kTable1, "--set", "duration_s=60"};
    argv.insert(argv.end(), kMismatch.begin(), kMismatch.end() - 2);  // not the drops
    for (const std::string& s : design) argv.insert(argv.end(), {"--set", s});
    argv.push_back("--json");
    const auto m = run_process(argv);
    EXPECT_EQ(m.exit_code, 0) << m.err;
    return nlohmann::json::parse(m.out)["acc_dev_rms_rel"].get<double>();
  };
  const YAML::Node b = y["bench"];  // the values as the fragment writes them
  const double identified =
      acc_dev({"bench.delay.k0=" + b["delay"]["k0"].Scalar(),
               "bench.delay.lambda=" + b["delay"]["lambda"].Scalar(),
               "bench.inertia_kgm2=" + b["inertia_kgm2"].Scalar(),
               "bench.viscous_friction_nms=" + b["viscous_friction_nms"].Scalar()});
  const double truth =
      acc_dev({"bench.delay.k0=3", "bench.delay.lambda=0.7", "bench.inertia_kgm2=0.8"});
  const double mismatched = acc_dev({});
  EXPECT_NEAR(identified / truth, 1.0, 0.01) << identified << " against " << truth;
  EXPECT_LT(identified, 0.85 * mismatched) << identified << " against " << mismatched;
}

TEST_F(IdentifyCli, ReadsTheRealTimeLayoutByColumnName) {
  // wtsim-controller --telemetry: the control record's columns, then the latency columns (no
  // references); here also in another order.
  std::ifstream in(run_csv());
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header = split(line);
  header.resize(12);
  ASSERT_EQ(header.back(), "fault");
  for (const char* c : {"wakeup_latency_us", "sync_to_command_us", "compute_us", "feedback_ok"}) {
    header.push_back(c);
  }
  std::vector<std::size_t> order(header.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = order.size() - 1 - i;
  auto permute = [&](const std::vector<std::string>& f) {
    std::vector<std::string> p;
    for (std::size_t i : order) p.push_back(f[i]);
    return join(p);
  };
  std::string out = permute(header) + "\n";
  while (std::getline(in, line)) {
    std::vector<std::string> f = split(line);
    f.resize(12);
    f.insert(f.end(), {"12.5", "140.25", "80.125", "1"});
    out += permute(f) + "\n";
  }
  const std::string rt = write("rt-telemetry.csv", out);
  const auto a = run_process({WTSIM_BIN, "identify", run_csv(), "--json"});
  const auto b = run_process({WTSIM_BIN, "identify", rt, "--json"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  EXPECT_EQ(ja["k0"], jb["k0"]);
  EXPECT_EQ(ja["lambda"], jb["lambda"]);
  EXPECT_EQ(ja["inertia_kgm2"], jb["inertia_kgm2"]);
  EXPECT_EQ(ja["cycles"], jb["cycles"]);
}

TEST_F(IdentifyCli, TheWiresQuantumNarrowsTheIntervals) {
  const auto a = run_process({WTSIM_BIN, "identify", run_csv(), "--json"});
  const auto b =
      run_process({WTSIM_BIN, "identify", run_csv(), "--json", "--torque-quantum-nm", "0.1"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  EXPECT_LT(jb["residual_rms"].get<double>(), 0.1 * ja["residual_rms"].get<double>());
  EXPECT_NEAR(jb["lambda"].get<double>(), 0.7, 1e-3);
  EXPECT_NEAR(jb["inertia_kgm2"].get<double>(), 0.8, 1e-4);
}

TEST_F(IdentifyCli, BadInputNamesFileLineAndColumn) {
  const auto frag = dir_ / "not-written.yaml";
  std::ifstream in(run_csv());
  std::string header, first, second;
  std::getline(in, header);
  std::getline(in, first);
  std::getline(in, second);
  // A column missing.
  std::string h = header;
  h.replace(h.find("flags"), 5, "flagz");
  auto f = write("no-flags.csv", h + "\n" + first + "\n");
  auto r = run_process({WTSIM_BIN, "identify", f, "--out", frag.string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(f + ":1: no column 'flags' in the header"));
  // A field that is not a number: line 3, the speed's column.
  std::vector<std::string> fields = split(second);
  fields[2] = "fast";
  const std::string bad_line = join(fields);
  f = write("bad-number.csv", header + "\n" + first + "\n" + bad_line + "\n");
  r = run_process({WTSIM_BIN, "identify", f, "--out", frag.string()});
  EXPECT_EQ(r.exit_code, 2);
  const std::size_t col = bad_line.find("fast") + 1;
  EXPECT_THAT(r.err, HasSubstr(f + ":3:" + std::to_string(col) +
                               ": column 'speed_radps': 'fast' is not a number"));
  // Time going back.
  f = write("backwards.csv", header + "\n" + second + "\n" + first + "\n");
  r = run_process({WTSIM_BIN, "identify", f});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(f + ":3:1: column 'time_s'"));
  // Too few fields.
  f = write("short-line.csv", header + "\n" + first + "\n1.0,2.0\n");
  r = run_process({WTSIM_BIN, "identify", f});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(f + ":3: 2 fields, the header has 17"));
  // No such file.
  r = run_process({WTSIM_BIN, "identify", "/nonexistent/run.csv"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("/nonexistent/run.csv: cannot be read (no such file)"));
  EXPECT_FALSE(fs::exists(frag));
}

TEST_F(IdentifyCli, RefusesWhatCannotDetermineThePlant) {
  const auto frag = dir_ / "refused.yaml";
  // Too short: 6 s.
  const auto shortrun = dir_ / "short";
  auto s = run_process(
      {WTSIM_BIN, "simulate", kTable1, "--set", "duration_s=6", "--out", shortrun.string()});
  ASSERT_EQ(s.exit_code, 0) << s.err;
  auto r = run_process({WTSIM_BIN, "identify", (shortrun / "telemetry.csv").string(), "--json",
                        "--out", frag.string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("refused (too_short): 151 cycles; at least 210 needed"));
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["refused"], "too_short");
  EXPECT_FALSE(j["determined"].get<bool>());
  EXPECT_FALSE(fs::exists(frag));
  // No excitation: the command held constant.
  std::ifstream in(run_csv());
  std::string line, out;
  std::getline(in, line);
  out = line + "\n";
  const std::vector<std::string> header = split(line);
  const auto cmd = static_cast<std::size_t>(std::find(header.begin(), header.end(), "command_nm") -
                                            header.begin());
  while (std::getline(in, line)) {
    std::vector<std::string> f = split(line);
    f[cmd] = "1.25";
    out += join(f) + "\n";
  }
  const std::string flat = write("flat.csv", out);
  r = run_process({WTSIM_BIN, "identify", flat, "--out", frag.string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("refused (no_excitation): the command is constant (1.25 N m)"));
  EXPECT_FALSE(fs::exists(frag));
}

TEST_F(IdentifyCli, SaysWhenTheCommandIsBelowTheWiresResolution) {
  // A 0.5 N m torque_sine under M = 10: a command of 0.04 N m RMS against the wire's 0.1 N m.
  const auto sine = dir_ / "sine";
  std::vector<std::string> argv = {WTSIM_BIN,
                                   "simulate",
                                   kTable1,
                                   "--set",
                                   "duration_s=60",
                                   "--set",
                                   "input.type=torque_sine",
                                   "--set",
                                   "input.amplitude_nm=0.5"};
  argv.insert(argv.end(), kMismatch.begin(), kMismatch.end());
  argv.insert(argv.end(), {"--out", sine.string()});
  auto s = run_process(argv);
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const std::string csv = (sine / "telemetry.csv").string();
  auto r = run_process({WTSIM_BIN, "identify", csv, "--json"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("refused (not_determined)"));
  EXPECT_THAT(r.err, HasSubstr("the commands are not what the drives applied"));
  // Regressed on the commands as the wire carries them, it is determined.
  r = run_process({WTSIM_BIN, "identify", csv, "--json", "--torque-quantum-nm", "0.1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["k0"].get<int>(), 3);
  EXPECT_NEAR(j["inertia_kgm2"].get<double>(), 0.8, 0.004);
  EXPECT_NEAR(j["lambda"].get<double>(), 0.7, 0.01);
  EXPECT_EQ(j["applied_mismatch_rms_nm"].get<double>(), 0.0);
  // On the ideal bus (no rounding) the command is the sine alone: it cannot tell the delays
  // apart. With its lost feedback frames it can: each one is a step in the command.
  argv.insert(argv.end() - 2, {"--set", "bench.bus=ideal"});
  s = run_process(argv);
  ASSERT_EQ(s.exit_code, 0) << s.err;
  r = run_process({WTSIM_BIN, "identify", csv, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto ideal = nlohmann::json::parse(r.out);
  EXPECT_EQ(ideal["k0"].get<int>(), 3);
  EXPECT_NEAR(ideal["lambda"].get<double>(), 0.7, 1e-6);
  EXPECT_NEAR(ideal["inertia_kgm2"].get<double>(), 0.8, 1e-6);
  argv.insert(argv.end() - 2, {"--set", "emulator.faults.drop_feedback_fraction=0"});
  s = run_process(argv);
  ASSERT_EQ(s.exit_code, 0) << s.err;
  r = run_process({WTSIM_BIN, "identify", csv});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("refused (no_excitation): the command does not tell the delays"));
}

// A candump -L log of a CANopen session (canopen::Master and two canopen::DriveDevice from the
// shipped drive files) over a known two-tap plant: k0 = 3, lambda0 = 0.7, J_s = 0.8 kg m^2
// (tests/support/canopen_plant_log.cpp).
const std::string kDrives = std::string(WTSIM_SOURCE_DIR) + "/config/drives/";

class IdentifyCandump : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("wtsim-identify-candump-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const auto r = run_process({WTSIM_PLANT_LOG_BIN, log(), kDrives + "wtsim-emulated.yaml",
                                kDrives + "wtsim-emulated-generator.yaml"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ASSERT_THAT(r.out, HasSubstr("k0 3\nlambda 0.7\ninertia_kgm2 0.8\n"));
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string log() { return (dir_ / "bus.log").string(); }
  static std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  // The drive file with one text replaced.
  static std::string drive_file_with(const std::string& name, const std::string& from,
                                     const std::string& to) {
    std::string text = slurp(kDrives + "wtsim-emulated.yaml");
    const std::size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
    return write(name, text);
  }
  static inline fs::path dir_;
};

void expect_the_plant(const nlohmann::json& j) {
  EXPECT_EQ(j["k0"].get<int>(), 3);
  EXPECT_LE(std::abs(j["lambda"].get<double>() - 0.7), 0.02) << j["lambda"];
  EXPECT_LE(std::abs(j["inertia_kgm2"].get<double>() / 0.8 - 1.0), 0.01) << j["inertia_kgm2"];
  EXPECT_TRUE(j["determined"].get<bool>());
}

TEST_F(IdentifyCandump, DecodesTheBusWithTheDriveFiles) {
  auto r =
      run_process({WTSIM_BIN, "identify", log(), "--drive-file", kDrives + "wtsim-emulated.yaml",
                   "--generator-file", kDrives + "wtsim-emulated-generator.yaml", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  expect_the_plant(j);
  EXPECT_NEAR(j["period_s"].get<double>(), 0.04, 1e-9);
  EXPECT_GE(j["cycles"].get<int>(), 1400);
  // The start-up and the stop (controlword not 0x000F) are left out; the drives report what the
  // shaft gets, so the check against the applied torque passes.
  EXPECT_GT(j["excluded"]["faulted"].get<int>(), 0);
  ASSERT_TRUE(j["applied_mismatch_rms_nm"].is_number());
  EXPECT_LT(j["applied_mismatch_rms_nm"].get<double>(), 1e-9);
  // The scenario names the same files (can.drive_file, can.generator_file, commanded).
  r = run_process({WTSIM_BIN, "identify", log(), "--scenario",
                   std::string(WTSIM_SOURCE_DIR) + "/config/scenarios/table1.yaml", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto k = nlohmann::json::parse(r.out);
  expect_the_plant(k);
  EXPECT_EQ(k["lambda"], j["lambda"]);
  EXPECT_EQ(k["inertia_kgm2"], j["inertia_kgm2"]);
  // Without the generator the net command is the drive's alone: not this plant.
  r = run_process(
      {WTSIM_BIN, "identify", log(), "--drive-file", kDrives + "wtsim-emulated.yaml", "--json"});
  EXPECT_NE(r.exit_code, 0);
}

TEST_F(IdentifyCandump, RefusesLogsItCannotDecode) {
  const std::string drive = kDrives + "wtsim-emulated.yaml";
  const std::string gen = kDrives + "wtsim-emulated-generator.yaml";
  // A candump log without the drive files.
  auto r = run_process({WTSIM_BIN, "identify", log()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("a candump log; decoding it needs the drive file"));
  // No SYNC in the file.
  std::ifstream in(log());
  std::string line, no_sync, head;
  for (int n = 0; std::getline(in, line); ++n) {
    if (line.find(" 080#") == std::string::npos) no_sync += line + "\n";
    if (n < 400) head += line + "\n";
  }
  std::string f = write("no-sync.log", no_sync);
  r = run_process({WTSIM_BIN, "identify", f, "--drive-file", drive, "--generator-file", gen});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(f + ": no SYNC (0x080) in the log"));
  // A drive file of another node.
  const std::string node5 = drive_file_with("node5.yaml", "node_id: 1", "node_id: 5");
  r = run_process({WTSIM_BIN, "identify", log(), "--drive-file", node5, "--generator-file", gen});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("no TPDO1 0x185 of the drive (node 5) in the log"));
  const std::string gen9 = write("gen9.yaml", [&] {
    std::string t = slurp(gen);
    t.replace(t.find("node_id: 2"), 10, "node_id: 9");
    return t;
  }());
  r = run_process({WTSIM_BIN, "identify", log(), "--drive-file", drive, "--generator-file", gen9});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("no PDO of the generator (node 9"));
  // A PDO mapping other than the default.
  const std::string remapped =
      drive_file_with("remapped.yaml", "pdo_mapping: default",
                      "pdo_mapping: {rpdo1: [{index: 24640, bits: 16}, {index: 24689, bits: 16}], "
                      "tpdo1: [{index: 24641, bits: 16}, {index: 24684, bits: 32}]}");
  r = run_process({WTSIM_BIN, "identify", log(), "--drive-file", remapped});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr(remapped + " (node 1): its pdo_mapping is configured otherwise"));
  // A malformed line, and a PDO of the wrong length: file:line.
  f = write("bad-line.log", head + "(12.000000) vcan0 18G#00\n");
  r = run_process({WTSIM_BIN, "identify", f, "--drive-file", drive});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(f + ":401: frame '18G#00': the id is not hex"));
  f = write("short-pdo.log", head + "(12.000000) vcan0 181#0000\n");
  r = run_process({WTSIM_BIN, "identify", f, "--drive-file", drive});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(f + ":401: TPDO1 0x181 of the drive (node 1) has 2 bytes"));
  // The drive files are for a candump log only.
  const auto csv = write("tiny.csv", "time_s,speed_radps,flags,command_nm\n0,0,0,0\n");
  r = run_process({WTSIM_BIN, "identify", csv, "--drive-file", drive});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("not a candump log"));
}

}  // namespace
