#pragma once

#include <CLI/CLI.hpp>

namespace wtsim::apps {

// Registers `wtsim simulate` on app.
void add_simulate_command(CLI::App& app);

}  // namespace wtsim::apps
