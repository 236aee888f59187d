#include "wtsim/discon/discon.hpp"

#include <dlfcn.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <system_error>

namespace wtsim::discon {
namespace {

// 1-based avrSWAP records (the Bladed user manual's numbering).
enum Record : std::size_t {
  kStatus = 1,
  kTime = 2,
  kInterval = 3,
  kPitch1 = 4,
  kPitchActuator = 10,
  kShaftPower = 14,
  kElectricalPower = 15,
  kGeneratorSpeed = 20,
  kRotorSpeed = 21,
  kGeneratorTorque = 23,
  kWind = 27,
  kPitchControl = 28,
  kPitch2 = 33,
  kPitch3 = 34,
  kDemandedPitch = 45,
  kDemandedTorque = 47,
  kMessageLength = 49,
  kInfileLength = 50,
  kOutnameLength = 51,
  kBlades = 61,
  kSwapLength = 129,
};

// A private copy of the library in the temporary directory, loaded and unlinked: the mapping
// keeps it, and a second Discon of the same file gets state of its own.
void* load_copy(const std::string& library, std::string& error) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(library, ec)) {
    error = "no such file";
    return nullptr;
  }
  const char* tmp = std::getenv("TMPDIR");
  std::string pattern =
      std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/wtsim-discon-XXXXXX.so";
  const int fd = mkstemps(pattern.data(), 3);
  if (fd < 0) {
    error = std::string("cannot make a private copy in the temporary directory: ") +
            std::strerror(errno);
    return nullptr;
  }
  ::close(fd);
  fs::copy_file(library, pattern, fs::copy_options::overwrite_existing, ec);
  if (ec) {
    ::unlink(pattern.c_str());
    error = "cannot copy it to " + pattern + ": " + ec.message();
    return nullptr;
  }
  void* h = dlopen(pattern.c_str(), RTLD_NOW | RTLD_LOCAL);
  const char* why = h == nullptr ? dlerror() : nullptr;
  ::unlink(pattern.c_str());
  if (h == nullptr) error = why != nullptr ? why : "dlopen failed";
  return h;
}

}  // namespace

Discon::Discon(const DisconConfig& c) : c_(c) {
  name_ = std::filesystem::path(c.library).filename().string();
  std::string error;
  handle_ = load_copy(c.library, error);
  if (handle_ == nullptr) {
    throw std::runtime_error("DISCON library " + c.library + ": cannot load it (" + error + ")");
  }
  dlerror();
  void* sym = dlsym(handle_, "DISCON");
  if (sym == nullptr) {
    const char* error_text = dlerror();  // freed by the next dl call: copied first
    const std::string why = error_text != nullptr ? error_text : "dlsym found nothing";
    dlclose(handle_);
    handle_ = nullptr;
    throw std::runtime_error("DISCON library " + c.library +
                             ": no symbol DISCON, the Bladed-style entry point (" + why + ")");
  }
  entry_ = reinterpret_cast<Entry>(sym);  // NOLINT: dlsym's object pointer to a function
  infile_z_ = c.infile;
  if (c.outname.empty() || c.outname.size() >= outname_.size()) {
    throw std::runtime_error("DISCON library " + c.library + ": an output name of 1 to " +
                             std::to_string(outname_.size() - 1) + " characters, not '" +
                             c.outname + "'");
  }
  std::copy(c.outname.begin(), c.outname.end(), outname_.begin());
}

Discon::~Discon() {
  if (handle_ == nullptr) return;
  if (started_) {
    // The last call (status -1): the controller closes its files.
    model::ControllerInputs last;
    last.time_s = swap_[kTime - 1];
    model::ControllerDemands ignored;
    call(-1, last, ignored);
  }
  dlclose(handle_);
}

bool Discon::call(int status, const model::ControllerInputs& in,
                  model::ControllerDemands& out) noexcept {
  auto set = [this](Record r, double v) { swap_[r - 1] = static_cast<float>(v); };
  set(kStatus, status);
  set(kTime, in.time_s);
  set(kInterval, in.step_s);
  set(kPitch1, in.pitch_rad);
  set(kPitch2, in.pitch_rad);
  set(kPitch3, in.pitch_rad);
  set(kPitchActuator, 0);  // position
  set(kShaftPower, in.generator_torque_nm * in.generator_speed_radps);
  set(kElectricalPower, in.electrical_power_w);
  set(kGeneratorSpeed, in.generator_speed_radps);
  set(kRotorSpeed, in.rotor_speed_radps);
  set(kGeneratorTorque, in.generator_torque_nm);
  set(kWind, in.wind_mps);
  set(kPitchControl, 0);  // collective
  set(kMessageLength, static_cast<double>(kMessageSize - 1));
  set(kInfileLength, static_cast<double>(infile_z_.size() + 1));
  set(kOutnameLength, static_cast<double>(std::strlen(outname_.data()) + 1));
  set(kBlades, c_.blades);
  set(kSwapLength, static_cast<double>(kSwapSize));
  message_.fill('\0');
  fail_ = 0;
  entry_(swap_.data(), &fail_, infile_z_.c_str(), outname_.data(), message_.data());
  message_.back() = '\0';
  if (fail_ < 0) return false;
  out.pitch_rad = swap_[kDemandedPitch - 1];
  out.generator_torque_nm = swap_[kDemandedTorque - 1];
  return true;
}

bool Discon::start(const model::ControllerInputs& in, model::ControllerDemands& out) {
  started_ = true;
  return call(0, in, out);
}

bool Discon::step(const model::ControllerInputs& in, model::ControllerDemands& out) noexcept {
  return call(1, in, out);
}

std::unique_ptr<model::TurbineController> make_controller(const model::TurbineParams& p,
                                                          const std::string& role) {
  if (!p.discon) return nullptr;
  // Numbered: the runs of a campaign share the process (and the library's file units).
  static std::atomic<unsigned> instances{0};
  return std::make_unique<Discon>(
      DisconConfig{p.discon->library, p.discon->infile, 3,
                   "wtsim-discon-" + role + "-" + std::to_string(instances.fetch_add(1) + 1)});
}

}  // namespace wtsim::discon
