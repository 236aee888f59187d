#pragma once

#include <CLI/CLI.hpp>

namespace wtsim::apps {

// Registers `wtsim view` on app: the operator page for a recorded run or a campaign.
void add_view_command(CLI::App& app);

}  // namespace wtsim::apps
