#pragma once

#include <CLI/CLI.hpp>

namespace wtsim::apps {

// Registers `wtsim drive from-eds` and `wtsim drive probe` (commissioning a drive: a draft drive
// file from its EDS, or from the drive itself over SDO; config/drive_draft.hpp). The probe needs
// SocketCAN (WTSIM_WITH_PROBE, the builds with the real-time programs); without it `drive probe`
// says so and exits 2.
void add_drive_command(CLI::App& app);

}  // namespace wtsim::apps
