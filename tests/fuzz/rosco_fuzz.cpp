// libFuzzer target: the ROSCO Cp_Ct_Cq table reader; a table that parses must evaluate
// anywhere without reading out of bounds.
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "wtsim/model/aero.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const wtsim::model::CpTable t = wtsim::model::parse_rosco_cp_table(text, "fuzz.txt");
    for (double tsr : {-1.0, 0.0, 7.5, 1e9}) {
      for (double pitch : {-90.0, 0.0, 3.3, 1e9}) {
        if (!std::isfinite(t.eval(tsr, pitch))) __builtin_trap();
      }
    }
  } catch (const std::runtime_error&) {
  }
  return 0;
}
