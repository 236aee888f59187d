// The SDO server against the byte sequences of CiA 301 §7.2.4.3, written out by hand; the client
// against hand-written server frames; and the two against each other.
#include "../support/frames.hpp"
#include "wtsim/canopen/sdo.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "common.hpp"
#include "wtsim/canopen/pdo.hpp"

namespace wtsim::canopen {
namespace {

using test::Bytes;
using test::bytes;
using test::frame;

using Bytes = std::vector<std::uint8_t>;
using test::kMs;

using test::spec;

// A "save" signature check on 0x1010 (CiA 301 §7.5.2.13): anything else cannot be stored.
std::uint32_t store_signature(void*, const ObjectDictionary&, const WriteRequest& w) noexcept {
  return w.as_u32() == 0x65766173u ? abort_code::kNone : abort_code::kCannotStore;
}

// A parameter writable only in pre-operational.
std::uint32_t pre_operational_only(void* ctx, const ObjectDictionary&,
                                   const WriteRequest&) noexcept {
  return *static_cast<bool*>(ctx) ? abort_code::kNone : abort_code::kDeviceState;
}

ObjectDictionary make_dictionary() {
  ObjectDictionary od(1);
  add_identity_objects(od, {0x00020192, 0x0000ABCD, 0x1, 0x2, 0x3, "wtsim drive emulator"});
  od.add_var(0x1017, spec("Producer heartbeat time", DataType::kUnsigned16, Access::kRw));
  od.add_object(0x1010, ObjectType::kArray, "Store parameters");
  EntrySpec save = spec("Save all parameters", DataType::kUnsigned32, Access::kRw, 1);
  save.subindex = 1;
  od.add_entry(0x1010, save);
  od.add_var(0x2000, spec("Write-only", DataType::kUnsigned32, Access::kWo));
  EntrySpec lim = spec("Limited", DataType::kInteger16, Access::kRw);
  lim.low_limit = -1000;
  lim.high_limit = 1000;
  od.add_var(0x2001, lim);
  EntrySpec text = spec("Text", DataType::kVisibleString, Access::kRw);
  text.capacity = 32;
  od.add_var(0x2002, text);
  od.add_var(0x2003, spec("Pre-op parameter", DataType::kUnsigned8, Access::kRw));
  od.add_var(0x2004, spec("Flag", DataType::kBoolean, Access::kRw));
  EntrySpec u32 = spec("Mappable u32", DataType::kUnsigned32, Access::kRw);
  u32.pdo_mappable = true;
  od.add_var(0x2005, u32);
  EntrySpec sw = spec("Statusword", DataType::kUnsigned16, Access::kRo);
  sw.pdo_mappable = true;
  od.add_var(0x6041, sw);
  EntrySpec vel = spec("Velocity actual value", DataType::kInteger32, Access::kRo);
  vel.pdo_mappable = true;
  od.add_var(0x606C, vel);
  return od;
}

class SdoFixture : public ::testing::Test {
 protected:
  SdoFixture() : od(make_dictionary()), tpdo(od, tpdo_config()), server(od, 200 * kMs) {
    od.set_write_hook(0x1010, 1, WriteHook{&store_signature, nullptr});
    od.set_write_hook(0x2003, 0, WriteHook{&pre_operational_only, &pre_operational});
  }
  static PdoConfig tpdo_config() {
    PdoConfig c;
    c.number = 1;
    c.mapping = {pdo_map_entry(0x6041, 0, 16)};
    return c;
  }
  // The server's answer to one request (from 0x601), checked to come on 0x581.
  std::optional<Bytes> ask(const Bytes& request, std::int64_t now_ns = 0) {
    can::Frame out;
    if (!server.on_frame(frame(0x601, request), now_ns, out)) return std::nullopt;
    EXPECT_EQ(out.id, 0x581u);
    EXPECT_EQ(out.len, 8);
    return bytes(out);
  }

  bool pre_operational = true;
  ObjectDictionary od;
  Tpdo tpdo;
  SdoServer server;
};
// Suite names carry "canopen" so that ctest -R canopen finds them.
using canopen_sdo_server = SdoFixture;

// ---- server: the standard's byte sequences ----

TEST_F(canopen_sdo_server, ExpeditedDownloadOfU16To1017) {
  EXPECT_EQ(ask({0x2B, 0x17, 0x10, 0x00, 0xE8, 0x03, 0x00, 0x00}),
            (Bytes{0x60, 0x17, 0x10, 0x00, 0x00, 0x00, 0x00, 0x00}));
  EXPECT_EQ(od.value<std::uint16_t>(0x1017, 0), 1000);
}

// CiA 301: an SDO frame has 8 data bytes. A shorter one, or a length beyond classical CAN's 8
// (found by fuzz_canopen), is not an SDO request: no answer, nothing changes.
TEST_F(canopen_sdo_server, AFrameOfAnyLengthButEightIsNoRequest) {
  for (std::uint8_t len : {0, 7, 9, 15}) {
    can::Frame f = frame(0x601, {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0});
    f.len = len;
    can::Frame out;
    EXPECT_FALSE(server.on_frame(f, 0, out)) << int{len};
  }
}

TEST_F(canopen_sdo_server, ExpeditedDownloadWithoutSizeTakesTheObjectsSize) {
  EXPECT_EQ(ask({0x22, 0x17, 0x10, 0x00, 0xD0, 0x07, 0x00, 0x00}),
            (Bytes{0x60, 0x17, 0x10, 0x00, 0x00, 0x00, 0x00, 0x00}));
  EXPECT_EQ(od.value<std::uint16_t>(0x1017, 0), 2000);
}

TEST_F(canopen_sdo_server, ExpeditedUploadsOfFourTwoAndOneBytes) {
  EXPECT_EQ(ask({0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes{0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}));
  od.set<std::uint16_t>(0x1017, 0, 0x1234);
  EXPECT_EQ(ask({0x40, 0x17, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4B, 0x17, 0x10, 0x00, 0x34, 0x12, 0x00, 0x00}));
  EXPECT_EQ(ask({0x40, 0x18, 0x10, 0x00, 0, 0, 0, 0}),  // 0x1018 sub0 = 4
            (Bytes{0x4F, 0x18, 0x10, 0x00, 0x04, 0x00, 0x00, 0x00}));
  EXPECT_EQ(ask({0x40, 0x18, 0x10, 0x01, 0, 0, 0, 0}),
            (Bytes{0x43, 0x18, 0x10, 0x01, 0xCD, 0xAB, 0x00, 0x00}));
}

TEST_F(canopen_sdo_server, SegmentedUploadOfTheDeviceName) {
  // "wtsim drive emulator": 20 bytes; initiate response 41 with the size, then 7 + 7 + 6 bytes
  // with the toggle 0, 1, 0; the last segment has c = 1 and n = 1 unused byte: 0x03.
  EXPECT_EQ(ask({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes{0x41, 0x08, 0x10, 0x00, 0x14, 0x00, 0x00, 0x00}));
  EXPECT_EQ(ask({0x60, 0, 0, 0, 0, 0, 0, 0}), (Bytes{0x00, 'w', 't', 's', 'i', 'm', ' ', 'd'}));
  EXPECT_EQ(ask({0x70, 0, 0, 0, 0, 0, 0, 0}), (Bytes{0x10, 'r', 'i', 'v', 'e', ' ', 'e', 'm'}));
  EXPECT_EQ(ask({0x60, 0, 0, 0, 0, 0, 0, 0}), (Bytes{0x03, 'u', 'l', 'a', 't', 'o', 'r', 0x00}));
  EXPECT_FALSE(server.busy());
}

TEST_F(canopen_sdo_server, SegmentedUploadOfAnEmptyString) {
  EXPECT_EQ(ask({0x40, 0x02, 0x20, 0x00, 0, 0, 0, 0}),
            (Bytes{0x41, 0x02, 0x20, 0x00, 0x00, 0x00, 0x00, 0x00}));
  EXPECT_EQ(ask({0x60, 0, 0, 0, 0, 0, 0, 0}), (Bytes{0x0F, 0, 0, 0, 0, 0, 0, 0}));  // n=7, c=1
}

TEST_F(canopen_sdo_server, SegmentedDownloadOfAString) {
  // "Hello, CANopen!": 15 bytes = 7 + 7 + 1; the last segment: t = 0, n = 6, c = 1 -> 0x0D.
  EXPECT_EQ(ask({0x21, 0x02, 0x20, 0x00, 0x0F, 0x00, 0x00, 0x00}),
            (Bytes{0x60, 0x02, 0x20, 0x00, 0x00, 0x00, 0x00, 0x00}));
  EXPECT_EQ(ask({0x00, 'H', 'e', 'l', 'l', 'o', ',', ' '}), (Bytes{0x20, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(od.get_string(0x2002, 0), "");  // stored only when complete
  EXPECT_EQ(ask({0x10, 'C', 'A', 'N', 'o', 'p', 'e', 'n'}), (Bytes{0x30, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(ask({0x0D, '!', 0, 0, 0, 0, 0, 0}), (Bytes{0x20, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(od.get_string(0x2002, 0), "Hello, CANopen!");
  EXPECT_FALSE(server.busy());
}

// ---- server: each abort code on the access that raises it ----

TEST_F(canopen_sdo_server, AbortToggleBitNotAlternated) {
  ASSERT_TRUE(ask({0x21, 0x02, 0x20, 0x00, 0x0F, 0x00, 0x00, 0x00}));
  EXPECT_EQ(ask({0x10, 'H', 'e', 'l', 'l', 'o', ',', ' '}),  // first segment with t = 1
            (Bytes{0x80, 0x02, 0x20, 0x00, 0x00, 0x00, 0x03, 0x05}));
  EXPECT_FALSE(server.busy());
  ASSERT_TRUE(ask({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0}));
  ASSERT_TRUE(ask({0x60, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(ask({0x60, 0, 0, 0, 0, 0, 0, 0}),  // t = 0 twice
            (Bytes{0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x03, 0x05}));
}

TEST_F(canopen_sdo_server, AbortCommandSpecifierNotValid) {
  // Block download (ccs 6) and block upload (ccs 5) are not supported.
  EXPECT_EQ(ask({0xC6, 0x08, 0x10, 0x00, 0x14, 0, 0, 0}),
            (Bytes{0x80, 0x08, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05}));
  EXPECT_EQ(ask({0xA0, 0x08, 0x10, 0x00, 0x7F, 0, 0, 0}),
            (Bytes{0x80, 0x08, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05}));
  EXPECT_EQ(ask({0xE0, 0x08, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes{0x80, 0x08, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05}));
  // A segment with no transfer in progress.
  const auto r = ask({0x60, 0, 0, 0, 0, 0, 0, 0});
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)[0], 0x80);
  EXPECT_EQ(Bytes(r->begin() + 4, r->end()), (Bytes{0x01, 0x00, 0x04, 0x05}));
}

TEST_F(canopen_sdo_server, AbortReadOfAWriteOnlyObject) {
  EXPECT_EQ(ask({0x40, 0x00, 0x20, 0x00, 0, 0, 0, 0}),
            (Bytes{0x80, 0x00, 0x20, 0x00, 0x01, 0x00, 0x01, 0x06}));
}

TEST_F(canopen_sdo_server, AbortWriteToAReadOnlyObject) {
  EXPECT_EQ(ask({0x23, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}),
            (Bytes{0x80, 0x00, 0x10, 0x00, 0x02, 0x00, 0x01, 0x06}));
  // const (0x1008): refused before any segment.
  EXPECT_EQ(ask({0x21, 0x08, 0x10, 0x00, 0x05, 0x00, 0x00, 0x00}),
            (Bytes{0x80, 0x08, 0x10, 0x00, 0x02, 0x00, 0x01, 0x06}));
}

TEST_F(canopen_sdo_server, AbortObjectDoesNotExistAndSubindexDoesNotExist) {
  EXPECT_EQ(ask({0x40, 0x55, 0x55, 0x00, 0, 0, 0, 0}),
            (Bytes{0x80, 0x55, 0x55, 0x00, 0x00, 0x00, 0x02, 0x06}));
  EXPECT_EQ(ask({0x40, 0x18, 0x10, 0x07, 0, 0, 0, 0}),
            (Bytes{0x80, 0x18, 0x10, 0x07, 0x11, 0x00, 0x09, 0x06}));
  EXPECT_EQ(ask({0x2F, 0x18, 0x10, 0x07, 0x01, 0, 0, 0}),
            (Bytes{0x80, 0x18, 0x10, 0x07, 0x11, 0x00, 0x09, 0x06}));
}

TEST_F(canopen_sdo_server, AbortDataTypeLengthDoesNotMatchTooHighTooLow) {
  // Expedited: 4 bytes to a u16 (too high), 1 byte (too low).
  EXPECT_EQ(ask({0x23, 0x17, 0x10, 0x00, 0xE8, 0x03, 0x00, 0x00}),
            (Bytes{0x80, 0x17, 0x10, 0x00, 0x12, 0x00, 0x07, 0x06}));
  EXPECT_EQ(ask({0x2F, 0x17, 0x10, 0x00, 0xE8, 0x00, 0x00, 0x00}),
            (Bytes{0x80, 0x17, 0x10, 0x00, 0x13, 0x00, 0x07, 0x06}));
  // Segmented initiate: 40 bytes for a 32-byte string.
  EXPECT_EQ(ask({0x21, 0x02, 0x20, 0x00, 0x28, 0x00, 0x00, 0x00}),
            (Bytes{0x80, 0x02, 0x20, 0x00, 0x12, 0x00, 0x07, 0x06}));
  // Segments that do not add up to the size indicated: more, then fewer.
  ASSERT_TRUE(ask({0x21, 0x02, 0x20, 0x00, 0x03, 0x00, 0x00, 0x00}));
  EXPECT_EQ(ask({0x01, 'a', 'b', 'c', 'd', 'e', 'f', 'g'}),
            (Bytes{0x80, 0x02, 0x20, 0x00, 0x10, 0x00, 0x07, 0x06}));
  ASSERT_TRUE(ask({0x21, 0x02, 0x20, 0x00, 0x0A, 0x00, 0x00, 0x00}));
  EXPECT_EQ(ask({0x09, 'a', 'b', 'c', 0, 0, 0, 0}),  // n = 4, c = 1: 3 bytes of 10
            (Bytes{0x80, 0x02, 0x20, 0x00, 0x10, 0x00, 0x07, 0x06}));
  EXPECT_EQ(od.get_string(0x2002, 0), "");
}

TEST_F(canopen_sdo_server, AbortValueRangeExceededTooHighTooLow) {
  EXPECT_EQ(ask({0x2B, 0x01, 0x20, 0x00, 0xE9, 0x03, 0, 0}),  // 1001 > 1000
            (Bytes{0x80, 0x01, 0x20, 0x00, 0x31, 0x00, 0x09, 0x06}));
  EXPECT_EQ(ask({0x2B, 0x01, 0x20, 0x00, 0x17, 0xFC, 0, 0}),  // -1001 < -1000
            (Bytes{0x80, 0x01, 0x20, 0x00, 0x32, 0x00, 0x09, 0x06}));
  EXPECT_EQ(ask({0x2F, 0x04, 0x20, 0x00, 0x02, 0, 0, 0}),  // BOOLEAN 2
            (Bytes{0x80, 0x04, 0x20, 0x00, 0x30, 0x00, 0x09, 0x06}));
  EXPECT_EQ(ask({0x2F, 0x00, 0x18, 0x02, 0x00, 0, 0, 0}),  // transmission type 0
            (Bytes{0x80, 0x00, 0x18, 0x02, 0x30, 0x00, 0x09, 0x06}));
}

TEST_F(canopen_sdo_server, AbortCannotBeMappedAndExceedsPdoLength) {
  // TPDO1 not valid, mapping count 0 (the remapping sequence), then a non-mappable 0x1017.
  ASSERT_EQ(ask({0x23, 0x00, 0x18, 0x01, 0x81, 0x01, 0x00, 0x80})->at(0), 0x60);
  ASSERT_EQ(ask({0x2F, 0x00, 0x1A, 0x00, 0x00, 0, 0, 0})->at(0), 0x60);
  EXPECT_EQ(ask({0x23, 0x00, 0x1A, 0x01, 0x10, 0x00, 0x17, 0x10}),
            (Bytes{0x80, 0x00, 0x1A, 0x01, 0x41, 0x00, 0x04, 0x06}));
  // 32 + 32 + 16 bits = 80 > 64.
  ASSERT_EQ(ask({0x23, 0x00, 0x1A, 0x01, 0x20, 0x00, 0x6C, 0x60})->at(0), 0x60);
  ASSERT_EQ(ask({0x23, 0x00, 0x1A, 0x02, 0x20, 0x00, 0x05, 0x20})->at(0), 0x60);
  ASSERT_EQ(ask({0x23, 0x00, 0x1A, 0x03, 0x10, 0x00, 0x41, 0x60})->at(0), 0x60);
  EXPECT_EQ(ask({0x2F, 0x00, 0x1A, 0x00, 0x03, 0, 0, 0}),
            (Bytes{0x80, 0x00, 0x1A, 0x00, 0x42, 0x00, 0x04, 0x06}));
}

TEST_F(canopen_sdo_server, AbortCannotBeStored) {
  EXPECT_EQ(ask({0x23, 0x10, 0x10, 0x01, 0x78, 0x56, 0x34, 0x12}),
            (Bytes{0x80, 0x10, 0x10, 0x01, 0x20, 0x00, 0x00, 0x08}));
  EXPECT_EQ(ask({0x23, 0x10, 0x10, 0x01, 's', 'a', 'v', 'e'}),
            (Bytes{0x60, 0x10, 0x10, 0x01, 0, 0, 0, 0}));
}

TEST_F(canopen_sdo_server, AbortNotAllowedInThePresentDeviceState) {
  pre_operational = false;
  EXPECT_EQ(ask({0x2F, 0x03, 0x20, 0x00, 0x05, 0, 0, 0}),
            (Bytes{0x80, 0x03, 0x20, 0x00, 0x22, 0x00, 0x00, 0x08}));
  EXPECT_EQ(od.value<std::uint8_t>(0x2003, 0), 0);
  pre_operational = true;
  EXPECT_EQ(ask({0x2F, 0x03, 0x20, 0x00, 0x05, 0, 0, 0}),
            (Bytes{0x60, 0x03, 0x20, 0x00, 0, 0, 0, 0}));
  EXPECT_EQ(od.value<std::uint8_t>(0x2003, 0), 5);
}

// ---- server: what it ignores, aborts and timeouts ----

TEST_F(canopen_sdo_server, ServerIgnoresOtherIdsShortFramesAndAClientAbort) {
  can::Frame out;
  EXPECT_FALSE(server.on_frame(frame(0x602, {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0}), 0, out));
  EXPECT_FALSE(server.on_frame(frame(0x601, {0x40, 0x00, 0x10, 0x00}), 0, out));
  ASSERT_TRUE(ask({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0}));
  EXPECT_TRUE(server.busy());
  EXPECT_FALSE(ask({0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05}));  // never answered
  EXPECT_FALSE(server.busy());
}

TEST_F(canopen_sdo_server, ServerAbortsAStalledSegmentedTransfer) {
  ASSERT_TRUE(ask({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0}, 0));
  ASSERT_TRUE(ask({0x60, 0, 0, 0, 0, 0, 0, 0}, 100 * kMs));
  can::Frame out;
  EXPECT_FALSE(server.poll(299 * kMs, out));  // 200 ms after the last segment
  ASSERT_TRUE(server.poll(300 * kMs, out));
  EXPECT_EQ(out.id, 0x581u);
  EXPECT_EQ(bytes(out), (Bytes{0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05}));
  EXPECT_FALSE(server.busy());
  EXPECT_FALSE(server.poll(400 * kMs, out));
}

TEST_F(canopen_sdo_server, ExpeditedRequestsDoNotAllocate) {
  const can::Frame down = frame(0x601, {0x2B, 0x17, 0x10, 0x00, 0xE8, 0x03, 0x00, 0x00});
  const can::Frame up = frame(0x601, {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0});
  const can::Frame bad = frame(0x601, {0x40, 0x55, 0x55, 0x00, 0, 0, 0, 0});
  can::Frame out;
  int answered = 0;
  test::AllocationGuard guard;
  for (int i = 0; i < 100; ++i) {
    answered += server.on_frame(down, i, out) ? 1 : 0;
    answered += server.on_frame(up, i, out) ? 1 : 0;
    answered += server.on_frame(bad, i, out) ? 1 : 0;
  }
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_EQ(answered, 300);
}

// ---- client against hand-written server frames ----

SdoClient::Config client_config(std::int64_t timeout_ns = 100 * kMs) {
  SdoClient::Config c;
  c.server_node = 1;
  c.timeout_ns = timeout_ns;
  c.capacity = 64;
  return c;
}

TEST(canopen_sdo_client, ExpeditedDownloadAndUpload) {
  SdoClient client(client_config());
  can::Frame req, next;
  ASSERT_TRUE(client.start_download_value<std::uint16_t>(0x1017, 0, 1000, 0, req));
  EXPECT_EQ(req.id, 0x601u);
  EXPECT_EQ(bytes(req), (Bytes{0x2B, 0x17, 0x10, 0x00, 0xE8, 0x03, 0x00, 0x00}));
  EXPECT_FALSE(client.start_upload(0x1000, 0, 0, req));  // busy
  EXPECT_FALSE(client.on_frame(frame(0x581, {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0}), 1, next));
  EXPECT_EQ(client.state(), SdoClient::State::kDone);

  ASSERT_TRUE(client.start_upload(0x1000, 0, 2, req));
  EXPECT_EQ(bytes(req), (Bytes{0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0}));
  EXPECT_FALSE(client.on_frame(frame(0x582, {0x43, 0x00, 0x10, 0x00, 1, 2, 3, 4}), 3, next));
  EXPECT_TRUE(client.busy());  // another node's answer is not ours
  EXPECT_FALSE(
      client.on_frame(frame(0x581, {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}), 3, next));
  std::uint32_t v = 0;
  ASSERT_TRUE(client.value(v));
  EXPECT_EQ(v, 0x00020192u);
  std::uint8_t b1 = 0;
  ASSERT_TRUE(client.start_upload(0x1001, 0, 4, req));
  EXPECT_FALSE(client.on_frame(frame(0x581, {0x4F, 0x01, 0x10, 0x00, 0x80, 0, 0, 0}), 5, next));
  ASSERT_TRUE(client.value(b1));
  EXPECT_EQ(b1, 0x80);
}

TEST(canopen_sdo_client, SegmentedUpload) {
  SdoClient client(client_config());
  can::Frame req, next;
  ASSERT_TRUE(client.start_upload(0x1008, 0, 0, req));
  ASSERT_TRUE(client.on_frame(frame(0x581, {0x41, 0x08, 0x10, 0x00, 0x0A, 0, 0, 0}), 1, next));
  EXPECT_EQ(bytes(next), (Bytes{0x60, 0, 0, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(client.on_frame(frame(0x581, {0x00, '0', '1', '2', '3', '4', '5', '6'}), 2, next));
  EXPECT_EQ(bytes(next), (Bytes{0x70, 0, 0, 0, 0, 0, 0, 0}));
  // t = 1, n = 4, c = 1: three bytes.
  EXPECT_FALSE(client.on_frame(frame(0x581, {0x19, '7', '8', '9', 0, 0, 0, 0}), 3, next));
  ASSERT_EQ(client.state(), SdoClient::State::kDone);
  EXPECT_EQ(std::string(client.data().begin(), client.data().end()), "0123456789");
}

TEST(canopen_sdo_client, SegmentedDownload) {
  SdoClient client(client_config());
  can::Frame req, next;
  const std::string s = "0123456789";
  ASSERT_TRUE(client.start_download(
      0x2002, 0, {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()}, 0, req));
  EXPECT_EQ(bytes(req), (Bytes{0x21, 0x02, 0x20, 0x00, 0x0A, 0x00, 0x00, 0x00}));
  ASSERT_TRUE(client.on_frame(frame(0x581, {0x60, 0x02, 0x20, 0x00, 0, 0, 0, 0}), 1, next));
  EXPECT_EQ(bytes(next), (Bytes{0x00, '0', '1', '2', '3', '4', '5', '6'}));
  ASSERT_TRUE(client.on_frame(frame(0x581, {0x20, 0, 0, 0, 0, 0, 0, 0}), 2, next));
  EXPECT_EQ(bytes(next), (Bytes{0x19, '7', '8', '9', 0, 0, 0, 0}));  // t=1, n=4, c=1
  EXPECT_FALSE(client.on_frame(frame(0x581, {0x30, 0, 0, 0, 0, 0, 0, 0}), 3, next));
  EXPECT_EQ(client.state(), SdoClient::State::kDone);
}

TEST(canopen_sdo_client, ServerAbortEndsTheTransferWithItsCode) {
  SdoClient client(client_config());
  can::Frame req, next;
  ASSERT_TRUE(client.start_download_value<std::uint32_t>(0x1000, 0, 5, 0, req));
  EXPECT_FALSE(
      client.on_frame(frame(0x581, {0x80, 0x00, 0x10, 0x00, 0x02, 0x00, 0x01, 0x06}), 1, next));
  EXPECT_EQ(client.state(), SdoClient::State::kAborted);
  EXPECT_EQ(client.abort_code(), 0x06010002u);
}

TEST(canopen_sdo_client, ToggleErrorIsAbortedByTheClient) {
  SdoClient client(client_config());
  can::Frame req, next;
  ASSERT_TRUE(client.start_upload(0x1008, 0, 0, req));
  ASSERT_TRUE(client.on_frame(frame(0x581, {0x41, 0x08, 0x10, 0x00, 0x0A, 0, 0, 0}), 1, next));
  ASSERT_TRUE(client.on_frame(frame(0x581, {0x10, '0', '1', '2', '3', '4', '5', '6'}), 2, next));
  EXPECT_EQ(next.id, 0x601u);
  EXPECT_EQ(bytes(next), (Bytes{0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x03, 0x05}));
  EXPECT_EQ(client.state(), SdoClient::State::kAborted);
  EXPECT_EQ(client.abort_code(), abort_code::kToggleBit);
}

TEST(canopen_sdo_client, UnexpectedCommandOrObjectIsAborted) {
  SdoClient client(client_config());
  can::Frame req, next;
  ASSERT_TRUE(client.start_upload(0x1000, 0, 0, req));
  ASSERT_TRUE(client.on_frame(frame(0x581, {0x60, 0x00, 0x10, 0x00, 0, 0, 0, 0}), 1, next));
  EXPECT_EQ(bytes(next), (Bytes{0x80, 0x00, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05}));
  ASSERT_TRUE(client.start_upload(0x1000, 0, 2, req));
  ASSERT_TRUE(client.on_frame(frame(0x581, {0x43, 0x01, 0x10, 0x00, 1, 0, 0, 0}), 3, next));
  EXPECT_EQ(client.abort_code(), abort_code::kGeneral);
}

TEST(canopen_sdo_client, TimeoutFromInjectedTimeIsConfigurable) {
  SdoClient client(client_config(100 * kMs));
  can::Frame req, out;
  ASSERT_TRUE(client.start_upload(0x1008, 0, 1000 * kMs, req));
  EXPECT_FALSE(client.poll(1099 * kMs, out));
  ASSERT_TRUE(
      client.on_frame(frame(0x581, {0x41, 0x08, 0x10, 0x00, 0x0A, 0, 0, 0}), 1050 * kMs, out));
  EXPECT_FALSE(client.poll(1149 * kMs, out));  // the deadline moved with the response
  ASSERT_TRUE(client.poll(1150 * kMs, out));
  EXPECT_EQ(out.id, 0x601u);
  EXPECT_EQ(bytes(out), (Bytes{0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05}));
  EXPECT_EQ(client.state(), SdoClient::State::kTimedOut);
  EXPECT_EQ(client.abort_code(), abort_code::kTimeout);
  EXPECT_FALSE(client.poll(2000 * kMs, out));

  client.set_timeout_ns(10 * kMs);
  ASSERT_TRUE(client.start_upload(0x1000, 0, 0, req));
  EXPECT_FALSE(client.poll(9 * kMs, out));
  EXPECT_TRUE(client.poll(10 * kMs, out));
}

// ---- client against server ----

// Runs the transfer the client has started to its end, frame by frame.
void run(SdoClient& client, SdoServer& server, can::Frame request) {
  for (int i = 0; i < 100; ++i) {
    can::Frame response;
    if (!server.on_frame(request, i, response)) return;
    if (!client.on_frame(response, i, request)) return;
  }
  FAIL() << "transfer did not end";
}

TEST_F(canopen_sdo_server, ClientAgainstServerExpeditedBothWays) {
  SdoClient client(client_config());
  can::Frame req;
  ASSERT_TRUE(client.start_download_value<std::int16_t>(0x2001, 0, -321, 0, req));
  run(client, server, req);
  ASSERT_EQ(client.state(), SdoClient::State::kDone);
  EXPECT_EQ(od.value<std::int16_t>(0x2001, 0), -321);
  ASSERT_TRUE(client.start_upload(0x2001, 0, 0, req));
  run(client, server, req);
  std::int16_t v = 0;
  ASSERT_TRUE(client.value(v));
  EXPECT_EQ(v, -321);
  ASSERT_TRUE(client.start_download_value<std::int16_t>(0x2001, 0, 2000, 0, req));
  run(client, server, req);
  EXPECT_EQ(client.state(), SdoClient::State::kAborted);
  EXPECT_EQ(client.abort_code(), abort_code::kValueHigh);
}

TEST_F(canopen_sdo_server, ClientAgainstServerSegmentedBothWays) {
  SdoClient client(client_config());
  can::Frame req;
  for (const std::string s : {"", "12345", "fourteen bytes", "a string of 31 bytes, no more!!"}) {
    ASSERT_TRUE(client.start_download(
        0x2002, 0, {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()}, 0, req));
    run(client, server, req);
    ASSERT_EQ(client.state(), SdoClient::State::kDone) << s;
    EXPECT_EQ(od.get_string(0x2002, 0), s);
    ASSERT_TRUE(client.start_upload(0x2002, 0, 0, req));
    run(client, server, req);
    ASSERT_EQ(client.state(), SdoClient::State::kDone) << s;
    EXPECT_EQ(std::string(client.data().begin(), client.data().end()), s);
  }
  ASSERT_TRUE(client.start_upload(0x1008, 0, 0, req));
  run(client, server, req);
  EXPECT_EQ(std::string(client.data().begin(), client.data().end()), "wtsim drive emulator");
}

}  // namespace
}  // namespace wtsim::canopen
