#pragma once
// The parameters every inertia-compensation formula is built from, and their validation.
// Symbols as in ../shared/design/theory.md: T, J_s, M, k0, lambda0.

#include <stdexcept>
#include <string>

namespace wtsim::model {

// A parameter outside its allowed range; the message names the parameter, the value found and
// the range expected.
class ParameterError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct CompensationDesign {
  double period_s = 0.04;            // T, controller period
  double shaft_inertia_kgm2 = 0.72;  // J_s, bench shaft inertia
  double multiple = 1.0;             // M, J_t = M J_s
  int delay_cycles = 4;              // k0, integer part of the command delay
  double delay_fraction = 0.5;       // lambda0, fractional part, in [0, 1)

  double target_inertia_kgm2() const { return multiple * shaft_inertia_kgm2; }  // J_t
  double delay_s() const { return (delay_cycles + delay_fraction) * period_s; }
  // c = 1 - 1/M
  double c() const { return 1.0 - 1.0 / multiple; }

  bool operator==(const CompensationDesign&) const = default;
};

// Largest k0 whose filters (order k0 + 2) fit the fixed-capacity run-time filter.
inline constexpr int kMaxDelayCycles = 62;

// The first invalid parameter of a design: its name, the value found and the range expected.
struct DesignViolation {
  const char* name;
  double value;
  const char* expected;
};
// Real-time safe: false, and *first filled when given, for a design validate() refuses.
bool check(const CompensationDesign& d, DesignViolation* first = nullptr) noexcept;
// Throws ParameterError naming the first invalid parameter.
void validate(const CompensationDesign& d);

}  // namespace wtsim::model
