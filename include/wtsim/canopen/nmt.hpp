#pragma once
// CiA 301 network management (NMT): the command codec and the slave's state machine.
//
//   NMT command  COB-ID 0x000  len 2  [0] command specifier cs  [1] node id (0 = all nodes)
//                cs 0x01 start remote node, 0x02 stop remote node, 0x80 enter pre-operational,
//                   0x81 reset node, 0x82 reset communication
//   boot-up      COB-ID 0x700 + id  len 1  [0] 0x00
//
// The slave's state diagram (CiA 301, NMT state machine):
//
//   power on ─▶ Initialisation ──(initialisation done, boot-up sent)──▶ Pre-operational
//   Pre-operational ──start──▶ Operational ──enter pre-op──▶ Pre-operational
//   Pre-operational, Operational ──stop──▶ Stopped ──start / enter pre-op──▶ Op / Pre-op
//   any state ──reset node──▶ Initialisation (reset application, then communication)
//   any state ──reset communication──▶ Initialisation (reset communication)
//
// A command for the state the node is already in changes nothing. Initialisation is a real
// state here: on power on and on a reset the owner reloads its dictionary values (the action
// says which part), then calls finish_initialisation(), which yields the boot-up frame.
//
// Services per state (CiA 301, "NMT states and communication objects"):
//
//   service           initialisation  pre-operational  operational  stopped
//   NMT                     –               x               x          x
//   heartbeat               – (boot-up)     x               x          x
//   SDO, SYNC, EMCY         –               x               x          –
//   PDO                     –               –               x          –
//
// Everything here is pure (no clock, no bus) and real-time safe after construction.

#include <cstdint>
#include <optional>

#include "wtsim/can/frame.hpp"
#include "wtsim/canopen/frame_error.hpp"

namespace wtsim::canopen {

inline constexpr std::uint32_t kNmtCobId = 0x000;
inline constexpr std::uint32_t kBootUpCobIdBase = 0x700;  // boot-up and heartbeat: 0x700 + id

// The NMT state, valued as the heartbeat / boot-up byte reports it (0x00 is the boot-up, sent on
// leaving Initialisation).
enum class NmtState : std::uint8_t {
  kInitialisation = 0x00,
  kStopped = 0x04,
  kOperational = 0x05,
  kPreOperational = 0x7F,
};
constexpr const char* to_string(NmtState s) noexcept {
  switch (s) {
    case NmtState::kInitialisation:
      return "initialisation";
    case NmtState::kStopped:
      return "stopped";
    case NmtState::kOperational:
      return "operational";
    case NmtState::kPreOperational:
      return "pre-operational";
  }
  return "?";
}

enum class NmtCommand : std::uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kEnterPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};

struct NmtMessage {
  NmtCommand command = NmtCommand::kStart;
  std::uint8_t node = 0;  // 0: all nodes
};

// Real-time safe. The command frame; nullopt when node > 127.
std::optional<can::Frame> encode_nmt(NmtCommand command, std::uint8_t node) noexcept;

struct NmtDecoded {
  FrameError error = FrameError::kNone;  // anything but kNone: rejected, not to be acted on
  NmtMessage message;
};
// Real-time safe. Checks COB-ID 0x000, length 2, a known command specifier and node 0..127.
NmtDecoded decode_nmt(const can::Frame& f) noexcept;

enum class NmtService : std::uint8_t { kNmt, kHeartbeat, kSdo, kSync, kEmcy, kPdo };
// Real-time safe. Whether a node in state s may use (send or take) service x: the table above.
constexpr bool nmt_allows(NmtState s, NmtService x) noexcept {
  switch (s) {
    case NmtState::kInitialisation:
      return false;
    case NmtState::kPreOperational:
      return x != NmtService::kPdo;
    case NmtState::kOperational:
      return true;
    case NmtState::kStopped:
      return x == NmtService::kNmt || x == NmtService::kHeartbeat;
  }
  return false;
}

// What the owner has to do after a command, before it calls finish_initialisation().
enum class NmtAction : std::uint8_t {
  kNone,
  // Reset node: set the whole dictionary (manufacturer and profile area 0x2000..0x9FFF, then the
  // communication area 0x1000..0x1FFF) to its power-on values.
  kResetApplication,
  // Reset communication: set the communication area 0x1000..0x1FFF to its power-on values.
  kResetCommunication,
};

struct NmtResult {
  FrameError error = FrameError::kNone;  // malformed: rejected, nothing changed
  bool addressed = false;                // the command was for this node (its id or 0)
  bool ignored = false;  // addressed, but the node is initialising and takes no command
  NmtAction action = NmtAction::kNone;
  NmtState state = NmtState::kInitialisation;  // the state after the command
};

class NmtSlave {
 public:
  // Setup: throws std::invalid_argument unless 1 <= node_id <= 127. The node starts in
  // Initialisation (power on): the owner loads its dictionary, then calls finish_initialisation().
  explicit NmtSlave(std::uint8_t node_id);

  // Real-time safe. Initialisation is finished: the node enters Pre-operational and `boot_up` is
  // the boot-up frame to send (0x700 + id, [0x00]). Returns false, and changes nothing, when the
  // node is not in Initialisation.
  bool finish_initialisation(can::Frame& boot_up) noexcept;

  // Real-time safe. A frame received on COB-ID 0x000: decoded, then applied as on_command().
  NmtResult on_frame(const can::Frame& f) noexcept;
  // Real-time safe. Applies a well-formed command when it is addressed to this node.
  NmtResult on_command(const NmtMessage& m) noexcept;

  NmtState state() const noexcept { return state_; }
  std::uint8_t node_id() const noexcept { return node_id_; }
  // Real-time safe. nmt_allows(state(), x).
  bool allows(NmtService x) const noexcept { return nmt_allows(state_, x); }

 private:
  std::uint8_t node_id_;
  NmtState state_ = NmtState::kInitialisation;
};

}  // namespace wtsim::canopen
