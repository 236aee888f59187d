#pragma once
// The controller's CANopen master for up to kMasterMaxNodes CiA 402 drives in cyclic synchronous
// torque (CST): NMT master, SDO client, SYNC producer, heartbeat producer and consumer, EMCY
// consumer, and the CiA 402 state machine walked from the TPDO statusword.
//
// Pure: time is passed in (int64 ns, any monotonic epoch); frames come in through on_frame() and
// go out through a fixed-capacity queue that the owner drains (pop_frame()) after every call.
// Construction validates the configuration (throws std::invalid_argument) and allocates; every
// other method is real-time safe: no allocation, no exception, no lock.
//
// Nodes are addressed by their index in MasterConfig::nodes (0..N-1), the order of the targets
// given to finish_cycle(); errors and events carry the node id.
//
// Start-up (start(), then on_frame() / poll() / the cycle calls until phase() is kReady):
//
//   1. kWaitBootUp    NMT reset communication, 000 [82 00] (or [82 id] per node), then each
//                     node's boot-up 0x700+id [00] within its boot_up timeout.
//   2. kConfiguring   node by node, one SDO at a time, each answer within the SDO timeout:
//                     upload 1000:00 (low 16 bits = the profile, 402), 1018:01 vendor id and
//                     1018:02 product code (when an identity is given), 6076:00 rated torque
//                     (when verify_rated_torque), 60A9:00 the velocity unit (when
//                     verify_velocity_unit); download 6060:00 = 10 (CST, i8; not to a
//                     monitored node); the PDO mapping when asked (per PDO: COB-ID with bit 31
//                     set, transmission type 1, mapping sub0 = 0, the entries, sub0 = n, COB-ID
//                     with bit 31 clear; the transmission type is written while the PDO is not
//                     valid, since some drives refuse communication parameters of a valid PDO);
//                     1017:00 = the heartbeat producer time; then the drive file's extra writes,
//                     in order. Each answer is checked (an abort, a timeout, a value or a length
//                     not as expected fails).
//                     The master's heartbeat consumer watches a node from its first heartbeat
//                     after its 0x1017 has been written.
//   3. NMT start      000 [01 id] for each node, then
//   4. kEnabling      the cycle runs (SYNC, TPDO1, RPDO1 every cycle, as real CST masters do:
//                     in CST the controlword travels in the RPDO and takes effect at the next
//                     SYNC) with target torque 0; the controlword is stepped once a cycle by
//                     Drive402Master from the node's last TPDO statusword (0x0006, 0x0007,
//                     0x000F), 0x0000 until a first statusword has arrived. Each 402 state must
//                     be left within the state-step timeout (a first TPDO within it too). A drive
//                     in Fault fails the start-up unless a fault reset was requested
//                     (request_fault_reset(), the controller's --reset-drive-fault): then the
//                     rising edge of bit 7 is sent and the walk goes on. (A monitored node gets
//                     no RPDO and needs only its first TPDO: see "Monitored nodes".)
//   5. kSpinningUp    (MasterConfig::speed.spin_up only; see "Speed phases") the drive motor
//                     from its measured speed to the run's start speed in its own speed loop,
//                     then back to CST with the target torque preset; the 0x6061 answer that
//                     confirms CST (10) is t = 0.
//   6. kReady         every commanded drive reports Operation enabled (and every monitored one
//                     has sent a TPDO1), and the spin-up is over: "ready to cycle". The targets
//                     are applied from the next finish_cycle() on.
//
// No torque other than 0 is ever sent before a drive reports Operation enabled: a node's RPDO
// carries the controller's target only when the phase was kReady when finish_cycle() began, the
// node's last statusword says Operation enabled without the fault bit, no recovery is under way
// and its heartbeat is not lost; otherwise 0.
//
// A failure (phase kFailed) stops the start-up; error() says which node, which step, which object
// (index:sub), and for an SDO the abort code (its text: abort_text()); describe() formats it.
// Before NMT start nothing more is sent. After NMT start the cycle goes on (while the owner runs
// it) with target torque 0 and controlword 0x0000 (disable voltage: the power stage off at once);
// begin_stop() then ends with NMT enter pre-operational as below.
//
// The cycle (real-time safe), every period from start() on:
//   begin_cycle(now)     supervision (timeouts, heartbeats), then SYNC (with a counter when
//                        sync_counter_overflow > 0) once NMT start has been sent;
//   on_frame(f, now)     each node's TPDO1 (statusword, velocity actual, torque actual) is kept
//                        and marked fresh for this cycle; heartbeats, EMCY, SDO answers;
//   finish_cycle(t, now) one RPDO1 per commanded node: controlword + target torque (‰ of the
//                        rated torque, clamped to ±max_torque_permille, the clamps counted).
// Before NMT start begin_cycle/finish_cycle send nothing but still supervise; poll(now) does the
// supervision alone and may be called at any rate in between.
//
// Supervision, as events (pop_event()) and in status(): heartbeat lost / back, node left
// operational, unexpected NMT state, boot-up (the node reset), EMCY (code, register; the last
// kEmcyHistory kept with a count), statusword fault bit set (kFault: the controller's protection
// latches it) and cleared, Operation enabled left without a fault.
//
// During kReady a drive that leaves Operation enabled is not re-enabled by the master: it is sent
// 0x0000 (disable voltage) until the owner asks for it with request_fault_reset(), which is
// "recover": the rising edge of bit 7 when the drive is in Fault, then the walk back up to
// Operation enabled (torque 0 until it is reached).
//
// Monitored nodes (NodePlan::commanded = false): a drive run by its own controller (the equipment
// under test: it selects the drive's mode, enables it and sets its torque), of which the master
// only reads the TPDO1 (statusword, velocity actual, torque actual). The master
//   - boots and checks it as any node (boot-up, 1000:00, 1018, 6076:00), writes its PDO mapping
//     (when asked), 1017:00 and the drive file's extra writes, but not 6060:00 (its own controller
//     selects its mode), and sends it NMT start;
//   - never sends it an RPDO1: no controlword, no target (its entry in finish_cycle()'s targets
//     is ignored; status().controlword and target_permille stay 0);
//   - in kEnabling waits for its first TPDO1 only (within the state-step timeout of NMT start,
//     kNoTpdo otherwise), not for any CiA 402 state: its controller may enable it at any time,
//     before or after kReady. Its 402 states time nothing out, and a Fault does not fail the
//     start-up (the kFault event reports it);
//   - supervises it as any node (heartbeat consumer, NMT state, boot-up, EMCY, the statusword
//     fault bit, Operation enabled left), and its feedback() is a commanded node's;
//   - does nothing on request_fault_reset() (false): nothing leaves a drive's fault but the owner
//     of that drive;
//   - does not walk it down at the stop (it counts as done) and sends it no NMT enter
//     pre-operational: its own controller is still running it, and taking it out of NMT
//     operational would fault it (a drive's reaction to a loss of communication). It is left
//     operational, untouched; from kStopped on there is no SYNC, so its synchronous TPDO1 stops.
// A configuration needs at least one commanded node.
//
// Speed phases (MasterConfig::speed, for one commanded node: the drive motor that turns the
// shaft). When either is asked for, that node's configuration ends (after the drive file's
// writes) with the upload of 6502:00 (supported drive modes) and, when it says CSV (bit 8), the
// mapping of RPDO2 (0x300 + id, transmission type 1) to 0x60FF:00/32 (target velocity) by the
// standard sequence. The mode used is CSV when bit 8 is
// set, else PV (bit 2), else none.
//   Spin-up: once every commanded drive is in Operation enabled (CST, torque 0), from the node's
//     measured speed ω0 (its last TPDO1) to target_radps:
//       CSV: 6060:00 = 9, 6061:00 uploaded and checked (= 9); 0x60FF in RPDO2 every cycle, from
//            ω0 (so that entering the mode is bumpless), once 6061 says 9 ramped at accel_radps2
//            to the target;
//       PV:  6083:00 and 6084:00 = accel_radps2, 60FF:00 = the target (0x606C units), 6060:00 =
//            3, 6061:00 checked (= 3): the drive's profile ramps;
//       none: refused (kNoSpeedMode, naming 6502:00) unless |ω0 - target| <= tolerance: then
//            kReady at once.
//     Then the shaft must stay within ±tolerance_radps of the target for hold_ns (the TPDO1 of
//     each cycle; CSV: with the ramp at its end); then the switch: the RPDO1 of the node carries
//     the owner's target (its entry in finish_cycle()'s targets: the preset, the compensated
//     loop's steady state) from this cycle on, which the drive ignores in a velocity mode, and
//     6060:00 = 10 is sent and 6061:00 checked (= 10); that answer is t = 0 (phase kReady).
//     Every other commanded node gets torque 0 throughout (the generator holds zero torque; a
//     monitored one runs on its own controller). A spin-up not over within
//       limit = 1.5 |target - ω0| / accel_radps2 + hold_ns + margin_ns
//     of its start fails (kSpeedTimeout); a commanded drive that leaves Operation enabled fails
//     it (kDriveFault, kLeftOperationEnabled); an SDO abort or timeout fails it. A failure
//     leaves every drive disabled (controlword 0x0000, torque 0).
//   Ramp stop (ramp_stop): begin_stop() with the node in Operation enabled (no fault, heartbeat
//     not lost), beyond ±tolerance_radps and with a speed mode: torque 0, the node back to its
//     speed loop (CSV: 6060:00 = 9, 0x60FF from its measured speed ramped to 0 at decel_radps2;
//     PV: 6083:00 and 6084:00 = decel_radps2, 60FF:00 = 0, 6060:00 = 3), until its speed has
//     stayed within ±tolerance_radps (CSV: with the ramp at 0) for hold_ns, as before the switch
//     (a speed loop overshoots past 0 as the ramp ends: the hold lets it settle); then the walk
//     down below, from the speed the report gives. A drive that leaves Operation enabled on its
//     own (its quick stop, a fault, the heartbeat it lost) keeps its own reaction: the walk down
//     goes on from there. Not at rest within 1.5 |ω| / decel_radps2 + hold_ns + margin_ns:
//     kSpeedTimeout (step kStop).
//   speed_report() gives the figures (mode, spin-up time, speed at t = 0, the holding torque
//   before the switch, the preset, the speed at the disable).
//
// Stop (begin_stop()): target torque 0 at once; each drive in Operation enabled keeps 0x000F for
// stop_zero_torque_cycles cycles (so that the zero target is actuated while the drive still
// controls), then 0x0007 (disable operation, transition 5) and 0x0006 (shutdown, 6) until its
// statusword says Ready to switch on: power stage off, the drive ready for the next start-up. A
// drive already torque-free (Switch on disabled, Fault, heartbeat lost, no TPDO) counts as done.
// When every drive is done: NMT enter pre-operational 000 [80 id] for each commanded node (not
// for a monitored one, see above), phase kStopped, and nothing more is sent but the master's own
// heartbeat (while the owner calls poll()). Each state must be left within the state-step timeout
// (else kFailed, step kStop). Before NMT start, begin_stop() just ends (an SDO transfer is
// aborted).

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "wtsim/can/frame.hpp"
#include "wtsim/canopen/drive402.hpp"
#include "wtsim/canopen/emcy.hpp"
#include "wtsim/canopen/heartbeat.hpp"
#include "wtsim/canopen/nmt.hpp"
#include "wtsim/canopen/pdo.hpp"
#include "wtsim/canopen/sdo.hpp"

namespace wtsim::canopen {

inline constexpr std::size_t kMasterMaxNodes = 4;
inline constexpr std::size_t kMaxSdoWrites = 32;
inline constexpr std::size_t kEmcyHistory = 8;

// The default PDO layout, as the master expects it of a drive left with its own mapping:
//   RPDO1 (0x200 + id): controlword 0x6040 u16, target torque 0x6071 i16            (4 bytes)
//   TPDO1 (0x180 + id): statusword 0x6041 u16, velocity actual 0x606C i32,
//                       torque actual 0x6077 i16                                     (8 bytes)
inline constexpr std::array<std::uint32_t, 2> kDefaultRpdo1Mapping = {pdo_map_entry(0x6040, 0, 16),
                                                                      pdo_map_entry(0x6071, 0, 16)};
inline constexpr std::array<std::uint32_t, 3> kDefaultTpdo1Mapping = {
    pdo_map_entry(0x6041, 0, 16), pdo_map_entry(0x606C, 0, 32), pdo_map_entry(0x6077, 0, 16)};

// Why a mapping cannot be used (nullptr: it can). RPDO1: 1..8 entries, whole bytes, at most 64
// bits, exactly 0x6040:00/16 and 0x6071:00/16 (the master has no value for anything else).
// TPDO1: 1..8 entries, whole bytes, at most 64 bits, with 0x6041:00/16 and 0x606C:00/32;
// 0x6077:00/16 is optional (torque actual then unknown), other objects are skipped. Real-time
// safe.
const char* rpdo1_mapping_problem(std::span<const std::uint32_t> entries) noexcept;
const char* tpdo1_mapping_problem(std::span<const std::uint32_t> entries) noexcept;

// One SDO download the drive needs (expedited: 1..4 bytes, the value little-endian; a negative
// value is given as its two's complement in `size` bytes).
struct SdoWrite {
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::uint8_t size = 4;
  std::uint32_t value = 0;
};

struct DriveIdentity {
  std::uint32_t vendor_id = 0;     // 0x1018:01
  std::uint32_t product_code = 0;  // 0x1018:02
};

struct PdoMappingPlan {
  // false: use the drive's default (nothing written; the layout kDefault*Mapping assumed);
  // true: write rpdo1 and tpdo1 by the remapping sequence.
  bool configure = false;
  std::vector<std::uint32_t> rpdo1;  // pdo_map_entry() values
  std::vector<std::uint32_t> tpdo1;
};

// The drive's units, for the controller's conversions. Real-time safe.
struct DriveUnits {
  double rated_torque_nm = 1.0;  // 0x6076 (mN·m) / 1000: the reference of every ‰ torque
  std::int16_t max_torque_permille = 1000;  // the targets are clamped to ±this
  double velocity_unit_rpm = 0.001;         // one 0x606C unit, in min⁻¹

  struct Permille {
    std::int16_t value = 0;
    bool clamped = false;  // beyond ±max_torque_permille (or not finite: 0)
  };
  // τ[‰] = round(1000 τ[N·m] / rated), clamped to ±max_torque_permille.
  Permille torque_permille(double torque_nm) const noexcept;
  // τ[N·m] = τ[‰] rated / 1000.
  double torque_nm(std::int32_t permille) const noexcept;
  // ω[rad/s] = v · velocity_unit_rpm · 2π/60.
  double velocity_radps(std::int32_t raw) const noexcept;
  // The inverse, rounded and clamped to the int32 range (the device side, tests).
  std::int32_t velocity_raw(double radps) const noexcept;
  // 0x6076 as the drive holds it: round(1000 rated), in mN·m.
  std::uint32_t rated_torque_mnm() const noexcept;
};

struct NodeTimeouts {
  std::int64_t boot_up_ns = 5'000'000'000;     // from the NMT reset to the boot-up
  std::int64_t sdo_ns = 500'000'000;           // each SDO request to its answer
  std::int64_t state_step_ns = 1'000'000'000;  // each CiA 402 state (and the first TPDO)
};

// What the master does with one drive.
struct NodePlan {
  std::uint8_t node_id = 1;
  std::uint16_t device_profile = 402;         // expected in the low 16 bits of 0x1000
  std::optional<DriveIdentity> identity;      // checked only when given
  std::uint16_t heartbeat_producer_ms = 100;  // written to the drive's 0x1017 (0: none)
  // The master's consumer time for this node (0: not monitored); above the producer time.
  std::uint16_t heartbeat_consumer_ms = 300;
  bool verify_rated_torque = false;  // upload 0x6076 and compare with units.rated_torque_mnm()
  // Upload 0x60A9 (SI unit velocity) and compare with 10^e min⁻¹ = units.velocity_unit_rpm
  // (CiA 402: prefix e in bits 24..31, 0xB4 revolution, 0x47 minute, 0x00): the unit must then be
  // a power of ten from 1e-6 to 1e3.
  bool verify_velocity_unit = false;
  // true: the master commands the drive (0x6060 = CST, the controlword and the target torque in
  // RPDO1). false: a monitored node, run by its own controller: the master configures its
  // communication and reads its TPDO1, nothing more (see "Monitored nodes" above); its TPDO1
  // must carry 0x6077 (torque actual value).
  bool commanded = true;
  std::vector<SdoWrite> sdo_writes;  // after 0x6060, the mapping and 0x1017
  PdoMappingPlan pdo_mapping;
  DriveUnits units;
  NodeTimeouts timeouts;
};

// The speed phases (see "Speed phases" above).
struct SpeedPhasesConfig {
  bool spin_up = false;    // the spin-up before t = 0
  bool ramp_stop = false;  // the ramp to rest at the stop (false: the drive coasts)
  std::size_t node = 0;    // the drive motor's index in MasterConfig::nodes (commanded)
  double target_radps = 0.0;
  double accel_radps2 = 10.0;
  double decel_radps2 = 10.0;
  double tolerance_radps = 0.2;
  std::int64_t hold_ns = 1'000'000'000;
  std::int64_t margin_ns = 2'000'000'000;
};

struct MasterConfig {
  std::vector<NodePlan> nodes;       // 1..kMasterMaxNodes, distinct ids
  std::uint8_t node_id = 16;         // the master's own (its heartbeat 0x700 + id)
  std::uint16_t heartbeat_ms = 100;  // the master's heartbeat period (0: none), state operational
  bool broadcast_reset = true;       // NMT reset communication to all [82 00], else [82 id] each
  std::uint8_t sync_counter_overflow = 0;  // 0: SYNC without counter; 2..240: with (0x1019)
  int stop_zero_torque_cycles = 1;         // 0..100
  SpeedPhasesConfig speed;
};

// Setup: throw std::invalid_argument naming the field (validate(MasterConfig) checks each node,
// the count, distinct ids, the master's included, and that at least one node is commanded).
void validate(const NodePlan& p);
void validate(const MasterConfig& c);

enum class MasterPhase : std::uint8_t {
  kIdle,         // constructed; start() not called
  kWaitBootUp,   // NMT reset communication sent
  kConfiguring,  // SDO checks and writes, node by node
  kEnabling,     // NMT start sent; the cycle walks the drives to Operation enabled, torque 0
  kSpinningUp,   // the drive motor to the start speed in its speed loop, then back to CST
  kReady,        // every commanded drive in Operation enabled: the targets are applied
  kStopping,     // torque 0, the drives walked down to Ready to switch on
  kStopped,      // done; nothing more is sent (but the master's heartbeat)
  kFailed,       // error() says why; torque 0
};
const char* to_string(MasterPhase p) noexcept;

enum class StartupStep : std::uint8_t {
  kNone,
  kBootUp,
  kDeviceType,
  kIdentity,
  kRatedTorque,
  kVelocityUnit,
  kConfigure,
  kEnable,
  kSupportedModes,  // 6502:00
  kSpinUp,
  kStop,
};
const char* to_string(StartupStep s) noexcept;

enum class MasterErrorKind : std::uint8_t {
  kNone,
  kBootUpTimeout,         // no boot-up within the boot-up timeout
  kSdoAbort,              // abort_code: from the drive, or sent by the master (aborted_by_master)
  kSdoTimeout,            // no answer within the SDO timeout (abort 0x05040000 sent)
  kSdoLength,             // an upload of `found` bytes where `expected` were expected
  kWrongValue,            // a check failed: `found`, `expected`
  kUnexpectedBootUp,      // the node reset during start-up or stop
  kHeartbeatLost,         // during start-up or stop
  kLeftOperational,       // the node's heartbeat left NMT operational while enabling
  kNoTpdo,                // no TPDO1 within the state-step timeout of NMT start (any node)
  kStateTimeout,          // a CiA 402 state not left within the state-step timeout (commanded)
  kDriveFault,            // the drive is in Fault (reaction) and no fault reset was requested
                          // (a commanded node)
  kNoSpeedMode,           // spin-up: 6502:00 (found) has neither CSV nor PV, the shaft not at speed
  kSpeedTimeout,          // spin-up or ramp stop: not at speed within timeout_ns
  kLeftOperationEnabled,  // spin-up or ramp stop: a commanded drive left Operation enabled
};
const char* to_string(MasterErrorKind k) noexcept;

struct MasterError {
  MasterErrorKind kind = MasterErrorKind::kNone;
  std::uint8_t node = 0;  // node id
  StartupStep step = StartupStep::kNone;
  std::uint16_t index = 0;  // the object: the SDO's, 0x6041 for a 402 step, 0x1017 for heartbeat
  std::uint8_t subindex = 0;
  bool upload = false;  // the SDO was an upload (else a download)
  std::uint32_t abort_code = 0;
  bool aborted_by_master = false;
  std::uint32_t expected = 0;     // the value checked for (kWrongValue), the value written (an SDO
                                  // download), the bytes expected (kSdoLength)
  std::uint32_t found = 0;        // the value read (kWrongValue), the bytes read (kSdoLength)
  std::uint16_t statusword = 0;   // kStateTimeout, kDriveFault
  std::uint16_t controlword = 0;  // the last one sent
  bool has_state = false;
  DriveState state = DriveState::kNotReadyToSwitchOn;
  std::int64_t timeout_ns = 0;  // the timeout that expired
  std::uint16_t last_emcy = 0;  // the node's last EMCY code (kDriveFault)
  double speed_radps = 0.0;     // kNoSpeedMode, kSpeedTimeout: the measured speed
  double target_radps = 0.0;    // kNoSpeedMode, kSpeedTimeout: the speed wanted
  double tolerance_radps = 0.0;

  explicit operator bool() const noexcept { return kind != MasterErrorKind::kNone; }
  // Real-time safe. The standard's text of abort_code.
  const char* abort_text() const noexcept { return canopen::abort_text(abort_code); }
};
// Setup / non-real-time (allocates). One line: "node 1: configure: SDO download 6060:00 = 10
// aborted by the drive: 0x06090030 (Invalid value for parameter (download only))".
std::string describe(const MasterError& e);

enum class MasterEventKind : std::uint8_t {
  kHeartbeatLost,         // no heartbeat within the consumer time
  kHeartbeatBack,         // a heartbeat again after a loss
  kLeftOperational,       // the heartbeat says the node left NMT operational
  kUnexpectedNmtState,    // in kReady, a heartbeat not "operational" (once per mismatch)
  kBootUp,                // the node reset (after start-up)
  kEmcy,                  // emcy holds it
  kFault,                 // statusword fault bit (3) set: Fault reaction active or Fault
  kFaultCleared,          // statusword fault bit cleared
  kLeftOperationEnabled,  // in kReady, the drive left Operation enabled without a fault
};
const char* to_string(MasterEventKind k) noexcept;

struct MasterEvent {
  MasterEventKind kind = MasterEventKind::kHeartbeatLost;
  std::uint8_t node = 0;  // node id
  std::int64_t time_ns = 0;
  std::uint16_t statusword = 0;              // kFault, kFaultCleared, kLeftOperationEnabled
  NmtState nmt = NmtState::kInitialisation;  // heartbeat kinds: the state reported
  Emcy emcy;                                 // kEmcy
};

struct EmcyRecord {
  Emcy emcy;
  std::int64_t time_ns = 0;
};

// What the master knows of one node.
struct NodeStatus {
  std::uint8_t node_id = 0;
  bool nmt_seen = false;  // a heartbeat or boot-up received since start()
  NmtState nmt = NmtState::kInitialisation;
  HeartbeatStatus heartbeat = HeartbeatStatus::kNotSeen;
  bool heartbeat_lost = false;    // now (cleared by the next heartbeat)
  bool left_operational = false;  // latched since start()
  bool reset_seen = false;        // a boot-up after the start-up (latched)
  bool statusword_seen = false;
  std::uint16_t statusword = 0;
  std::optional<DriveState> drive_state;
  bool fault = false;                // statusword bit 3, as last received
  bool recovering = false;           // request_fault_reset() in kReady: walking back up
  std::uint16_t controlword = 0;     // the last one sent
  std::int16_t target_permille = 0;  // the last target torque sent
  std::uint32_t emcy_count = 0;      // received since start(); history holds the last ones
  Emcy last_emcy;
  std::array<EmcyRecord, kEmcyHistory> emcy_history{};  // emcy_count-1 at (emcy_count-1) % size
  std::uint32_t tpdo_count = 0;
  std::uint32_t tpdo_missed = 0;         // cycles (from NMT start) without a TPDO1
  std::uint32_t tpdo_length_errors = 0;  // TPDO1 frames of the wrong length (not used)
  std::uint32_t clamped_targets = 0;     // targets beyond ±max_torque_permille
};

// The last TPDO1 of a node, with the controller's units.
struct NodeFeedback {
  bool fresh = false;  // received since this cycle's begin_cycle()
  bool valid = false;  // one has been received since start()
  std::int64_t time_ns = 0;
  std::uint16_t statusword = 0;
  std::int32_t velocity_raw = 0;  // 0x606C
  bool has_torque = false;        // 0x6077 is mapped
  std::int16_t torque_permille = 0;
  double velocity_radps = 0.0;
  double torque_nm = 0.0;
};

// The speed phases' figures (speed_report()).
struct SpeedReport {
  std::int8_t mode = 0;            // the velocity mode used: 9 CSV, 3 PV, 0 none
  bool spun_up = false;            // the spin-up ended in kReady
  double start_speed_radps = 0.0;  // ω0, measured when the spin-up began
  std::int64_t spin_up_ns = 0;     // from the spin-up's start to t = 0
  double speed_at_t0_radps = 0.0;  // the last TPDO1's speed when 6061 said 10
  // The drive motor's torque actual (0x6077) in the last TPDO1 before the switch began: its speed
  // loop's holding torque; and the preset sent in RPDO1 at the switch (N·m).
  double holding_torque_nm = 0.0;
  double preset_torque_nm = 0.0;
  bool ramp_stopped = false;         // the stop ramped the shaft to rest
  bool disabled = false;             // the walk down began (the node was sent 0x0007)
  double disable_speed_radps = 0.0;  // the speed then
};

class Master {
 public:
  static constexpr std::size_t kFrameQueueCapacity = 64;
  static constexpr std::size_t kEventCapacity = 32;

  // Setup: validate(c) (throws std::invalid_argument); allocates every buffer.
  explicit Master(const MasterConfig& c);
  Master(const Master&) = delete;
  Master& operator=(const Master&) = delete;

  std::size_t node_count() const noexcept { return nodes_.size(); }
  const NodePlan& plan(std::size_t i) const noexcept { return nodes_[i].plan; }
  // Real-time safe. The index of node id `id`; -1 when it is none of ours.
  int index_of(std::uint8_t id) const noexcept;

  // Real-time safe. Begins the start-up (from any phase: everything learnt is forgotten, the
  // frame queue and events kept): the NMT reset communication is queued.
  void start(std::int64_t now_ns) noexcept;
  // Real-time safe. A frame from the bus; false when it is nothing of the master's.
  bool on_frame(const can::Frame& f, std::int64_t now_ns) noexcept;
  // Real-time safe. Supervision only: timeouts, the heartbeat consumer, the master's heartbeat.
  void poll(std::int64_t now_ns) noexcept;
  // Real-time safe. Supervision, then SYNC (from NMT start on, until stopped).
  void begin_cycle(std::int64_t now_ns) noexcept;
  // Real-time safe. One RPDO1 per commanded node (targets[i] for node i, ‰ of its rated torque;
  // missing ones are 0; a monitored node's is ignored), stepping the CiA 402 state machine; see
  // the torque rule above.
  void finish_cycle(std::span<const std::int16_t> targets_permille, std::int64_t now_ns) noexcept;
  // Real-time safe. The clean stop (see above); ramp_allowed false: no ramp to rest whatever
  // MasterConfig::speed says (the owner does not trust the measured speed: a frozen sensor).
  void begin_stop(std::int64_t now_ns, bool ramp_allowed = true) noexcept;
  // Real-time safe. "Recover" node i: the fault reset edge when it is in Fault, then (in kReady)
  // the walk back to Operation enabled. Held until the node's next statusword is acted on (and
  // dropped then if the drive is not in Fault); start() forgets it, so --reset-drive-fault calls
  // it right after start(). False (nothing done) when i is out of range or a monitored node.
  bool request_fault_reset(std::size_t i) noexcept;

  // Real-time safe. The next frame to send, oldest first.
  bool pop_frame(can::Frame& out) noexcept;
  std::size_t frames_pending() const noexcept { return frame_count_; }
  std::uint32_t frames_dropped() const noexcept { return frames_dropped_; }  // queue was full
  // Real-time safe. The next event, oldest first (when full, the oldest is overwritten).
  bool pop_event(MasterEvent& out) noexcept;
  std::uint32_t events_dropped() const noexcept { return events_dropped_; }

  MasterPhase phase() const noexcept { return phase_; }
  bool ready() const noexcept { return phase_ == MasterPhase::kReady; }
  bool stopped() const noexcept { return phase_ == MasterPhase::kStopped; }
  bool failed() const noexcept { return static_cast<bool>(error_); }
  const MasterError& error() const noexcept { return error_; }
  const NodeStatus& status(std::size_t i) const noexcept { return nodes_[i].status; }
  const NodeFeedback& feedback(std::size_t i) const noexcept { return nodes_[i].feedback; }
  const SpeedReport& speed_report() const noexcept { return speed_report_; }
  // 6502:00 as uploaded (the speed phases' node; 0 before).
  std::uint32_t supported_modes() const noexcept { return supported_modes_; }

 private:
  struct SdoOp {
    enum class Check : std::uint8_t { kNone, kLow16, kEqual };
    bool upload = false;
    StartupStep step = StartupStep::kConfigure;
    std::uint16_t index = 0;
    std::uint8_t subindex = 0;
    std::uint8_t size = 0;    // download bytes (an upload: the bytes expected)
    std::uint32_t value = 0;  // download value, or the expected upload value
    Check check = Check::kNone;
    bool csv_only = false;    // skipped unless 6502:00 says CSV (bit 8)
    bool keep_modes = false;  // the upload of 6502:00: kept in supported_modes_
  };
  // The speed phases' SDO sequence while the cycle runs (at most 6 transfers).
  enum class SpeedStep : std::uint8_t {
    kIdle,
    kSelect,  // the sequence into the velocity mode
    kRamp,    // ramping / holding (spin-up), ramping to rest (stop)
    kSwitch,  // spin-up: the sequence back to CST
    kDone,    // stop: at rest, walked down
  };
  struct PdoLayout {
    std::uint8_t length = 0;                                  // bytes
    std::int8_t controlword = -1, target = -1;                // RPDO1 offsets
    std::int8_t statusword = -1, velocity = -1, torque = -1;  // TPDO1 offsets (-1: absent)
  };
  struct Node {
    Node(const NodePlan& p, bool speed_node);
    NodePlan plan;
    SdoClient sdo;
    std::vector<SdoOp> ops;
    PdoLayout rpdo, tpdo;
    Drive402Master walker;
    std::size_t op = 0;
    bool booted = false;
    bool reached = false;  // enabling: Operation enabled (monitored: a TPDO1); stopping: done
    bool reset_sent = false;
    int zero_cycles_left = 0;
    std::optional<DriveState> last_state;
    std::int64_t state_since_ns = 0;
    NodeStatus status;
    NodeFeedback feedback;
  };

  void push(const can::Frame& f) noexcept;
  void event(const MasterEvent& e) noexcept;
  void fail(MasterError e) noexcept;
  void supervise(std::int64_t now_ns) noexcept;
  void check_timeouts(std::int64_t now_ns) noexcept;
  void consume_heartbeat_events(std::int64_t now_ns) noexcept;
  bool cycling() const noexcept;
  // Starts o's SDO transfer on n's client and queues its request (false: the client refused).
  bool start_transfer(Node& n, const SdoOp& o, std::int64_t now_ns) noexcept;
  void start_op(std::int64_t now_ns) noexcept;
  // An answer f to o's transfer on n's client: its next request queued; true once the transfer
  // is done and (an upload) its value, in value, has o's length and passes o's check. An abort, a
  // wrong length or value fails the master with o's error; false also while it goes on.
  bool take_answer(Node& n, const SdoOp& o, const can::Frame& f, std::int64_t now_ns,
                   std::uint32_t& value) noexcept;
  void op_done(std::uint32_t value, std::int64_t now_ns) noexcept;
  void on_heartbeat(Node& n, const can::Frame& f, std::int64_t now_ns) noexcept;
  void on_sdo(Node& n, const can::Frame& f, std::int64_t now_ns) noexcept;
  void on_emcy(Node& n, const can::Frame& f, std::int64_t now_ns) noexcept;
  void on_tpdo(Node& n, const can::Frame& f, std::int64_t now_ns) noexcept;
  std::uint16_t enable_step(Node& n, std::int64_t now_ns) noexcept;
  std::uint16_t run_step(Node& n) noexcept;
  std::uint16_t stop_step(Node& n) noexcept;
  MasterError node_error(const Node& n, MasterErrorKind k, StartupStep s) const noexcept;
  // node_error for op o's transfer: its step, object, direction and (a download) its value.
  MasterError sdo_error(const Node& n, const SdoOp& o, MasterErrorKind k) const noexcept;
  std::int8_t speed_mode() const noexcept;
  void seq_clear() noexcept;
  void seq_add(bool upload, std::uint16_t index, std::uint8_t sub, std::uint8_t size,
               std::uint32_t value) noexcept;
  void seq_start(std::int64_t now_ns) noexcept;
  void on_seq_sdo(Node& n, const can::Frame& f, std::int64_t now_ns) noexcept;
  void seq_done(std::int64_t now_ns) noexcept;
  bool begin_spin_up(std::int64_t now_ns) noexcept;
  bool begin_ramp_stop(std::int64_t now_ns) noexcept;
  // The switch of node n into its speed loop (mode: CSV or PV), the reference ramping from
  // from_radps to to_radps at ramp_radps2 (PV: 6083/6084/60FF written first); spin-up and stop.
  void begin_speed_mode(Node& n, std::int8_t mode, double from_radps, double to_radps,
                        double ramp_radps2, std::int64_t now_ns) noexcept;
  void speed_cycle(Node& n, std::int16_t target, std::int64_t now_ns, std::int16_t& torque,
                   bool& send_velocity) noexcept;
  MasterError speed_error(const Node& n, MasterErrorKind k, StartupStep s) const noexcept;

  MasterConfig config_;
  std::vector<Node> nodes_;
  HeartbeatConsumer consumer_;
  HeartbeatProducer producer_;
  SyncCounter sync_;
  MasterPhase phase_ = MasterPhase::kIdle;
  MasterError error_;
  bool started_ = false;  // NMT start sent (PDOs flow)
  std::size_t config_node_ = 0;
  std::int64_t reset_ns_ = 0;
  std::int64_t enable_ns_ = 0;
  bool cycle_begun_ = false;

  // The speed phases.
  std::uint32_t supported_modes_ = 0;
  SpeedStep speed_step_ = SpeedStep::kIdle;
  std::array<SdoOp, 6> seq_{};
  std::size_t seq_count_ = 0;
  std::size_t seq_pos_ = 0;
  bool seq_active_ = false;
  bool seq_pending_ = false;
  double velocity_ref_radps_ = 0.0;  // CSV: the 0x60FF sent
  double speed_goal_radps_ = 0.0;    // the spin-up's target or 0 (stop)
  double ramp_radps2_ = 0.0;
  std::int64_t speed_since_ns_ = 0;  // the phase's start (its time limit's origin)
  std::int64_t speed_limit_ns_ = 0;
  std::int64_t hold_since_ns_ = -1;  // within tolerance since (-1: not)
  std::int64_t last_cycle_ns_ = 0;
  SpeedReport speed_report_;

  std::array<can::Frame, kFrameQueueCapacity> frames_{};
  std::size_t frame_head_ = 0;
  std::size_t frame_count_ = 0;
  std::uint32_t frames_dropped_ = 0;
  std::array<MasterEvent, kEventCapacity> events_{};
  std::size_t event_head_ = 0;
  std::size_t event_count_ = 0;
  std::uint32_t events_dropped_ = 0;
};

}  // namespace wtsim::canopen
