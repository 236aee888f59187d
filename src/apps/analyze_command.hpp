#pragma once

#include <CLI/CLI.hpp>

namespace wtsim::apps {

// Registers `wtsim analyze` on app; the callback runs it.
void add_analyze_command(CLI::App& app);

}  // namespace wtsim::apps
