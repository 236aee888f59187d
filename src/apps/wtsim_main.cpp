// wtsim: the offline tool (analyze now; simulate and campaign build on the same library).

#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>

#include "analyze_command.hpp"
#include "campaign_command.hpp"
#include "simulate_command.hpp"

int main(int argc, char** argv) {
  CLI::App app{"wtsim: wind-turbine emulation on a motor test bench, with inertia compensation"};
  app.require_subcommand(1);
  wtsim::apps::add_analyze_command(app);
  wtsim::apps::add_simulate_command(app);
  wtsim::apps::add_campaign_command(app);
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
