// PDOs against CiA 301: the communication and mapping records, the remapping sequence (by SDO
// frames written out by hand) and its refusals, packing and unpacking, SYNC counting.
#include "../support/frames.hpp"
#include "wtsim/canopen/pdo.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <vector>

#include "alloc_counter.hpp"
#include "common.hpp"
#include "wtsim/canopen/sdo.hpp"

namespace wtsim::canopen {
namespace {

using test::Bytes;
using test::bytes;
using test::frame;

using test::spec;

ObjectDictionary drive_objects() {
  ObjectDictionary od(1);
  add_identity_objects(od, {0x00020192, 1, 2, 3, 4, "drive"});
  od.add_var(0x1017, spec("Producer heartbeat time", DataType::kUnsigned16, Access::kRw, 0, false));
  od.add_var(0x2005, spec("Mappable u32", DataType::kUnsigned32, Access::kRw, 0, true));
  od.add_var(0x6040, spec("Controlword", DataType::kUnsigned16, Access::kRww, 0, true));
  od.add_var(0x6041, spec("Statusword", DataType::kUnsigned16, Access::kRo, 0, true));
  od.add_var(0x606C, spec("Velocity actual value", DataType::kInteger32, Access::kRo, 0, true));
  od.add_var(0x6071, spec("Target torque", DataType::kInteger16, Access::kRww, 0, true));
  od.add_var(0x6077, spec("Torque actual value", DataType::kInteger16, Access::kRo, 0, true));
  return od;
}

PdoConfig tpdo1_config() {
  PdoConfig c;
  c.number = 1;
  c.transmission_type = 1;
  c.mapping = {pdo_map_entry(0x6041, 0, 16), pdo_map_entry(0x606C, 0, 32),
               pdo_map_entry(0x6077, 0, 16)};
  return c;
}

PdoConfig rpdo1_config(std::uint8_t type) {
  PdoConfig c;
  c.number = 1;
  c.transmission_type = type;
  c.mapping = {pdo_map_entry(0x6040, 0, 16), pdo_map_entry(0x6071, 0, 16)};
  return c;
}

class PdoFixture : public ::testing::Test {
 protected:
  PdoFixture()
      : od(drive_objects()), tpdo(od, tpdo1_config()), rpdo(od, rpdo1_config(255)), sdo(od) {}

  // An SDO request to node 1, the server's answer.
  Bytes ask(const Bytes& request) {
    can::Frame out;
    EXPECT_TRUE(sdo.on_frame(frame(0x601, request), 0, out));
    return bytes(out);
  }
  // Writes via the bus side; returns the abort code (0: done).
  std::uint32_t write_u32(std::uint16_t i, std::uint8_t s, std::uint32_t v) {
    const std::uint8_t b[4] = {static_cast<std::uint8_t>(v), static_cast<std::uint8_t>(v >> 8),
                               static_cast<std::uint8_t>(v >> 16),
                               static_cast<std::uint8_t>(v >> 24)};
    return od.sdo_write(i, s, b);
  }
  std::uint32_t write_u8(std::uint16_t i, std::uint8_t s, std::uint8_t v) {
    return od.sdo_write(i, s, {&v, 1});
  }

  ObjectDictionary od;
  Tpdo tpdo;
  Rpdo rpdo;
  SdoServer sdo;
};
// Suite names carry "canopen" so that ctest -R canopen finds them.
using canopen_pdo = PdoFixture;

Bytes ok(std::uint16_t index, std::uint8_t sub) {
  return {
      0x60, static_cast<std::uint8_t>(index), static_cast<std::uint8_t>(index >> 8), sub, 0, 0, 0,
      0};
}
Bytes abort_of(std::uint16_t index, std::uint8_t sub, std::uint32_t code) {
  return bytes(sdo_abort_frame(0x581, index, sub, code));
}

TEST_F(canopen_pdo, RecordsInTheDictionary) {
  EXPECT_EQ(od.find_object(0x1800)->type, ObjectType::kRecord);
  EXPECT_EQ(od.value<std::uint8_t>(0x1800, 0), 2);
  EXPECT_EQ(od.value<std::uint32_t>(0x1800, 1), 0x40000181u);  // 0x180 + node id, bit 30: no RTR
  EXPECT_EQ(od.value<std::uint8_t>(0x1800, 2), 1);
  EXPECT_EQ(od.value<std::uint32_t>(0x1400, 1), 0x201u);
  EXPECT_EQ(od.value<std::uint8_t>(0x1400, 2), 255);
  EXPECT_EQ(od.value<std::uint8_t>(0x1A00, 0), 3);
  EXPECT_EQ(od.value<std::uint32_t>(0x1A00, 1), 0x60410010u);
  EXPECT_EQ(od.value<std::uint32_t>(0x1A00, 2), 0x606C0020u);
  EXPECT_EQ(od.value<std::uint32_t>(0x1A00, 4), 0u);
  EXPECT_EQ(od.value<std::uint8_t>(0x1600, 0), 2);
  EXPECT_EQ(od.find(0x1A00, 8)->spec.access, Access::kRw);
  EXPECT_TRUE(tpdo.valid());
  EXPECT_EQ(tpdo.cob_id(), 0x181u);
  EXPECT_EQ(tpdo.mapped_bytes(), 8);
  EXPECT_EQ(rpdo.mapped_bytes(), 4);
  EXPECT_TRUE(tpdo.synchronous());
  EXPECT_FALSE(rpdo.synchronous());
  PdoConfig t2;
  t2.number = 2;
  t2.valid = false;
  Tpdo tpdo2(od, t2);
  EXPECT_EQ(od.value<std::uint32_t>(0x1801, 1), 0xC0000281u);
  EXPECT_FALSE(tpdo2.valid());
  PdoConfig r3;
  r3.number = 3;
  r3.cob_id = 0x333;
  Rpdo rpdo3(od, r3);
  EXPECT_EQ(od.value<std::uint32_t>(0x1402, 1), 0x333u);
}

TEST_F(canopen_pdo, PackTpdoFromTheDictionary) {
  od.set<std::uint16_t>(0x6041, 0, 0x0627);  // operation enabled
  od.set<std::int32_t>(0x606C, 0, -1500);
  od.set<std::int16_t>(0x6077, 0, 250);
  can::Frame f;
  ASSERT_EQ(tpdo.pack(f), PdoStatus::kOk);
  EXPECT_EQ(f.id, 0x181u);
  EXPECT_EQ(bytes(f), (Bytes{0x27, 0x06, 0x24, 0xFA, 0xFF, 0xFF, 0xFA, 0x00}));
}

TEST_F(canopen_pdo, UnpackEventDrivenRpdoIntoTheDictionary) {
  EXPECT_EQ(rpdo.on_frame(frame(0x201, {0x0F, 0x00, 0xF4, 0x01})), PdoStatus::kOk);
  EXPECT_EQ(od.value<std::uint16_t>(0x6040, 0), 0x000F);
  EXPECT_EQ(od.value<std::int16_t>(0x6071, 0), 500);
  EXPECT_EQ(rpdo.on_frame(frame(0x202, {0x06, 0x00, 0, 0})), PdoStatus::kWrongId);
  EXPECT_EQ(od.value<std::uint16_t>(0x6040, 0), 0x000F);
}

TEST_F(canopen_pdo, WrongLengthRpdoIsRefusedAndCounted) {
  EXPECT_EQ(rpdo.on_frame(frame(0x201, {0x06, 0x00, 0x10})), PdoStatus::kTooShort);
  EXPECT_EQ(rpdo.on_frame(frame(0x201, {0x06, 0x00, 0x10, 0x00, 0x00})), PdoStatus::kTooLong);
  EXPECT_EQ(rpdo.length_errors(), 2u);
  EXPECT_EQ(od.value<std::uint16_t>(0x6040, 0), 0);
  EXPECT_EQ(od.value<std::int16_t>(0x6071, 0), 0);
  EXPECT_EQ(rpdo.unpack(frame(0x201, {1})), PdoStatus::kTooShort);
  EXPECT_EQ(rpdo.length_errors(), 3u);
}

TEST(canopen_pdo_sync, SynchronousRpdoIsActuatedAtTheNextSync) {
  ObjectDictionary od = drive_objects();
  Rpdo rpdo(od, rpdo1_config(1));
  EXPECT_FALSE(rpdo.on_sync());  // nothing held
  ASSERT_EQ(rpdo.on_frame(frame(0x201, {0x0F, 0x00, 0x64, 0x00})), PdoStatus::kOk);
  EXPECT_EQ(od.value<std::uint16_t>(0x6040, 0), 0);  // received after SYNC k ...
  ASSERT_EQ(rpdo.on_frame(frame(0x201, {0x0F, 0x00, 0xC8, 0x00})), PdoStatus::kOk);  // newer
  EXPECT_TRUE(rpdo.on_sync());  // ... actuated at SYNC k + 1, the latest frame
  EXPECT_EQ(od.value<std::uint16_t>(0x6040, 0), 0x000F);
  EXPECT_EQ(od.value<std::int16_t>(0x6071, 0), 200);
  EXPECT_FALSE(rpdo.on_sync());
  EXPECT_EQ(rpdo.on_frame(frame(0x201, {0x0F})), PdoStatus::kTooShort);  // never held
  EXPECT_FALSE(rpdo.on_sync());
}

TEST(canopen_pdo_sync, TpdoOfTypeNIsSentEveryNthSync) {
  ObjectDictionary od = drive_objects();
  PdoConfig c = tpdo1_config();
  c.transmission_type = 3;
  Tpdo tpdo(od, c);
  std::vector<int> sent;
  can::Frame f;
  for (int k = 1; k <= 9; ++k)
    if (tpdo.on_sync(f)) sent.push_back(k);
  EXPECT_EQ(sent, (std::vector<int>{3, 6, 9}));
  EXPECT_EQ(f.id, 0x181u);
  // Type 1: every SYNC; the new type restarts the count.
  std::uint8_t one = 1;
  ASSERT_EQ(od.sdo_write(0x1800, 2, {&one, 1}), 0u);
  sent.clear();
  for (int k = 1; k <= 3; ++k)
    if (tpdo.on_sync(f)) sent.push_back(k);
  EXPECT_EQ(sent, (std::vector<int>{1, 2, 3}));
  // Event-driven: never on SYNC.
  std::uint8_t event = 255;
  ASSERT_EQ(od.sdo_write(0x1800, 2, {&event, 1}), 0u);
  EXPECT_FALSE(tpdo.on_sync(f));
  EXPECT_EQ(tpdo.pack(f), PdoStatus::kOk);
}

TEST_F(canopen_pdo, NotValidPdoSendsAndTakesNothing) {
  ASSERT_EQ(write_u32(0x1800, 1, 0x80000181), 0u);
  ASSERT_EQ(write_u32(0x1400, 1, 0x80000201), 0u);
  can::Frame f;
  EXPECT_EQ(tpdo.pack(f), PdoStatus::kNotValid);
  EXPECT_FALSE(tpdo.on_sync(f));
  EXPECT_EQ(rpdo.on_frame(frame(0x201, {1, 0, 2, 0})), PdoStatus::kNotValid);
  EXPECT_EQ(od.value<std::uint16_t>(0x6040, 0), 0);
}

TEST_F(canopen_pdo, RemappingByTheStandardSequence) {
  // 1. TPDO1 not valid (COB-ID bit 31); 2. count 0; 3. entries; 4. count; 5. valid again.
  EXPECT_EQ(ask({0x23, 0x00, 0x18, 0x01, 0x81, 0x01, 0x00, 0x80}), ok(0x1800, 1));
  EXPECT_EQ(ask({0x2F, 0x00, 0x1A, 0x00, 0x00, 0x00, 0x00, 0x00}), ok(0x1A00, 0));
  EXPECT_EQ(ask({0x23, 0x00, 0x1A, 0x01, 0x20, 0x00, 0x6C, 0x60}), ok(0x1A00, 1));  // 606C 32b
  EXPECT_EQ(ask({0x23, 0x00, 0x1A, 0x02, 0x10, 0x00, 0x41, 0x60}), ok(0x1A00, 2));  // 6041 16b
  EXPECT_EQ(ask({0x2F, 0x00, 0x1A, 0x00, 0x02, 0x00, 0x00, 0x00}), ok(0x1A00, 0));
  EXPECT_EQ(ask({0x23, 0x00, 0x18, 0x01, 0x81, 0x01, 0x00, 0x00}), ok(0x1800, 1));
  od.set<std::int32_t>(0x606C, 0, 0x01020304);
  od.set<std::uint16_t>(0x6041, 0, 0x0237);
  can::Frame f;
  ASSERT_EQ(tpdo.pack(f), PdoStatus::kOk);
  EXPECT_EQ(bytes(f), (Bytes{0x04, 0x03, 0x02, 0x01, 0x37, 0x02}));
  // The RPDO too: controlword only, then a 2-byte frame is the right length.
  EXPECT_EQ(ask({0x23, 0x00, 0x14, 0x01, 0x01, 0x02, 0x00, 0x80}), ok(0x1400, 1));
  EXPECT_EQ(ask({0x2F, 0x00, 0x16, 0x00, 0x00, 0x00, 0x00, 0x00}), ok(0x1600, 0));
  EXPECT_EQ(ask({0x23, 0x00, 0x16, 0x01, 0x10, 0x00, 0x40, 0x60}), ok(0x1600, 1));
  EXPECT_EQ(ask({0x2F, 0x00, 0x16, 0x00, 0x01, 0x00, 0x00, 0x00}), ok(0x1600, 0));
  EXPECT_EQ(ask({0x23, 0x00, 0x14, 0x01, 0x01, 0x02, 0x00, 0x00}), ok(0x1400, 1));
  EXPECT_EQ(rpdo.on_frame(frame(0x201, {0x06, 0x00})), PdoStatus::kOk);
  EXPECT_EQ(od.value<std::uint16_t>(0x6040, 0), 0x0006);
}

// The mapping is read as it stands at each use: remapped after a use, by the bus or by the
// device's own code, the next frame has the new layout; one that no longer resolves is refused
// until it does again.
TEST_F(canopen_pdo, AMappingChangedAfterUseIsTheOneUsedNext) {
  od.set<std::uint16_t>(0x6041, 0, 0x0627);
  od.set<std::int32_t>(0x606C, 0, -1500);
  od.set<std::int16_t>(0x6077, 0, 250);
  can::Frame f;
  ASSERT_EQ(tpdo.pack(f), PdoStatus::kOk);
  EXPECT_EQ(f.len, 8u);
  EXPECT_EQ(tpdo.mapped_bytes(), 8u);
  // The bus: TPDO1 = 0x6077 alone.
  EXPECT_EQ(ask({0x23, 0x00, 0x18, 0x01, 0x81, 0x01, 0x00, 0x80}), ok(0x1800, 1));
  EXPECT_EQ(ask({0x2F, 0x00, 0x1A, 0x00, 0x00, 0x00, 0x00, 0x00}), ok(0x1A00, 0));
  EXPECT_EQ(ask({0x23, 0x00, 0x1A, 0x01, 0x10, 0x00, 0x77, 0x60}), ok(0x1A00, 1));
  EXPECT_EQ(ask({0x2F, 0x00, 0x1A, 0x00, 0x01, 0x00, 0x00, 0x00}), ok(0x1A00, 0));
  EXPECT_EQ(ask({0x23, 0x00, 0x18, 0x01, 0x81, 0x01, 0x00, 0x00}), ok(0x1800, 1));
  ASSERT_EQ(tpdo.pack(f), PdoStatus::kOk);
  EXPECT_EQ(bytes(f), (Bytes{0xFA, 0x00}));
  EXPECT_EQ(tpdo.mapping_count(), 1u);
  EXPECT_EQ(tpdo.mapping_entry(1), pdo_map_entry(0x6077, 0, 16));
  EXPECT_EQ(tpdo.mapping_entry(0), 0u);
  EXPECT_EQ(tpdo.mapping_entry(9), 0u);
  // The device's own code (no hook): entry 1 to the statusword, then to an object it lacks.
  ASSERT_EQ(od.set<std::uint32_t>(0x1A00, 1, pdo_map_entry(0x6041, 0, 16)), abort_code::kNone);
  ASSERT_EQ(tpdo.pack(f), PdoStatus::kOk);
  EXPECT_EQ(bytes(f), (Bytes{0x27, 0x06}));
  ASSERT_EQ(od.set<std::uint32_t>(0x1A00, 1, pdo_map_entry(0x7000, 0, 16)), abort_code::kNone);
  EXPECT_EQ(tpdo.pack(f), PdoStatus::kBadMapping);
  EXPECT_EQ(tpdo.pack(f), PdoStatus::kBadMapping);
  EXPECT_EQ(tpdo.mapped_bytes(), 0u);
  ASSERT_EQ(od.set<std::uint8_t>(0x1A00, 0, 2), abort_code::kNone);
  ASSERT_EQ(od.set<std::uint32_t>(0x1A00, 1, pdo_map_entry(0x6077, 0, 16)), abort_code::kNone);
  ASSERT_EQ(od.set<std::uint32_t>(0x1A00, 2, pdo_map_entry(0x6041, 0, 16)), abort_code::kNone);
  ASSERT_EQ(tpdo.pack(f), PdoStatus::kOk);
  EXPECT_EQ(bytes(f), (Bytes{0xFA, 0x00, 0x27, 0x06}));
  // The RPDO likewise: its length follows its mapping.
  EXPECT_EQ(rpdo.on_frame(frame(0x201, {0x0F, 0x00, 0xF4, 0x01})), PdoStatus::kOk);
  ASSERT_EQ(od.set<std::uint8_t>(0x1600, 0, 1), abort_code::kNone);
  EXPECT_EQ(rpdo.on_frame(frame(0x201, {0x0F, 0x00, 0xF4, 0x01})), PdoStatus::kTooLong);
  EXPECT_EQ(rpdo.on_frame(frame(0x201, {0x06, 0x00})), PdoStatus::kOk);
  EXPECT_EQ(od.value<std::uint16_t>(0x6040, 0), 0x0006);
  EXPECT_EQ(od.value<std::int16_t>(0x6071, 0), 500);
}

TEST_F(canopen_pdo, MappingRefusedWhileValid) {
  // PDO valid: neither the count nor an entry may change.
  EXPECT_EQ(ask({0x2F, 0x00, 0x1A, 0x00, 0x00, 0x00, 0x00, 0x00}),
            abort_of(0x1A00, 0, abort_code::kValueRange));
  EXPECT_EQ(ask({0x23, 0x00, 0x1A, 0x01, 0x10, 0x00, 0x77, 0x60}),
            abort_of(0x1A00, 1, abort_code::kValueRange));
  EXPECT_EQ(od.value<std::uint8_t>(0x1A00, 0), 3);
}

TEST_F(canopen_pdo, EntryRefusedWhileTheCountIsNotZero) {
  ASSERT_EQ(write_u32(0x1800, 1, 0x80000181), 0u);
  EXPECT_EQ(ask({0x23, 0x00, 0x1A, 0x01, 0x10, 0x00, 0x77, 0x60}),
            abort_of(0x1A00, 1, abort_code::kValueRange));
  EXPECT_EQ(od.value<std::uint32_t>(0x1A00, 1), 0x60410010u);
}

TEST_F(canopen_pdo, EntriesThatCannotBeMapped) {
  ASSERT_EQ(write_u32(0x1800, 1, 0x80000181), 0u);
  ASSERT_EQ(write_u8(0x1A00, 0, 0), 0u);
  ASSERT_EQ(write_u32(0x1400, 1, 0x80000201), 0u);
  ASSERT_EQ(write_u8(0x1600, 0, 0), 0u);
  EXPECT_EQ(write_u32(0x1A00, 1, 0x10170010), abort_code::kNotMappable);  // not PDO-mappable
  EXPECT_EQ(write_u32(0x1A00, 1, 0x60410008), abort_code::kNotMappable);  // wrong length
  EXPECT_EQ(write_u32(0x1A00, 1, 0x10080008), abort_code::kNotMappable);  // a string
  EXPECT_EQ(write_u32(0x1A00, 1, 0x70000010), abort_code::kNoObject);     // no such object
  EXPECT_EQ(write_u32(0x1600, 1, 0x60410010), abort_code::kNotMappable);  // ro into an RPDO
  EXPECT_EQ(write_u32(0x1600, 1, 0x60400010), 0u);
  EXPECT_EQ(write_u32(0x1A00, 1, 0x60400010), 0u);  // rww is readable: a TPDO may send it
  EXPECT_EQ(write_u32(0x1A00, 2, 0), 0u);           // an unused entry
  // The count validates every entry up to it: entry 2 is empty.
  EXPECT_EQ(write_u8(0x1A00, 0, 2), abort_code::kNotMappable);
  EXPECT_EQ(write_u8(0x1A00, 0, 9), abort_code::kValueHigh);
  EXPECT_EQ(od.value<std::uint8_t>(0x1A00, 0), 0);
  EXPECT_EQ(write_u8(0x1A00, 0, 1), 0u);
}

TEST_F(canopen_pdo, MappingLongerThan64BitsIsRefused) {
  ASSERT_EQ(write_u32(0x1800, 1, 0x80000181), 0u);
  ASSERT_EQ(write_u8(0x1A00, 0, 0), 0u);
  ASSERT_EQ(write_u32(0x1A00, 1, 0x606C0020), 0u);
  ASSERT_EQ(write_u32(0x1A00, 2, 0x20050020), 0u);
  ASSERT_EQ(write_u32(0x1A00, 3, 0x60410010), 0u);
  EXPECT_EQ(write_u8(0x1A00, 0, 3), abort_code::kPdoLength);
  EXPECT_EQ(od.value<std::uint8_t>(0x1A00, 0), 0);
  EXPECT_EQ(write_u8(0x1A00, 0, 2), 0u);  // exactly 64 bits
  EXPECT_EQ(tpdo.mapped_bytes(), 8);
}

TEST_F(canopen_pdo, RemappingOutsidePreOperationalIsRefused) {
  ASSERT_EQ(write_u32(0x1800, 1, 0x80000181), 0u);
  tpdo.set_remapping_allowed(false);  // the caller: NMT operational
  EXPECT_EQ(ask({0x2F, 0x00, 0x1A, 0x00, 0x00, 0x00, 0x00, 0x00}),
            abort_of(0x1A00, 0, abort_code::kDeviceState));
  tpdo.set_remapping_allowed(true);
  EXPECT_EQ(ask({0x2F, 0x00, 0x1A, 0x00, 0x00, 0x00, 0x00, 0x00}), ok(0x1A00, 0));
}

TEST_F(canopen_pdo, TransmissionTypes) {
  for (const int t : {1, 120, 240, 254, 255}) EXPECT_EQ(write_u8(0x1800, 2, t), 0u) << t;
  for (const int t : {0, 241, 251, 252, 253})
    EXPECT_EQ(write_u8(0x1800, 2, t), abort_code::kValueRange) << t;
  EXPECT_EQ(od.value<std::uint8_t>(0x1800, 2), 255);
}

TEST_F(canopen_pdo, CobIdRules) {
  EXPECT_EQ(write_u32(0x1800, 1, 0x191), abort_code::kValueRange);  // changed while valid
  EXPECT_EQ(write_u32(0x1800, 1, 0x80000191), 0u);                  // not valid first: fine
  EXPECT_EQ(write_u32(0x1800, 1, 0x191), 0u);
  EXPECT_EQ(tpdo.cob_id(), 0x191u);
  ASSERT_EQ(write_u32(0x1800, 1, 0x80000191), 0u);
  EXPECT_EQ(write_u32(0x1800, 1, 0xA0000191), abort_code::kValueRange);  // 29-bit frame
  EXPECT_EQ(write_u32(0x1800, 1, 0x00000605), abort_code::kValueRange);  // restricted (SDO)
  EXPECT_EQ(write_u32(0x1800, 1, 0x00000701), abort_code::kValueRange);  // restricted (NMT EC)
  EXPECT_EQ(write_u32(0x1800, 1, 0x80000605), 0u);  // not valid: any id may be parked
}

TEST(canopen_pdo_building, RefusesBadDefaults) {
  ObjectDictionary od = drive_objects();
  PdoConfig c;
  c.mapping = {pdo_map_entry(0x1017, 0, 16)};
  EXPECT_THROW(Tpdo(od, c), std::invalid_argument);
  ObjectDictionary od2 = drive_objects();
  c.mapping = {pdo_map_entry(0x606C, 0, 32), pdo_map_entry(0x2005, 0, 32),
               pdo_map_entry(0x6041, 0, 16)};
  EXPECT_THROW(Tpdo(od2, c), std::invalid_argument);
  ObjectDictionary od3 = drive_objects();
  PdoConfig five;
  five.number = 5;  // no predefined COB-ID
  EXPECT_THROW(Rpdo(od3, five), std::invalid_argument);
  five.cob_id = 0x210;
  five.transmission_type = 0;
  EXPECT_THROW(Rpdo(od3, five), std::invalid_argument);
}

TEST_F(canopen_pdo, CyclicPathsDoNotAllocate) {
  ObjectDictionary sync_od = drive_objects();
  Rpdo sync_rpdo(sync_od, rpdo1_config(1));
  const can::Frame in = frame(0x201, {0x0F, 0x00, 0xF4, 0x01});
  const can::Frame short_in = frame(0x201, {0x0F});
  can::Frame out;
  int sent = 0;
  test::AllocationGuard guard;
  for (int k = 0; k < 100; ++k) {
    // The mapping changed now and then (its count, by the device's own code): resolved again.
    if (k % 10 == 0) (void)od.set<std::uint8_t>(0x1A00, 0, k % 20 == 0 ? 2 : 3);
    sent += tpdo.on_sync(out) ? 1 : 0;
    sent += tpdo.pack(out) == PdoStatus::kOk ? 1 : 0;
    (void)rpdo.on_frame(in);
    (void)rpdo.on_frame(short_in);
    (void)rpdo.unpack(in);
    (void)sync_rpdo.on_frame(in);
    (void)sync_rpdo.on_sync();
  }
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_EQ(sent, 200);
  EXPECT_EQ(rpdo.length_errors(), 100u);
}

}  // namespace
}  // namespace wtsim::canopen
