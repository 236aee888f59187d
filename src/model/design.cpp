#include "wtsim/model/design.hpp"

#include <cmath>
#include <sstream>

namespace wtsim::model {
namespace {

[[noreturn]] void fail(const char* name, double value, const char* expected) {
  std::ostringstream os;
  os.precision(17);
  os << "invalid parameter " << name << " = " << value << ": expected " << expected;
  throw ParameterError(os.str());
}

}  // namespace

bool check(const CompensationDesign& d, DesignViolation* first) noexcept {
  auto bad = [first](const char* name, double value, const char* expected) {
    if (first != nullptr) *first = {name, value, expected};
    return false;
  };
  if (!std::isfinite(d.period_s) || d.period_s <= 0.0) {
    return bad("T (period_s)", d.period_s, "a finite number > 0 s");
  }
  if (!std::isfinite(d.shaft_inertia_kgm2) || d.shaft_inertia_kgm2 <= 0.0) {
    return bad("J_s (shaft_inertia_kgm2)", d.shaft_inertia_kgm2, "a finite number > 0 kg m^2");
  }
  if (!std::isfinite(d.multiple) || d.multiple < 1.0) {
    return bad("M (multiple)", d.multiple, "a finite number >= 1");
  }
  if (d.delay_cycles < 0 || d.delay_cycles > kMaxDelayCycles) {
    return bad("k0 (delay_cycles)", d.delay_cycles, "an integer in [0, 62]");
  }
  if (!std::isfinite(d.delay_fraction) || d.delay_fraction < 0.0 || d.delay_fraction >= 1.0) {
    return bad("lambda0 (delay_fraction)", d.delay_fraction, "a finite number in [0, 1)");
  }
  return true;
}

void validate(const CompensationDesign& d) {
  DesignViolation v{};
  if (!check(d, &v)) fail(v.name, v.value, v.expected);
}

}  // namespace wtsim::model
