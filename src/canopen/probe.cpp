#include "wtsim/canopen/probe.hpp"

#include <algorithm>
#include <cstdio>
#include <initializer_list>
#include <stdexcept>

#include "wtsim/canopen/hex.hpp"
#include "wtsim/canopen/object_dictionary.hpp"

namespace wtsim::canopen {
namespace {

constexpr std::uint8_t kMaxMappingEntries = 64;  // CiA 301: mapping sub0 is 0..64

bool is_mapping(std::uint16_t index) {
  return (index >= 0x1600 && index <= 0x1603) || (index >= 0x1A00 && index <= 0x1A03);
}

std::string object_text(std::uint16_t index, std::uint8_t sub) {
  char b[16];
  std::snprintf(b, sizeof b, "%04X:%02X", index, sub);
  return b;
}

}  // namespace

const char* to_string(ProbeOutcome o) noexcept {
  switch (o) {
    case ProbeOutcome::kNotAsked:
      return "not asked";
    case ProbeOutcome::kValue:
      return "value";
    case ProbeOutcome::kAborted:
      return "aborted";
    case ProbeOutcome::kTimedOut:
      return "timed out";
  }
  return "?";
}

std::uint32_t ProbeRead::value() const noexcept {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < data.size() && i < 4; ++i) v |= std::uint32_t{data[i]} << (8 * i);
  return v;
}

std::string ProbeRead::text() const {
  const auto end = std::find(data.begin(), data.end(), std::uint8_t{0});
  return {data.begin(), end};
}

std::string ProbeRead::describe(std::int64_t timeout_ns) const {
  std::string what = object_text(index, subindex);
  switch (outcome) {
    case ProbeOutcome::kNotAsked:
      return what + " not asked";
    case ProbeOutcome::kValue:
      return what + " = " +
             hex(value(), 2 * static_cast<int>(std::min<std::size_t>(data.size(), 4)));
    case ProbeOutcome::kAborted:
      return what + (aborted_by_client ? " aborted by the probe: " : " aborted by the drive: ") +
             hex(abort_code, 8) + " (" + abort_text(abort_code) + ")";
    case ProbeOutcome::kTimedOut:
      return what + " no answer within " + std::to_string(timeout_ns / 1'000'000) + " ms";
  }
  return what;
}

const ProbeRead* ProbeResult::find(std::uint16_t index, std::uint8_t subindex) const noexcept {
  for (const ProbeRead& r : reads) {
    if (r.index == index && r.subindex == subindex) return &r;
  }
  return nullptr;
}

Probe::Probe(const ProbeConfig& c) : c_(c), sdo_(SdoClient::Config{c.node, c.sdo_timeout_ns, 256}) {
  if (c.node < 1 || c.node > 127) throw std::invalid_argument("probe: node id outside 1..127");
  if (c.sdo_timeout_ns <= 0) throw std::invalid_argument("probe: the SDO timeout must be > 0");
  result_.node = c.node;
  result_.sdo_timeout_ns = c.sdo_timeout_ns;
  add(0x1000, 0);
  for (std::uint8_t s = 1; s <= 4; ++s) add(0x1018, s);
  add(0x1008, 0);
  for (const std::uint16_t i :
       std::initializer_list<std::uint16_t>{0x6502, 0x6076, 0x60A9, 0x6072, 0x1017})
    add(i, 0);
  add(0x1016, 1);
  add(0x60C2, 1);
  add(0x60C2, 2);
  for (const std::uint16_t i :
       std::initializer_list<std::uint16_t>{0x6007, 0x605A, 0x6071, 0x606C, 0x6077})
    add(i, 0);
  for (const std::uint16_t comm : std::initializer_list<std::uint16_t>{0x1400, 0x1800}) {
    for (std::uint16_t n = 0; n < 4; ++n) {
      add(static_cast<std::uint16_t>(comm + n), 1);
      add(static_cast<std::uint16_t>(comm + n), 2);
      add(static_cast<std::uint16_t>(comm + 0x200 + n), 0);  // 0x1600.. / 0x1A00..
    }
  }
}

void Probe::add(std::uint16_t index, std::uint8_t subindex) {
  ProbeRead r;
  r.index = index;
  r.subindex = subindex;
  result_.reads.push_back(r);
}

void Probe::start(std::int64_t now_ns) {
  if (started_) return;
  started_ = true;
  if (c_.enter_preoperational) {
    can::Frame nmt;
    nmt.id = 0x000;
    nmt.len = 2;
    nmt.data[0] = 0x80;  // enter pre-operational
    nmt.data[1] = c_.node;
    out_.push_back(nmt);
  }
  current_ = 0;
  next(now_ns);
}

void Probe::next(std::int64_t now_ns) {
  if (current_ >= result_.reads.size()) {
    done_ = true;
    deadline_ns_ = 0;
    return;
  }
  const ProbeRead& r = result_.reads[current_];
  can::Frame req;
  if (!sdo_.start_upload(r.index, r.subindex, now_ns, req)) {
    // Cannot happen (one transfer at a time, each finished before the next): end cleanly.
    error_ = "probe: internal error: SDO upload " + object_text(r.index, r.subindex) +
             " could not be started";
    done_ = true;
    return;
  }
  out_.push_back(req);
  deadline_ns_ = now_ns + c_.sdo_timeout_ns;
}

void Probe::finish_read(std::int64_t now_ns) {
  ProbeRead& r = result_.reads[current_];
  switch (sdo_.state()) {
    case SdoClient::State::kDone: {
      r.outcome = ProbeOutcome::kValue;
      const std::span<const std::uint8_t> d = sdo_.data();
      r.data.assign(d.begin(), d.end());
      break;
    }
    case SdoClient::State::kTimedOut:
      r.outcome = ProbeOutcome::kTimedOut;
      r.abort_code = sdo_.abort_code();
      break;
    default:
      r.outcome = ProbeOutcome::kAborted;
      r.abort_code = sdo_.abort_code();
      break;
  }
  if (r.outcome == ProbeOutcome::kTimedOut && !result_.answered) {
    char b[160];
    std::snprintf(b, sizeof b,
                  "node %u does not answer: no SDO answer on 0x%03X to the upload of %s within "
                  "%lld ms",
                  static_cast<unsigned>(c_.node), static_cast<unsigned>(response_id()),
                  object_text(r.index, r.subindex).c_str(),
                  static_cast<long long>(c_.sdo_timeout_ns / 1'000'000));
    error_ = b;
    done_ = true;
    deadline_ns_ = 0;
    return;
  }
  // A mapping's count known: its entries are read next.
  if (is_mapping(r.index) && r.subindex == 0 && r.outcome == ProbeOutcome::kValue) {
    const auto n = std::min<std::uint32_t>(r.value(), kMaxMappingEntries);
    std::vector<ProbeRead> entries;
    for (std::uint32_t s = 1; s <= n; ++s) {
      ProbeRead e;
      e.index = r.index;
      e.subindex = static_cast<std::uint8_t>(s);
      entries.push_back(e);
    }
    result_.reads.insert(result_.reads.begin() + static_cast<std::ptrdiff_t>(current_) + 1,
                         entries.begin(), entries.end());
  }
  ++current_;
  next(now_ns);
}

void Probe::on_frame(const can::Frame& f, std::int64_t now_ns) {
  if (!started_ || done_ || f.id != response_id() || f.len != 8) return;
  const ProbeRead& r = result_.reads[current_];
  const std::uint8_t scs = f.data[0] >> 5;
  // An initiate answer or an abort names its object: one about another object (a late answer
  // to a request that timed out) is not this transfer's and is dropped.
  if (scs == 2 || scs == 4) {
    const auto index = static_cast<std::uint16_t>(f.data[1] | (f.data[2] << 8));
    if (index != r.index || f.data[3] != r.subindex) return;
  }
  result_.answered = true;
  can::Frame next_frame;
  if (sdo_.on_frame(f, now_ns, next_frame)) out_.push_back(next_frame);
  if (sdo_.busy()) {
    deadline_ns_ = now_ns + c_.sdo_timeout_ns;
    return;
  }
  if (sdo_.state() == SdoClient::State::kAborted && scs != 4) {
    result_.reads[current_].aborted_by_client = true;  // a protocol error of the drive's
  }
  finish_read(now_ns);
}

void Probe::poll(std::int64_t now_ns) {
  if (!started_ || done_) return;
  can::Frame abort_frame;
  if (sdo_.poll(now_ns, abort_frame)) {
    out_.push_back(abort_frame);
    finish_read(now_ns);
  }
}

bool Probe::pop_frame(can::Frame& out) {
  if (out_.empty()) return false;
  out = out_.front();
  out_.pop_front();
  return true;
}

}  // namespace wtsim::canopen
