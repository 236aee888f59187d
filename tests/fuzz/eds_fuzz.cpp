// libFuzzer target: arbitrary bytes through the EDS reader (canopen::read_eds, CiA 306). The
// only acceptable failure is an EdsError (which names the line); anything else escaping, or a
// crash, is a finding.
//
// Checked on what it reads (a failure traps): objects sorted by index and unique, each one's
// entries sorted by subindex and unique, a VAR's one entry at subindex 0; find() finds every
// object and entry; default_integer() and entry_spec() run on every entry.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "wtsim/canopen/eds.hpp"

namespace {

void check(bool ok) {
  if (!ok) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  wtsim::canopen::Eds eds;
  try {
    eds = wtsim::canopen::read_eds(text, "fuzz.eds");
  } catch (const wtsim::canopen::EdsError&) {
    return 0;
  }
  for (std::size_t i = 0; i < eds.objects.size(); ++i) {
    const wtsim::canopen::EdsObject& o = eds.objects[i];
    check(i == 0 || eds.objects[i - 1].index < o.index);
    check(eds.find(o.index) == &o);
    if (o.type == wtsim::canopen::ObjectType::kVar)
      check(o.entries.size() == 1 && o.entries[0].subindex == 0);
    for (std::size_t j = 0; j < o.entries.size(); ++j) {
      const wtsim::canopen::EdsEntry& e = o.entries[j];
      check(j == 0 || o.entries[j - 1].subindex < e.subindex);
      check(eds.find(o.index, e.subindex) == &e);
      (void)eds.default_integer(o.index, e.subindex, 127);
      (void)wtsim::canopen::entry_spec(e);
    }
  }
  return 0;
}
