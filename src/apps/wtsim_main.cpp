// wtsim: the offline tool: analyze, simulate, campaign, identify, drive (commissioning a drive:
// from-eds, and probe with SocketCAN), and view (the operator page for what was recorded; built
// with the real-time programs).

#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>

#include "analyze_command.hpp"
#include "campaign_command.hpp"
#include "drive_command.hpp"
#include "identify_command.hpp"
#include "simulate_command.hpp"
#ifdef WTSIM_WITH_VIEW
#include "view_command.hpp"
#endif
#include "wtsim/sim/offline_bench.hpp"

int main(int argc, char** argv) {
  wtsim::sim::keep_freed_memory_between_runs();
  CLI::App app{"wtsim: wind-turbine emulation on a motor test bench, with inertia compensation"};
  app.require_subcommand(1);
  wtsim::apps::add_analyze_command(app);
  wtsim::apps::add_simulate_command(app);
  wtsim::apps::add_campaign_command(app);
  wtsim::apps::add_identify_command(app);
  wtsim::apps::add_drive_command(app);
#ifdef WTSIM_WITH_VIEW
  wtsim::apps::add_view_command(app);
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "wtsim: error: " << e.what() << '\n';
    return 2;
  }
  return 0;
}
