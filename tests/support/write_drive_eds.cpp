// Writes the EDS (CiA 306) of the emulated drive that a drive file configures, with the device's
// own canopen::DriveDevice::write_eds(): the starting point of config/can/wtsim-drive.eds, the
// published EDS, which is a reviewed document in the repository (the build never writes it).
// tests/unit/canopen_published_eds_test.cpp holds the published file against the device.
//
//   wtsim_write_drive_eds DRIVE_FILE OUT [MASTER_NODE CONSUMER_MS [DATE TIME]]
//
// DRIVE_FILE: config/drives/wtsim-emulated.yaml; the device is
// config::emulated_device_config(file, MASTER_NODE (16), CONSUMER_MS (300)). DATE (mm-dd-yyyy)
// and TIME (hh:mmAM/PM) go into [FileInfo]'s creation and modification keys.
// From the source tree (one line):
//   build/release/tests/wtsim_write_drive_eds config/drives/wtsim-emulated.yaml
//       config/can/wtsim-drive.eds 16 300 12-15-2026 02:30AM
#include <cstdint>
#include <exception>
#include <fstream>
#include <iostream>
#include <string>

#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/config/drive_file.hpp"

int main(int argc, char** argv) {
  if (argc != 3 && argc != 5 && argc != 7) {
    std::cerr << "usage: wtsim_write_drive_eds DRIVE_FILE OUT [MASTER_NODE CONSUMER_MS "
                 "[DATE TIME]]\n";
    return 2;
  }
  try {
    const int master = argc >= 5 ? std::stoi(argv[3]) : 16;
    const int consumer = argc >= 5 ? std::stoi(argv[4]) : 300;
    if (master < 1 || master > 127 || consumer < 0 || consumer > 65535) {
      std::cerr << "wtsim_write_drive_eds: MASTER_NODE 1..127, CONSUMER_MS 0..65535\n";
      return 2;
    }
    const wtsim::config::DriveFile file = wtsim::config::load_drive_file(argv[1]);
    const wtsim::canopen::DriveDevice device(wtsim::config::emulated_device_config(
        file, static_cast<std::uint8_t>(master), static_cast<std::uint16_t>(consumer)));
    wtsim::canopen::EdsInfo info;
    info.file_name = "wtsim-drive.eds";
    info.description =
        "wtsim's emulated CiA 402 drive (cyclic synchronous torque), as " + file.source +
        " configures it; the emulated generator is the same device at its own node id";
    info.created_by = "wtsim";
    info.vendor_name = "wtsim";
    if (argc == 7) {
      info.creation_date = argv[5];
      info.creation_time = argv[6];
    }
    const std::string text = device.write_eds(info);
    std::ofstream out(argv[2], std::ios::binary);
    out << text;
    out.close();
    if (!out) {
      std::cerr << "wtsim_write_drive_eds: cannot write " << argv[2] << "\n";
      return 1;
    }
  } catch (const std::exception& e) {
    std::cerr << "wtsim_write_drive_eds: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
