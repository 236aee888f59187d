#include "wtsim/canopen/sdo.hpp"

#include <algorithm>
#include <stdexcept>

namespace wtsim::canopen {

namespace {

// Command specifiers, the top three bits of the command byte (CiA 301 §7.2.4.3).
enum Ccs : std::uint8_t {  // client -> server
  kCcsDownloadSegment = 0,
  kCcsInitiateDownload = 1,
  kCcsInitiateUpload = 2,
  kCcsUploadSegment = 3,
  kCcsAbort = 4,
};
enum Scs : std::uint8_t {  // server -> client
  kScsUploadSegment = 0,
  kScsDownloadSegment = 1,
  kScsInitiateUpload = 2,
  kScsInitiateDownload = 3,
  kScsAbort = 4,
};

constexpr std::uint8_t kBitExpedited = 0x02;  // e
constexpr std::uint8_t kBitSize = 0x01;       // s (initiate) / c (segment)
constexpr std::uint8_t kBitToggle = 0x10;     // t

std::uint16_t mux_index(const can::Frame& f) noexcept {
  return static_cast<std::uint16_t>(f.data[1] | (f.data[2] << 8));
}

std::uint32_t le32(const std::uint8_t* p) noexcept {
  return std::uint32_t{p[0]} | std::uint32_t{p[1]} << 8 | std::uint32_t{p[2]} << 16 |
         std::uint32_t{p[3]} << 24;
}

void put_le32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

// A frame of 8 bytes: command byte, index, subindex, 4 data bytes (zero).
can::Frame initiate_frame(std::uint32_t id, std::uint8_t cmd, std::uint16_t index,
                          std::uint8_t sub) noexcept {
  can::Frame f;
  f.id = id;
  f.len = 8;
  f.data[0] = cmd;
  f.data[1] = static_cast<std::uint8_t>(index);
  f.data[2] = static_cast<std::uint8_t>(index >> 8);
  f.data[3] = sub;
  return f;
}

can::Frame segment_frame(std::uint32_t id, std::uint8_t cmd) noexcept {
  can::Frame f;
  f.id = id;
  f.len = 8;
  f.data[0] = cmd;
  return f;
}

}  // namespace

can::Frame sdo_abort_frame(std::uint32_t cob_id, std::uint16_t index, std::uint8_t sub,
                           std::uint32_t code) noexcept {
  can::Frame f = initiate_frame(cob_id, 0x80, index, sub);
  put_le32(&f.data[4], code);
  return f;
}

// ---------------------------------------------------------------------------------------------
// Server

SdoServer::SdoServer(ObjectDictionary& od, std::int64_t timeout_ns)
    : od_(od), timeout_ns_(timeout_ns), buffer_(std::max<std::size_t>(od.max_entry_size(), 8)) {
  if (timeout_ns <= 0) throw std::invalid_argument("SDO server timeout must be positive");
}

can::Frame SdoServer::abort(std::uint16_t index, std::uint8_t sub, std::uint32_t code) noexcept {
  phase_ = Phase::kIdle;
  return sdo_abort_frame(response_id(), index, sub, code);
}

bool SdoServer::on_frame(const can::Frame& f, std::int64_t now_ns, can::Frame& out) noexcept {
  if (f.id != request_id() || f.len != 8) return false;  // SDO frames are 8 bytes
  switch (f.data[0] >> 5) {
    case kCcsInitiateDownload:
      return initiate_download(f, now_ns, out);
    case kCcsDownloadSegment:
      return download_segment(f, now_ns, out);
    case kCcsInitiateUpload:
      return initiate_upload(f, now_ns, out);
    case kCcsUploadSegment:
      return upload_segment(f, now_ns, out);
    case kCcsAbort:
      // An abort is never confirmed: the transfer simply ends.
      phase_ = Phase::kIdle;
      return false;
    default:
      // 5 (block upload), 6 (block download), 7: not supported here.
      out = abort(mux_index(f), f.data[3], abort_code::kCommandSpecifier);
      return true;
  }
}

bool SdoServer::initiate_download(const can::Frame& f, std::int64_t now_ns,
                                  can::Frame& out) noexcept {
  phase_ = Phase::kIdle;  // a new initiate replaces an unfinished transfer
  const std::uint16_t index = mux_index(f);
  const std::uint8_t sub = f.data[3];
  const std::uint8_t cmd = f.data[0];
  const EntryInfo* e = od_.find(index, sub);
  if (!e) {
    out = abort(index, sub, od_.check_exists(index, sub));
    return true;
  }
  if (!writable(e->spec.access)) {
    out = abort(index, sub, abort_code::kWriteReadOnly);
    return true;
  }
  const std::size_t fixed = fixed_size(e->spec.type);
  if (cmd & kBitExpedited) {
    // Expedited: s = 1 gives n, the bytes of d that hold no data; s = 0 leaves the size
    // unspecified: the object's own size (at most 4).
    const std::size_t len = (cmd & kBitSize) ? 4u - ((cmd >> 2) & 0x3u) : (fixed != 0 ? fixed : 4u);
    const std::uint32_t code = od_.sdo_write(index, sub, {&f.data[4], len});
    if (code != abort_code::kNone) {
      out = abort(index, sub, code);
      return true;
    }
    out = initiate_frame(response_id(), kScsInitiateDownload << 5, index, sub);
    return true;
  }
  // Segmented: s = 1 gives the size in d; check it against the object before any segment.
  size_indicated_ = (cmd & kBitSize) != 0;
  size_ = size_indicated_ ? le32(&f.data[4]) : 0;
  if (size_indicated_) {
    if (fixed != 0 && size_ != fixed) {
      out = abort(index, sub,
                  size_ > fixed ? abort_code::kTypeLengthHigh : abort_code::kTypeLengthLow);
      return true;
    }
    if (size_ > od_.capacity(index, sub)) {
      out = abort(index, sub, abort_code::kTypeLengthHigh);
      return true;
    }
  }
  phase_ = Phase::kDownload;
  index_ = index;
  sub_ = sub;
  toggle_ = false;
  pos_ = 0;
  deadline_ns_ = now_ns + timeout_ns_;
  out = initiate_frame(response_id(), kScsInitiateDownload << 5, index, sub);
  return true;
}

bool SdoServer::download_segment(const can::Frame& f, std::int64_t now_ns,
                                 can::Frame& out) noexcept {
  if (phase_ != Phase::kDownload) {
    out = abort(index_, sub_, abort_code::kCommandSpecifier);
    return true;
  }
  const std::uint8_t cmd = f.data[0];
  if (((cmd & kBitToggle) != 0) != toggle_) {
    out = abort(index_, sub_, abort_code::kToggleBit);
    return true;
  }
  const std::size_t len = 7u - ((cmd >> 1) & 0x7u);
  if (size_indicated_ && pos_ + len > size_) {
    out = abort(index_, sub_, abort_code::kTypeLength);  // more data than the size indicated
    return true;
  }
  if (pos_ + len > od_.capacity(index_, sub_)) {
    out = abort(index_, sub_, abort_code::kTypeLengthHigh);
    return true;
  }
  std::copy_n(&f.data[1], len, buffer_.begin() + static_cast<std::ptrdiff_t>(pos_));
  pos_ += len;
  if (cmd & kBitSize) {  // c: the last segment; store all of it now, or nothing
    if (size_indicated_ && pos_ != size_) {
      out = abort(index_, sub_, abort_code::kTypeLength);
      return true;
    }
    const std::uint32_t code = od_.sdo_write(index_, sub_, {buffer_.data(), pos_});
    if (code != abort_code::kNone) {
      out = abort(index_, sub_, code);
      return true;
    }
    phase_ = Phase::kIdle;
  } else {
    deadline_ns_ = now_ns + timeout_ns_;
  }
  out = segment_frame(response_id(),
                      static_cast<std::uint8_t>(kScsDownloadSegment << 5 | (cmd & kBitToggle)));
  toggle_ = !toggle_;
  return true;
}

bool SdoServer::initiate_upload(const can::Frame& f, std::int64_t now_ns,
                                can::Frame& out) noexcept {
  phase_ = Phase::kIdle;
  const std::uint16_t index = mux_index(f);
  const std::uint8_t sub = f.data[3];
  std::size_t size = 0;
  const std::uint32_t code = od_.sdo_read(index, sub, buffer_, size);
  if (code != abort_code::kNone) {
    out = abort(index, sub, code);
    return true;
  }
  if (size >= 1 && size <= 4) {
    // Expedited, size indicated: 010 0 nn 1 1 with n = 4 - size.
    out = initiate_frame(response_id(),
                         static_cast<std::uint8_t>(kScsInitiateUpload << 5 | (4u - size) << 2 |
                                                   kBitExpedited | kBitSize),
                         index, sub);
    std::copy_n(buffer_.begin(), size, &out.data[4]);
    return true;
  }
  // Segmented, size indicated (also for an empty value: one segment with n = 7).
  out = initiate_frame(response_id(), kScsInitiateUpload << 5 | kBitSize, index, sub);
  put_le32(&out.data[4], static_cast<std::uint32_t>(size));
  phase_ = Phase::kUpload;
  index_ = index;
  sub_ = sub;
  toggle_ = false;
  size_ = size;
  pos_ = 0;
  deadline_ns_ = now_ns + timeout_ns_;
  return true;
}

bool SdoServer::upload_segment(const can::Frame& f, std::int64_t now_ns, can::Frame& out) noexcept {
  if (phase_ != Phase::kUpload) {
    out = abort(index_, sub_, abort_code::kCommandSpecifier);
    return true;
  }
  const std::uint8_t cmd = f.data[0];
  if (((cmd & kBitToggle) != 0) != toggle_) {
    out = abort(index_, sub_, abort_code::kToggleBit);
    return true;
  }
  const std::size_t len = std::min<std::size_t>(7, size_ - pos_);
  const bool last = pos_ + len == size_;
  // 000 t nnn c: the same toggle as the request, n = 7 - len bytes without data.
  out = segment_frame(response_id(),
                      static_cast<std::uint8_t>(kScsUploadSegment << 5 | (cmd & kBitToggle) |
                                                (7u - len) << 1 | (last ? kBitSize : 0u)));
  std::copy_n(buffer_.begin() + static_cast<std::ptrdiff_t>(pos_), len, &out.data[1]);
  pos_ += len;
  toggle_ = !toggle_;
  if (last)
    phase_ = Phase::kIdle;
  else
    deadline_ns_ = now_ns + timeout_ns_;
  return true;
}

bool SdoServer::poll(std::int64_t now_ns, can::Frame& out) noexcept {
  if (phase_ == Phase::kIdle || now_ns < deadline_ns_) return false;
  out = abort(index_, sub_, abort_code::kTimeout);
  return true;
}

// ---------------------------------------------------------------------------------------------
// Client

SdoClient::SdoClient(const Config& c) : c_(c), buffer_(c.capacity) {
  if (c.server_node < 1 || c.server_node > 127)
    throw std::invalid_argument("SDO client: server node id outside 1..127");
  if (c.timeout_ns <= 0) throw std::invalid_argument("SDO client timeout must be positive");
}

bool SdoClient::start_upload(std::uint16_t index, std::uint8_t sub, std::int64_t now_ns,
                             can::Frame& request) noexcept {
  if (state_ == State::kBusy) return false;
  state_ = State::kBusy;
  phase_ = Phase::kUploadInitiate;
  index_ = index;
  sub_ = sub;
  size_ = 0;
  abort_code_ = 0;
  deadline_ns_ = now_ns + c_.timeout_ns;
  request = initiate_frame(request_id(), kCcsInitiateUpload << 5, index, sub);
  return true;
}

bool SdoClient::start_download(std::uint16_t index, std::uint8_t sub,
                               std::span<const std::uint8_t> data, std::int64_t now_ns,
                               can::Frame& request) noexcept {
  if (state_ == State::kBusy || data.size() > buffer_.size()) return false;
  state_ = State::kBusy;
  phase_ = Phase::kDownloadInitiate;
  index_ = index;
  sub_ = sub;
  std::copy(data.begin(), data.end(), buffer_.begin());
  size_ = data.size();
  pos_ = 0;
  abort_code_ = 0;
  deadline_ns_ = now_ns + c_.timeout_ns;
  expedited_ = size_ >= 1 && size_ <= 4;
  if (expedited_) {
    // 001 0 nn 1 1: n = 4 - size bytes of d hold no data.
    request =
        initiate_frame(request_id(),
                       static_cast<std::uint8_t>(kCcsInitiateDownload << 5 | (4u - size_) << 2 |
                                                 kBitExpedited | kBitSize),
                       index, sub);
    std::copy_n(buffer_.begin(), size_, &request.data[4]);
  } else {
    request = initiate_frame(request_id(), kCcsInitiateDownload << 5 | kBitSize, index, sub);
    put_le32(&request.data[4], static_cast<std::uint32_t>(size_));
  }
  return true;
}

bool SdoClient::fail(std::uint32_t code, can::Frame& out) noexcept {
  state_ = State::kAborted;
  abort_code_ = code;
  out = sdo_abort_frame(request_id(), index_, sub_, code);
  return true;
}

void SdoClient::next_download_segment(can::Frame& out) noexcept {
  const std::size_t len = std::min<std::size_t>(7, size_ - pos_);
  last_sent_ = pos_ + len == size_;
  out = segment_frame(request_id(), static_cast<std::uint8_t>(
                                        kCcsDownloadSegment << 5 | (toggle_ ? kBitToggle : 0u) |
                                        (7u - len) << 1 | (last_sent_ ? kBitSize : 0u)));
  std::copy_n(buffer_.begin() + static_cast<std::ptrdiff_t>(pos_), len, &out.data[1]);
  pos_ += len;
}

bool SdoClient::on_frame(const can::Frame& f, std::int64_t now_ns, can::Frame& next) noexcept {
  if (state_ != State::kBusy || f.id != response_id() || f.len != 8) return false;
  const std::uint8_t cmd = f.data[0];
  const std::uint8_t scs = cmd >> 5;
  if (scs == kScsAbort) {
    state_ = State::kAborted;
    abort_code_ = le32(&f.data[4]);
    return false;
  }
  const bool initiate = phase_ == Phase::kUploadInitiate || phase_ == Phase::kDownloadInitiate;
  if (initiate && (mux_index(f) != index_ || f.data[3] != sub_))
    return fail(abort_code::kGeneral, next);  // an answer about another object
  deadline_ns_ = now_ns + c_.timeout_ns;
  switch (phase_) {
    case Phase::kUploadInitiate: {
      if (scs != kScsInitiateUpload) return fail(abort_code::kCommandSpecifier, next);
      if (cmd & kBitExpedited) {
        const std::size_t len = (cmd & kBitSize) ? 4u - ((cmd >> 2) & 0x3u) : 4u;
        if (len > buffer_.size()) return fail(abort_code::kOutOfMemory, next);
        std::copy_n(&f.data[4], len, buffer_.begin());
        size_ = len;
        state_ = State::kDone;
        return false;
      }
      size_indicated_ = (cmd & kBitSize) != 0;
      indicated_ = size_indicated_ ? le32(&f.data[4]) : 0;
      if (indicated_ > buffer_.size()) return fail(abort_code::kOutOfMemory, next);
      phase_ = Phase::kUploadSegment;
      toggle_ = false;
      next = segment_frame(request_id(), kCcsUploadSegment << 5);
      return true;
    }
    case Phase::kUploadSegment: {
      if (scs != kScsUploadSegment) return fail(abort_code::kCommandSpecifier, next);
      if (((cmd & kBitToggle) != 0) != toggle_) return fail(abort_code::kToggleBit, next);
      const std::size_t len = 7u - ((cmd >> 1) & 0x7u);
      if (size_ + len > buffer_.size()) return fail(abort_code::kOutOfMemory, next);
      if (size_indicated_ && size_ + len > indicated_) return fail(abort_code::kTypeLength, next);
      std::copy_n(&f.data[1], len, buffer_.begin() + static_cast<std::ptrdiff_t>(size_));
      size_ += len;
      if (cmd & kBitSize) {
        if (size_indicated_ && size_ != indicated_) return fail(abort_code::kTypeLength, next);
        state_ = State::kDone;
        return false;
      }
      toggle_ = !toggle_;
      next = segment_frame(request_id(), static_cast<std::uint8_t>(kCcsUploadSegment << 5 |
                                                                   (toggle_ ? kBitToggle : 0u)));
      return true;
    }
    case Phase::kDownloadInitiate: {
      if (scs != kScsInitiateDownload) return fail(abort_code::kCommandSpecifier, next);
      if (expedited_) {
        state_ = State::kDone;
        return false;
      }
      phase_ = Phase::kDownloadSegment;
      toggle_ = false;
      next_download_segment(next);
      return true;
    }
    case Phase::kDownloadSegment: {
      if (scs != kScsDownloadSegment) return fail(abort_code::kCommandSpecifier, next);
      if (((cmd & kBitToggle) != 0) != toggle_) return fail(abort_code::kToggleBit, next);
      if (last_sent_) {
        state_ = State::kDone;
        return false;
      }
      toggle_ = !toggle_;
      next_download_segment(next);
      return true;
    }
  }
  return false;
}

bool SdoClient::poll(std::int64_t now_ns, can::Frame& out) noexcept {
  if (state_ != State::kBusy || now_ns < deadline_ns_) return false;
  fail(abort_code::kTimeout, out);
  state_ = State::kTimedOut;
  return true;
}

bool SdoClient::abort(std::uint32_t code, can::Frame& out) noexcept {
  if (state_ != State::kBusy) return false;
  return fail(code, out);
}

}  // namespace wtsim::canopen
