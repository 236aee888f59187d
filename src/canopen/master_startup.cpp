// canopen::Master, the start-up: the plan of each node's SDO transfers (Master::Node), and the
// transfers one at a time up to NMT start.

#include <span>

#include "master_internal.hpp"
#include "wtsim/canopen/master.hpp"

namespace wtsim::canopen {

using master_detail::entry_bits;
using master_detail::entry_index;
using master_detail::velocity_unit_object;

// ---- the plan ----

Master::Node::Node(const NodePlan& p, bool speed_node)
    : plan(p), sdo(SdoClient::Config{p.node_id, p.timeouts.sdo_ns, 16}) {
  status.node_id = p.node_id;
  auto upload = [&](StartupStep step, std::uint16_t index, std::uint8_t sub, std::uint32_t v,
                    SdoOp::Check check) {
    SdoOp o;
    o.upload = true;
    o.step = step;
    o.index = index;
    o.subindex = sub;
    o.size = 4;
    o.value = v;
    o.check = check;
    ops.push_back(o);
  };
  auto download = [&](std::uint16_t index, std::uint8_t sub, std::uint8_t size, std::uint32_t v) {
    SdoOp o;
    o.step = StartupStep::kConfigure;
    o.index = index;
    o.subindex = sub;
    o.size = size;
    o.value = v;
    ops.push_back(o);
  };
  upload(StartupStep::kDeviceType, 0x1000, 0, p.device_profile, SdoOp::Check::kLow16);
  if (p.identity) {
    upload(StartupStep::kIdentity, 0x1018, 1, p.identity->vendor_id, SdoOp::Check::kEqual);
    upload(StartupStep::kIdentity, 0x1018, 2, p.identity->product_code, SdoOp::Check::kEqual);
  }
  if (p.verify_rated_torque) {
    upload(StartupStep::kRatedTorque, 0x6076, 0, p.units.rated_torque_mnm(), SdoOp::Check::kEqual);
  }
  if (p.verify_velocity_unit) {
    upload(StartupStep::kVelocityUnit, 0x60A9, 0, velocity_unit_object(p.units.velocity_unit_rpm),
           SdoOp::Check::kEqual);
  }
  if (p.commanded) download(0x6060, 0, 1, static_cast<std::uint8_t>(kModeCst));  // else: its own
  const std::span<const std::uint32_t> rmap =
      p.pdo_mapping.configure ? std::span<const std::uint32_t>(p.pdo_mapping.rpdo1)
                              : std::span<const std::uint32_t>(kDefaultRpdo1Mapping);
  const std::span<const std::uint32_t> tmap =
      p.pdo_mapping.configure ? std::span<const std::uint32_t>(p.pdo_mapping.tpdo1)
                              : std::span<const std::uint32_t>(kDefaultTpdo1Mapping);
  if (p.pdo_mapping.configure) {
    // CiA 301 §7.5.2.36: not valid, (transmission type), sub0 = 0, entries, sub0 = n, valid.
    auto remap = [&](std::uint16_t comm, std::uint16_t map, std::uint32_t cob,
                     std::span<const std::uint32_t> entries) {
      download(comm, 1, 4, cob | kPdoNotValid);
      download(comm, 2, 1, 1);
      download(map, 0, 1, 0);
      for (std::size_t k = 0; k < entries.size(); ++k)
        download(map, static_cast<std::uint8_t>(k + 1), 4, entries[k]);
      download(map, 0, 1, static_cast<std::uint8_t>(entries.size()));
      download(comm, 1, 4, cob);
    };
    remap(0x1400, 0x1600, 0x200u + p.node_id, rmap);
    remap(0x1800, 0x1A00, 0x180u + p.node_id, tmap);
  }
  download(0x1017, 0, 2, p.heartbeat_producer_ms);
  for (const SdoWrite& w : p.sdo_writes) download(w.index, w.subindex, w.size, w.value);
  if (speed_node) {
    // The speed phases: the drive's modes, and for CSV the target velocity in RPDO2 (after the
    // drive file's writes: a default layout that leaves RPDO2 not valid is the master's to set).
    upload(StartupStep::kSupportedModes, 0x6502, 0, 0, SdoOp::Check::kNone);
    ops.back().keep_modes = true;
    const std::size_t first = ops.size();
    const std::uint32_t cob = 0x300u + p.node_id;
    download(0x1401, 1, 4, cob | kPdoNotValid);
    download(0x1401, 2, 1, 1);
    download(0x1601, 0, 1, 0);
    download(0x1601, 1, 4, pdo_map_entry(0x60FF, 0, 32));
    download(0x1601, 0, 1, 1);
    download(0x1401, 1, 4, cob);
    for (std::size_t k = first; k < ops.size(); ++k) ops[k].csv_only = true;
  }

  std::uint8_t off = 0;
  for (const std::uint32_t e : rmap) {
    if (entry_index(e) == 0x6040) rpdo.controlword = static_cast<std::int8_t>(off);
    if (entry_index(e) == 0x6071) rpdo.target = static_cast<std::int8_t>(off);
    off = static_cast<std::uint8_t>(off + entry_bits(e) / 8);
  }
  rpdo.length = off;
  off = 0;
  for (const std::uint32_t e : tmap) {
    if (entry_index(e) == 0x6041) tpdo.statusword = static_cast<std::int8_t>(off);
    if (entry_index(e) == 0x606C) tpdo.velocity = static_cast<std::int8_t>(off);
    if (entry_index(e) == 0x6077) tpdo.torque = static_cast<std::int8_t>(off);
    off = static_cast<std::uint8_t>(off + entry_bits(e) / 8);
  }
  tpdo.length = off;
  feedback.has_torque = tpdo.torque >= 0;
}

// ---- the transfers ----

bool Master::start_transfer(Node& n, const SdoOp& o, std::int64_t now_ns) noexcept {
  can::Frame req;
  bool ok = false;
  if (o.upload) {
    ok = n.sdo.start_upload(o.index, o.subindex, now_ns, req);
  } else {
    std::uint8_t b[4];
    store_le_value(o.value, b);
    ok = n.sdo.start_download(o.index, o.subindex, std::span<const std::uint8_t>(b, o.size), now_ns,
                              req);
  }
  if (ok) push(req);
  return ok;
}

void Master::start_op(std::int64_t now_ns) noexcept {
  Node& n = nodes_[config_node_];
  start_transfer(n, n.ops[n.op], now_ns);
}

namespace {
// An upload's value of 1, 2 or 4 bytes (sign-extended when `sign`), as u32.
bool upload_value(const SdoClient& sdo, std::uint8_t size, std::uint32_t& v) noexcept {
  if (size == 1) {
    std::uint8_t b = 0;
    if (!sdo.value(b)) return false;
    v = b;
    return true;
  }
  if (size == 2) {
    std::uint16_t w = 0;
    if (!sdo.value(w)) return false;
    v = w;
    return true;
  }
  return sdo.value(v);
}
}  // namespace

bool Master::take_answer(Node& n, const SdoOp& o, const can::Frame& f, std::int64_t now_ns,
                         std::uint32_t& value) noexcept {
  can::Frame next;
  const bool send = n.sdo.on_frame(f, now_ns, next);
  if (send) push(next);
  switch (n.sdo.state()) {
    case SdoClient::State::kDone: {
      if (!o.upload) return true;
      if (!upload_value(n.sdo, o.size, value)) {
        MasterError e = sdo_error(n, o, MasterErrorKind::kSdoLength);
        e.expected = o.size;
        e.found = static_cast<std::uint32_t>(n.sdo.data().size());
        fail(e);
        return false;
      }
      const bool ok = o.check == SdoOp::Check::kLow16   ? (value & 0xFFFFu) == o.value
                      : o.check == SdoOp::Check::kEqual ? value == o.value
                                                        : true;
      if (!ok) {
        MasterError e = sdo_error(n, o, MasterErrorKind::kWrongValue);
        e.expected = o.value;
        e.found = value;
        fail(e);
      }
      return ok;
    }
    case SdoClient::State::kAborted: {
      MasterError e = sdo_error(n, o, MasterErrorKind::kSdoAbort);
      e.abort_code = n.sdo.abort_code();
      e.aborted_by_master = send;
      fail(e);
      return false;
    }
    default:
      return false;
  }
}

void Master::op_done(std::uint32_t value, std::int64_t now_ns) noexcept {
  Node& n = nodes_[config_node_];
  if (n.ops[n.op].keep_modes) supported_modes_ = value;
  const bool csv = (supported_modes_ & supported_mode_bit(kModeCsv)) != 0;
  while (++n.op < n.ops.size() && n.ops[n.op].csv_only && !csv) {
  }
  if (n.op < n.ops.size()) {
    start_op(now_ns);
    return;
  }
  // This node is configured: its heartbeat (0x1017 written) is watched from its next one.
  if (n.plan.heartbeat_consumer_ms > 0) {
    consumer_.set_entry(static_cast<std::uint8_t>(config_node_ + 1),
                        std::uint32_t{n.plan.node_id} << 16 | n.plan.heartbeat_consumer_ms);
  }
  if (++config_node_ < nodes_.size()) {
    start_op(now_ns);
    return;
  }
  // Every node configured: NMT start, each by its id; the cycle walks them up.
  for (Node& m : nodes_) {
    push(*encode_nmt(NmtCommand::kStart, m.plan.node_id));
    m.state_since_ns = now_ns;
  }
  started_ = true;
  enable_ns_ = now_ns;
  phase_ = MasterPhase::kEnabling;
}

void Master::on_sdo(Node& n, const can::Frame& f, std::int64_t now_ns) noexcept {
  if (phase_ == MasterPhase::kSpinningUp || phase_ == MasterPhase::kStopping) {
    on_seq_sdo(n, f, now_ns);
    return;
  }
  if (phase_ != MasterPhase::kConfiguring || &n != &nodes_[config_node_]) return;
  std::uint32_t v = 0;
  if (take_answer(n, n.ops[n.op], f, now_ns, v)) op_done(v, now_ns);
}

}  // namespace wtsim::canopen
