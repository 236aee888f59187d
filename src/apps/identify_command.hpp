#pragma once

#include <CLI/CLI.hpp>

namespace wtsim::apps {

// Registers `wtsim identify` on app; the callback runs it: the run's log read
// (config/run_log.hpp: a telemetry CSV, or a candump log decoded with the drive files or the
// scenario), identified (ident::identify), printed (text, or sim::identify_json with --json) and,
// when determined, the bench as identified written to --out (sim::bench_fragment_yaml).
void add_identify_command(CLI::App& app);

}  // namespace wtsim::apps
