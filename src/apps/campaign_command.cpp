#include "campaign_command.hpp"

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include "wtsim/campaign/campaign.hpp"

#ifndef WTSIM_PLOT_SCRIPT
#define WTSIM_PLOT_SCRIPT ""
#endif

namespace wtsim::apps {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) {
  g_stop.store(true);
}

struct CampaignCmdOptions {
  std::string file;
  std::vector<std::string> sets;
  std::string out;
  std::string shard = "1/1";
  int jobs = 0;
  bool no_plots = false;
  std::string plot_script;
  bool realtime = false;
  std::string interface;
  bool emulator = false;
  bool continue_after_trip = false;
  double settle_s = 2.0;
};

std::string default_plot_script() {
  if (const char* env = std::getenv("WTSIM_PLOT_SCRIPT")) return env;
  // Next to the installed program (share/wtsim), else the source tree it was built from.
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const auto installed = exe.parent_path().parent_path() / "share/wtsim/plot_campaign.py";
    if (std::filesystem::exists(installed)) return installed.string();
  }
  return WTSIM_PLOT_SCRIPT;
}

int run(const CampaignCmdOptions& o) {
  const campaign::Campaign c = campaign::load_campaign(o.file, o.sets);  // validates all first
  campaign::Options opt;
  opt.out_dir = o.out;
  opt.jobs = o.jobs;
  std::tie(opt.shard_index, opt.shard_count) = campaign::parse_shard(o.shard);
  opt.plots = !o.no_plots;
  opt.plot_script = o.plot_script.empty() ? default_plot_script() : o.plot_script;
  if (o.realtime) {
    if (o.shard != "1/1") {
      throw std::runtime_error("--shard " + o.shard +
                               " with --realtime: one bench runs one test at a time");
    }
    if (o.interface.empty()) throw std::runtime_error("--realtime needs --interface IFACE");
    campaign::RealtimeOptions& ro = opt.realtime.emplace();
    ro.interface = o.interface;
    ro.emulator = o.emulator;
    ro.continue_after_trip = o.continue_after_trip;
    ro.settle_s = o.settle_s;
    std::error_code ec;
    ro.program_dir = std::filesystem::read_symlink("/proc/self/exe", ec).parent_path().string();
    campaign::check_realtime(c, ro);  // before anything starts
  } else if (o.emulator || !o.interface.empty() || o.continue_after_trip) {
    throw std::runtime_error("--interface, --emulator and --continue-after-trip need --realtime");
  }
  if (opt.plots && !std::filesystem::exists(opt.plot_script)) {
    throw std::runtime_error("the plotting script '" + opt.plot_script +
                             "' does not exist (set --plot-script or use --no-plots)");
  }
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  const campaign::Outcome oc = campaign::run_campaign(c, opt, g_stop);
  std::fprintf(
      stderr,
      "campaign %s: %zu runs in shard %s, %zu run now, %zu already complete, %zu failed%s\n",
      c.name.c_str(), oc.selected, o.shard.c_str(), oc.completed, oc.skipped, oc.failed,
      oc.interrupted ? "; interrupted, start again to resume" : "");
  std::fprintf(stderr, "outputs in %s (summary.csv, summary.json, report.md)\n", o.out.c_str());
  if (oc.interrupted) return 130;
  if (oc.stopped_early) return 1;
  if (oc.unexpected) {
    std::fprintf(stderr, "campaign %s: %zu runs do not behave as the campaign file expects\n",
                 c.name.c_str(), oc.unexpected);
  }
  return oc.failed || oc.unexpected ? 1 : 0;
}

}  // namespace

void add_campaign_command(CLI::App& app) {
  auto o = std::make_shared<CampaignCmdOptions>();
  CLI::App* cmd = app.add_subcommand("campaign", "Run a YAML campaign on the offline bench");
  cmd->add_option("campaign", o->file, "campaign YAML file")->required();
  cmd->add_option("--out", o->out, "output directory")->required();
  cmd->add_option("--set", o->sets,
                  "override a key of the base scenario for every run, before the groups' own "
                  "(repeatable), e.g. --set realtime.feedback_timeout_s=0.03");
  cmd->add_option("--shard", o->shard, "run only shard i of N (1-based), e.g. 2/4")
      ->capture_default_str();
  cmd->add_option("--jobs", o->jobs, "parallel runs (default: number of cores)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--no-plots", o->no_plots, "do not draw the figures");
  cmd->add_option("--plot-script", o->plot_script, "the plotting script (plot_campaign.py)");
  cmd->add_flag("--realtime", o->realtime,
                "run on the real-time pair (wtsim-controller, next to this program), one run at "
                "a time, each beside the offline bench's prediction");
  cmd->add_option("--interface", o->interface, "--realtime: the CAN interface (e.g. vcan0)");
  cmd->add_flag("--emulator", o->emulator,
                "--realtime: a fresh wtsim-emulator per run, with the run's plant and fault keys "
                "(else a real drive is on the bus)");
  cmd->add_flag("--continue-after-trip", o->continue_after_trip,
                "--realtime with a real drive: go on after a run that trips");
  cmd->add_option("--settle-s", o->settle_s, "--realtime: the pause between runs")
      ->check(CLI::Range(0.0, 600.0))
      ->capture_default_str();
  cmd->callback([o] {
    const int rc = run(*o);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace wtsim::apps
