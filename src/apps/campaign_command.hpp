#pragma once

#include <CLI/CLI.hpp>

namespace wtsim::apps {

// Registers `wtsim campaign` on app.
void add_campaign_command(CLI::App& app);

}  // namespace wtsim::apps
