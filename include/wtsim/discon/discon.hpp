#pragma once
// A Bladed-style external turbine controller: a shared library exporting
//
//   void DISCON(float* avrSWAP, int* aviFAIL, const char* accINFILE, char* avcOUTNAME,
//               char* avcMSG);
//
// as Bladed, OpenFAST's ServoDyn and HAWC2 load it (NREL's ROSCO is one). It is loaded with dlopen
// and called once at initialisation (status 0), before the cycle goes real-time, then once per
// cycle (status 1) with the avrSWAP record (1-based, as the Bladed user manual numbers it):
//
//   in   1 status, 2 time (s), 3 communication interval (s), 4/33/34 blade pitch (rad),
//        10 pitch actuator type (0: position), 14/15 shaft and electrical power (W),
//        20 generator speed, 21 rotor speed (rad/s), 23 generator torque (N m),
//        27 hub wind speed (m/s), 28 pitch control (0: collective), 49 message length,
//        50/51 lengths of the in-file and out-name strings, 61 number of blades,
//        129 the record's size
//   out  45 demanded collective pitch (rad), 47 demanded generator torque (N m),
//        aviFAIL < 0 with avcMSG: failure, the run stops; > 0: a warning, kept in message().
//
// The library is the user's: a call's time is its (the cycle reports it), and one that writes a
// file on every call does so on the real-time thread. Each Discon loads its own copy of the
// library (a library's state is global: two controllers in one process, the bench's and a
// reference turbine's, must not share it), from a private copy of the file.

#include <array>
#include <memory>
#include <string>
#include <string_view>

#include "wtsim/model/turbine.hpp"
#include "wtsim/model/turbine_controller.hpp"

namespace wtsim::discon {

struct DisconConfig {
  std::string library;  // the shared library's path
  std::string infile;   // the controller's own input file (accINFILE), as it is
  int blades = 3;
  // avcOUTNAME: the root name of what the controller writes (ROSCO: its .dbg files), in the
  // working directory. Each instance's own: a library's file units are the process's.
  std::string outname = "wtsim-discon";
};

class Discon final : public model::TurbineController {
 public:
  // Loads the library and finds DISCON. Throws std::runtime_error naming the library and what
  // went wrong (dlopen's or dlsym's error) when it cannot.
  explicit Discon(const DisconConfig& c);
  ~Discon() override;
  Discon(const Discon&) = delete;
  Discon& operator=(const Discon&) = delete;

  bool start(const model::ControllerInputs& in, model::ControllerDemands& out) override;
  bool step(const model::ControllerInputs& in, model::ControllerDemands& out) noexcept override;
  std::string_view message() const noexcept override { return message_.data(); }
  std::string_view name() const noexcept override { return name_; }
  // The last call's aviFAIL (0: success, > 0: a warning, < 0: failure).
  int fail_flag() const noexcept { return fail_; }

  static constexpr std::size_t kSwapSize = 3000;  // ROSCO reads records up to 1018
  static constexpr std::size_t kMessageSize = 1024;

 private:
  using Entry = void (*)(float*, int*, const char*, char*, char*);
  bool call(int status, const model::ControllerInputs& in, model::ControllerDemands& out) noexcept;
  DisconConfig c_;
  std::string name_;
  std::string copy_;  // the private copy loaded, removed on destruction
  void* handle_ = nullptr;
  Entry entry_ = nullptr;
  std::array<float, kSwapSize> swap_{};
  std::array<char, kMessageSize> message_{};
  std::array<char, 1024> outname_{};  // NUL-terminated
  std::string infile_z_;              // accINFILE, NUL-terminated
  int fail_ = 0;
  bool started_ = false;
};

// A controller for one turbine that runs (the bench's, each reference turbine's): a newly loaded
// DISCON library when the turbine has one (controller.type discon), null otherwise (the built-in
// controller, or none: TurbineControl's own). role names its outputs: wtsim-discon-ROLE-N, N
// counting the process's instances from 1.
// Throws as Discon does.
std::unique_ptr<model::TurbineController> make_controller(const model::TurbineParams& p,
                                                          const std::string& role);

}  // namespace wtsim::discon
