#include "common.hpp"
#include "wtsim/canopen/object_dictionary.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <stdexcept>
#include <vector>

namespace wtsim::canopen {
namespace {

using test::spec;

std::vector<std::uint8_t> le(std::initializer_list<std::uint8_t> b) {
  return b;
}

class OdFixture : public ::testing::Test {
 protected:
  OdFixture() : od(5) {
    add_identity_objects(od, DeviceIdentity{0x00020192, 0x1234, 0x42, 0x00010002, 7, "wtsim"});
    od.add_var(0x1017, spec("Producer heartbeat time", DataType::kUnsigned16, Access::kRw));
    od.add_var(0x2000, spec("Write-only", DataType::kUnsigned32, Access::kWo));
    EntrySpec lim = spec("Limited", DataType::kInteger16, Access::kRw, 0);
    lim.low_limit = -1000;
    lim.high_limit = 1000;
    od.add_var(0x2001, lim);
    EntrySpec str = spec("Text", DataType::kVisibleString, Access::kRw);
    str.default_string = "abc";
    str.capacity = 8;
    od.add_var(0x2002, str);
    od.add_var(0x2003, spec("Flag", DataType::kBoolean, Access::kRw));
    od.add_var(0x2004, spec("Const", DataType::kUnsigned8, Access::kConst, 9));
    EntrySpec real = spec("Gain", DataType::kReal32, Access::kRw);
    real.default_real = 1.5f;
    od.add_var(0x2005, real);
    od.add_object(0x2010, ObjectType::kArray, "Array");
    for (std::uint8_t i = 1; i <= 3; ++i) {
      EntrySpec e = spec("Element", DataType::kInteger32, Access::kRw, -i);
      e.subindex = i;
      od.add_entry(0x2010, e);
    }
    EntrySpec cob = spec("COB-ID", DataType::kUnsigned32, Access::kRw, 0x180);
    cob.node_id_relative = true;
    od.add_var(0x2020, cob);
  }
  ObjectDictionary od;
};
// Suite names carry "canopen" so that ctest -R canopen finds them.
using canopen_od = OdFixture;

TEST(canopen_od_types, CarryTheirCiA301Codes) {
  EXPECT_EQ(static_cast<int>(DataType::kBoolean), 0x0001);
  EXPECT_EQ(static_cast<int>(DataType::kInteger8), 0x0002);
  EXPECT_EQ(static_cast<int>(DataType::kInteger16), 0x0003);
  EXPECT_EQ(static_cast<int>(DataType::kInteger32), 0x0004);
  EXPECT_EQ(static_cast<int>(DataType::kUnsigned8), 0x0005);
  EXPECT_EQ(static_cast<int>(DataType::kUnsigned16), 0x0006);
  EXPECT_EQ(static_cast<int>(DataType::kUnsigned32), 0x0007);
  EXPECT_EQ(static_cast<int>(DataType::kReal32), 0x0008);
  EXPECT_EQ(static_cast<int>(DataType::kVisibleString), 0x0009);
  EXPECT_EQ(static_cast<int>(DataType::kDomain), 0x000F);
  EXPECT_EQ(fixed_size(DataType::kInteger16), 2u);
  EXPECT_EQ(fixed_size(DataType::kReal32), 4u);
  EXPECT_EQ(fixed_size(DataType::kVisibleString), 0u);
  EXPECT_STREQ(to_string(Access::kRww), "rww");
  EXPECT_STREQ(to_string(Access::kConst), "const");
  EXPECT_EQ(static_cast<int>(ObjectType::kRecord), 0x9);
  EXPECT_STREQ(abort_text(0x06090011), "Sub-index does not exist");
  EXPECT_STREQ(abort_text(0x08000021),
               "Data cannot be transferred or stored to the application because of local control");
}

TEST_F(canopen_od, EntriesAreSortedAndFound) {
  const auto e = od.entries();
  for (std::size_t i = 1; i < e.size(); ++i)
    EXPECT_TRUE(e[i - 1].index < e[i].index ||
                (e[i - 1].index == e[i].index && e[i - 1].spec.subindex < e[i].spec.subindex));
  ASSERT_NE(od.find(0x1018, 3), nullptr);
  EXPECT_EQ(od.find(0x1018, 3)->spec.name, "Revision number");
  EXPECT_EQ(od.check_exists(0x1018, 4), 0u);
  EXPECT_EQ(od.check_exists(0x1018, 5), abort_code::kNoSubindex);
  EXPECT_EQ(od.check_exists(0x1234, 0), abort_code::kNoObject);
  EXPECT_EQ(od.find_object(0x2010)->type, ObjectType::kArray);
}

TEST_F(canopen_od, Sub0OfAnArrayOrRecordIsTheHighestSubindex) {
  EXPECT_EQ(od.value<std::uint8_t>(0x1018, 0), 4);
  EXPECT_EQ(od.value<std::uint8_t>(0x2010, 0), 3);
  EXPECT_EQ(od.find(0x2010, 0)->spec.access, Access::kRo);
  EXPECT_EQ(od.sdo_write(0x2010, 0, le({2})), abort_code::kWriteReadOnly);
  // An explicit sub0 (e.g. a PDO mapping count) replaces the automatic one.
  od.add_object(0x2011, ObjectType::kRecord, "Explicit");
  EntrySpec s0 = spec("Count", DataType::kUnsigned8, Access::kRw, 1);
  od.add_entry(0x2011, s0);
  EntrySpec s1 = spec("One", DataType::kUnsigned32, Access::kRw);
  s1.subindex = 1;
  od.add_entry(0x2011, s1);
  EXPECT_EQ(od.value<std::uint8_t>(0x2011, 0), 1);
  EXPECT_EQ(od.sdo_write(0x2011, 0, le({0})), 0u);
}

TEST_F(canopen_od, DefaultsIncludingNodeRelativeAndSigned) {
  EXPECT_EQ(od.value<std::uint32_t>(0x1000, 0), 0x00020192u);
  EXPECT_EQ(od.value<std::uint32_t>(0x2020, 0), 0x185u);  // $NODEID+0x180, node 5
  EXPECT_EQ(od.value<std::int32_t>(0x2010, 2), -2);
  EXPECT_EQ(od.value<float>(0x2005, 0), 1.5f);
  EXPECT_EQ(od.get_string(0x1008, 0), "wtsim");
  EXPECT_EQ(od.get_string(0x2002, 0), "abc");
  const auto b = od.bytes(0x2010, 1);  // -1 as INTEGER32, little-endian
  EXPECT_EQ(std::vector<std::uint8_t>(b.begin(), b.end()), le({0xFF, 0xFF, 0xFF, 0xFF}));
}

TEST_F(canopen_od, DeviceSideBypassesAccessButNotTheType) {
  EXPECT_EQ(od.set<std::uint32_t>(0x1000, 0, 0x00030192), 0u);  // ro for the bus, not for us
  EXPECT_EQ(od.value<std::uint32_t>(0x1000, 0), 0x00030192u);
  EXPECT_EQ(od.set<std::uint16_t>(0x1000, 0, 1), abort_code::kTypeLength);
  std::uint16_t v = 0;
  EXPECT_EQ(od.get(0x1000, 0, v), abort_code::kTypeLength);
  EXPECT_EQ(od.get(0x1234, 0, v), abort_code::kNoObject);
  EXPECT_EQ(od.set<std::int16_t>(0x2001, 0, 5000), 0u);  // limits are for the bus
  EXPECT_EQ(od.value<std::int16_t>(0x2001, 0), 5000);
  EXPECT_EQ(od.set_string(0x2002, 0, "12345678"), 0u);
  EXPECT_EQ(od.set_string(0x2002, 0, "123456789"), abort_code::kTypeLengthHigh);
  EXPECT_EQ(od.get_string(0x2002, 0), "12345678");
}

TEST_F(canopen_od, BusAccessEnforcesAccessLengthAndRange) {
  std::array<std::uint8_t, 16> buf{};
  std::size_t n = 0;
  EXPECT_EQ(od.sdo_read(0x2000, 0, buf, n), abort_code::kReadWriteOnly);
  EXPECT_EQ(od.sdo_write(0x1000, 0, le({1, 2, 3, 4})), abort_code::kWriteReadOnly);
  EXPECT_EQ(od.sdo_write(0x2004, 0, le({1})), abort_code::kWriteReadOnly);  // const
  EXPECT_EQ(od.sdo_write(0x1017, 0, le({1, 2, 3})), abort_code::kTypeLengthHigh);
  EXPECT_EQ(od.sdo_write(0x1017, 0, le({1})), abort_code::kTypeLengthLow);
  EXPECT_EQ(od.sdo_write(0x2001, 0, le({0xE9, 0x03})), abort_code::kValueHigh);  // 1001
  EXPECT_EQ(od.sdo_write(0x2001, 0, le({0x17, 0xFC})), abort_code::kValueLow);   // -1001
  EXPECT_EQ(od.sdo_write(0x2001, 0, le({0x18, 0xFC})), 0u);                      // -1000
  EXPECT_EQ(od.value<std::int16_t>(0x2001, 0), -1000);
  EXPECT_EQ(od.sdo_write(0x2003, 0, le({2})), abort_code::kValueRange);  // BOOLEAN 0/1 only
  EXPECT_EQ(od.sdo_write(0x2003, 0, le({1})), 0u);
  EXPECT_EQ(od.sdo_write(0x2002, 0, le({'1', '2', '3', '4', '5', '6', '7', '8', '9'})),
            abort_code::kTypeLengthHigh);
  EXPECT_EQ(od.sdo_write(0x2002, 0, le({'h', 'i'})), 0u);  // a shorter string is fine
  EXPECT_EQ(od.get_string(0x2002, 0), "hi");
  ASSERT_EQ(od.sdo_read(0x2002, 0, buf, n), 0u);
  EXPECT_EQ(n, 2u);
  EXPECT_EQ(od.sdo_write(0x1018, 9, le({1})), abort_code::kNoSubindex);
  EXPECT_EQ(od.sdo_write(0x3000, 0, le({1})), abort_code::kNoObject);
}

struct StateGate {
  bool pre_operational = true;
  int calls = 0;
  std::uint32_t seen_value = 0;
  std::uint32_t old_value = 0;
  static std::uint32_t check(void* self, const ObjectDictionary& od,
                             const WriteRequest& w) noexcept {
    auto& g = *static_cast<StateGate*>(self);
    ++g.calls;
    g.seen_value = w.as_u32();
    g.old_value = od.value<std::uint16_t>(w.index, w.subindex);
    return g.pre_operational ? abort_code::kNone : abort_code::kDeviceState;
  }
};

TEST_F(canopen_od, WriteHookRefusesInTheWrongStateAndSeesOldAndNewValue) {
  StateGate gate;
  od.set_write_hook(0x1017, 0, WriteHook{&StateGate::check, &gate});
  gate.pre_operational = false;
  EXPECT_EQ(od.sdo_write(0x1017, 0, le({0xE8, 0x03})), abort_code::kDeviceState);
  EXPECT_EQ(od.value<std::uint16_t>(0x1017, 0), 0);  // nothing stored
  gate.pre_operational = true;
  EXPECT_EQ(od.sdo_write(0x1017, 0, le({0xE8, 0x03})), 0u);
  EXPECT_EQ(gate.seen_value, 1000u);
  EXPECT_EQ(gate.old_value, 0u);
  EXPECT_EQ(od.value<std::uint16_t>(0x1017, 0), 1000);
  // The hook runs after the standard checks: a wrong length never reaches it.
  const int calls = gate.calls;
  EXPECT_EQ(od.sdo_write(0x1017, 0, le({1})), abort_code::kTypeLengthLow);
  EXPECT_EQ(gate.calls, calls);
  // The device's own writes bypass the hook.
  gate.pre_operational = false;
  EXPECT_EQ(od.set<std::uint16_t>(0x1017, 0, 7), 0u);
  EXPECT_EQ(gate.calls, calls);
}

// A handle reads and writes as the access by index and subindex does: the same value either way,
// T{} and nothing written for a missing entry or another type, the bytes of a number.
TEST_F(canopen_od, AHandleAccessesItsEntryAsTheIndexAndSubindexDo) {
  const ObjectDictionary::Handle limited = od.handle(0x2001, 0);
  EXPECT_TRUE(limited.found);
  EXPECT_EQ(limited.size, 2u);
  EXPECT_EQ(od.set<std::int16_t>(limited, -1234), abort_code::kNone);  // the limits are the bus's
  EXPECT_EQ(od.value<std::int16_t>(0x2001, 0), -1234);
  EXPECT_EQ(od.value<std::int16_t>(limited), -1234);
  EXPECT_EQ(od.set<std::int16_t>(0x2001, 0, 77), abort_code::kNone);
  EXPECT_EQ(od.value<std::int16_t>(limited), 77);
  EXPECT_EQ(od.set<std::uint16_t>(limited, 1), abort_code::kTypeLength);  // another type
  EXPECT_EQ(od.value<std::uint16_t>(limited), 0);
  EXPECT_EQ(od.value<std::int16_t>(limited), 77);

  const ObjectDictionary::Handle element = od.handle(0x2010, 2);
  EXPECT_EQ(od.value<std::int32_t>(element), -2);
  const std::uint8_t raw[4] = {0x78, 0x56, 0x34, 0x12};
  od.set_bytes(element, raw);
  EXPECT_EQ(od.value<std::int32_t>(0x2010, 2), 0x12345678);
  const auto b = od.bytes(element);
  EXPECT_EQ(std::vector<std::uint8_t>(b.begin(), b.end()), le({0x78, 0x56, 0x34, 0x12}));
  EXPECT_EQ(od.value<bool>(od.handle(0x2003, 0)), false);
  EXPECT_EQ(od.set<bool>(od.handle(0x2003, 0), true), abort_code::kNone);
  EXPECT_TRUE(od.value<bool>(0x2003, 0));
  EXPECT_EQ(od.value<float>(od.handle(0x2005, 0)), 1.5f);

  // Missing: nothing found, nothing written.
  const ObjectDictionary::Handle missing = od.handle(0x7000, 0);
  EXPECT_FALSE(missing.found);
  EXPECT_EQ(od.value<std::uint32_t>(missing), 0u);
  EXPECT_EQ(od.set<std::uint32_t>(missing, 5), abort_code::kNoObject);
  EXPECT_TRUE(od.bytes(missing).empty());
  EXPECT_FALSE(od.handle(0x2010, 9).found);
  // A string: no number in it.
  const ObjectDictionary::Handle text = od.handle(0x2002, 0);
  EXPECT_TRUE(text.found);
  EXPECT_EQ(od.set<std::uint32_t>(text, 5), abort_code::kTypeLength);
  EXPECT_TRUE(od.bytes(text).empty());
  EXPECT_EQ(od.get_string(0x2002, 0), "abc");

  // A handle stays good when the defaults come back and when entries are added after it.
  od.restore_defaults();
  EXPECT_EQ(od.value<std::int16_t>(limited), 0);
  od.add_var(0x2000 - 1, spec("Added", DataType::kUnsigned8, Access::kRw, 3));
  od.add_var(0x3000, spec("Added too", DataType::kUnsigned32, Access::kRw, 4));
  EXPECT_EQ(od.value<std::int32_t>(element), -2);
  EXPECT_EQ(od.set<std::int16_t>(limited, 5), abort_code::kNone);
  EXPECT_EQ(od.value<std::int16_t>(0x2001, 0), 5);
  EXPECT_EQ(od.value<std::uint8_t>(0x1FFF, 0), 3);
}

TEST_F(canopen_od, RestoreDefaults) {
  ASSERT_EQ(od.sdo_write(0x1017, 0, le({0xE8, 0x03})), 0u);
  ASSERT_EQ(od.sdo_write(0x2002, 0, le({'x'})), 0u);
  od.restore_defaults(0x1000, 0x1FFF);  // reset communication
  EXPECT_EQ(od.value<std::uint16_t>(0x1017, 0), 0);
  EXPECT_EQ(od.get_string(0x2002, 0), "x");
  od.restore_defaults();  // reset node
  EXPECT_EQ(od.get_string(0x2002, 0), "abc");
  EXPECT_EQ(od.value<std::uint32_t>(0x2020, 0), 0x185u);
}

TEST(canopen_od_building, RefusesMalformedEntries) {
  ObjectDictionary od(1);
  EXPECT_THROW(ObjectDictionary(0), std::invalid_argument);
  EXPECT_THROW(ObjectDictionary(128), std::invalid_argument);
  od.add_var(0x2000, spec("a", DataType::kUnsigned8, Access::kRw));
  EXPECT_THROW(od.add_var(0x2000, spec("b", DataType::kUnsigned8, Access::kRw)),
               std::invalid_argument);
  EXPECT_THROW(od.add_var(0x2001, spec("c", DataType::kUnsigned8, Access::kRw, 256)),
               std::invalid_argument);
  EXPECT_THROW(od.add_var(0x2002, spec("d", DataType::kInteger8, Access::kRw, -129)),
               std::invalid_argument);
  EntrySpec lim = spec("e", DataType::kUnsigned8, Access::kRw, 50);
  lim.high_limit = 10;
  EXPECT_THROW(od.add_var(0x2003, lim), std::invalid_argument);
  EntrySpec str = spec("f", DataType::kVisibleString, Access::kRw);
  str.pdo_mappable = true;
  EXPECT_THROW(od.add_var(0x2004, str), std::invalid_argument);
  EXPECT_THROW(od.add_entry(0x2000, spec("g", DataType::kUnsigned8, Access::kRw)),
               std::invalid_argument);
  od.add_object(0x2005, ObjectType::kArray, "arr");
  EntrySpec e1 = spec("e1", DataType::kUnsigned16, Access::kRw);
  e1.subindex = 1;
  od.add_entry(0x2005, e1);
  EntrySpec e2 = spec("e2", DataType::kUnsigned32, Access::kRw);
  e2.subindex = 2;
  EXPECT_THROW(od.add_entry(0x2005, e2), std::invalid_argument);  // one type per ARRAY
  EXPECT_THROW(od.set_write_hook(0x7000, 0, WriteHook{}), std::invalid_argument);
}

}  // namespace
}  // namespace wtsim::canopen
