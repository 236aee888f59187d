#pragma once
// An emulated CiA 402 drive node (CiA 301 communication, CiA 402 profile, cyclic synchronous
// torque), composed of the pure units of this layer: the object dictionary, the SDO server, four
// RPDOs and four TPDOs, the NMT slave, the heartbeat producer and consumer, EMCY and the Drive402
// state machine. A third-party master talks to it with standard frames only; its owner (the
// emulator harness) connects it to the shaft: it gives the device the frames and the time, takes
// the frames the device sends, reads the torque to apply and gives back the shaft's state.
//
// Time is passed in, in ns (int64, any epoch, monotonic). No clock, no bus, no thread, no physics.
// The constructor builds everything (allocates, throws std::invalid_argument on a bad
// configuration); afterwards every method but write_eds() is real-time safe: no allocation, no
// exception, no lock.
//
// ---- The object dictionary ----
//
//   0x1000 device type        u32 ro     config (default 0x00020192: CiA 402 profile 0x0192 in
//                                        the low word, type 0x02 "servo drive" in bits 16..23)
//   0x1001 error register     u8  ro  P  the classes of the faults present (0 after fault reset)
//   0x1005 COB-ID SYNC        u32 rw     0x80; only 0x00000080 is accepted (SYNC consumer on
//                                        0x080), anything else 0x06090030
//   0x1008 device name        str const  config
//   0x1014 COB-ID EMCY        u32 ro     $NODEID+0x80
//   0x1016 consumer heartbeat ARRAY u32 rw, sub1..4: (node << 16) | time in ms (sub1's default:
//                                        config); bits 24..31 set 0x06090030, a node monitored
//                                        twice 0x06040043
//   0x1017 producer heartbeat u16 rw     config, ms (0: off); a write restarts the heartbeat
//   0x1018 identity           RECORD u32 ro: 1 vendor id, 2 product code, 3 revision, 4 serial
//   0x1400..0x1403, 0x1600..0x1603   RPDO1..4 communication / mapping (see pdo.hpp)
//   0x1800..0x1803, 0x1A00..0x1A03   TPDO1..4 communication / mapping
//   0x603F error code         u16 ro  P  the last fault's code (0 after fault reset)
//   0x6040 controlword        u16 rww P  (local control: not written by SDO or RPDO)
//   0x6041 statusword         u16 ro  P  bit 9 remote: 0 under local control
//   0x605A quick stop option  i16 rw     0..8 (config; default 2)
//   0x605E fault reaction opt i16 rw     0..4 (config; default 2)
//   0x6060 modes of operation i8  rww P  config (default 0: no mode); a mode not in 0x6502 is
//                                        refused with 0x06090030
//   0x6061 modes display      i8  ro  P
//   0x606C velocity actual    i32 ro  P  10^velocity_exponent min^-1 (default 10^-3 min^-1)
//   0x6071 target torque      i16 rww P  per thousand of 0x6076 (local control: as 0x6040)
//   0x6072 max torque         u16 rww P  per thousand of 0x6076 (config; default 1000)
//   0x6076 motor rated torque u32 ro     mN·m (config: the emulated motor's name plate)
//   0x6077 torque actual      i16 ro  P  per thousand of 0x6076
//   0x6087 torque slope       u32 rw     per thousand of 0x6076 per second: the stop ramp
//   0x60A9 SI unit velocity   u32 ro     (prefix << 24) | 0xB4 << 16 | 0x47 << 8: CiA 402's
//                                        encoding (prefix i8 = the power of ten, 0xB4 revolution,
//                                        0x47 minute, CiA 303-2 codes); default 0xFDB44700 =
//                                        10^-3 min^-1 (si_unit_velocity_rpm()).
//   0x60B2 torque offset      i16 rww P  per thousand of 0x6076, added to the target in CST
//   0x6502 supported modes    u32 ro     config (default 0x200: CST only; wtsim's emulated drives
//                                        0x304: CST, CSV and PV)
//   0x606D velocity window    u16 rw     0x606C units (default: 1 min^-1); 0x606E its time, ms
//   0x606F velocity threshold u16 rw     0x606C units (default: 1 min^-1); 0x6070 its time, ms
//   0x6083 profile accel.     u32 rw     0x606C units per second (default: 100 rad/s^2)
//   0x6084 profile decel.     u32 rw     0x606C units per second (default: 100 rad/s^2)
//   0x60FF target velocity    i32 rww P  0x606C units
// (P: PDO-mappable.) Default mapping, as a drive ships: RPDO1 (0x200 + id, type 1) = 0x6040,
// 0x6071; TPDO1 (0x180 + id, type 1) = 0x6041, 0x606C, 0x6077; PDOs 2..4 not valid, empty,
// type 1, on the predefined COB-IDs. Remapping (the standard sequence) only in pre-operational;
// in the other states a write to a mapping record is refused with 0x08000022.
//
// ---- The services, by NMT state (CiA 301) ----
//
//   Initialisation (before power_on()): nothing is taken or sent.
//   Pre-operational: NMT, heartbeat (producer and consumer), SDO, EMCY.
//   Operational: also SYNC and PDOs.
//   Stopped: NMT and heartbeat only: SDO requests get no answer, no PDO, no EMCY.
//   Reset communication: 0x1000..0x1FFF back to their defaults (mapping, 0x1016, 0x1017, ...),
//     then a boot-up and pre-operational; the drive's state is kept. Reset node: the whole
//     dictionary and the Drive402 state machine back to power on, then a boot-up.
//
// ---- One CST cycle ----
//
//   The owner calls set_actual(ω, T) with the shaft's state at the SYNC time, then hands the
//   SYNC to on_frame(): the device (in operational) actuates the synchronous RPDOs received since
//   the previous SYNC (so an RPDO received after SYNC k acts at SYNC k + 1), feeds a received
//   0x6040 to the state machine (and a received 0x6060 to the mode check: refused values are
//   reverted and counted), recomputes the torque command, updates 0x6041/0x6061/0x603F/0x1001,
//   then samples and queues the synchronous TPDOs (type n: every n-th SYNC). Event-driven TPDOs
//   (type 254/255) are sent on entering operational and whenever the statusword changes (there is
//   no event timer or inhibit time). An event-driven RPDO acts on reception.
//
// ---- The torque command ----
//
//   Operation enabled and mode display 10 (CST):
//     T = clamp(0x6071 + 0x60B2, -0x6072, +0x6072) / 1000 · 0x6076 / 1000   [N·m]
//     (statusword bit 11 "internal limit active" while the clamp acts);
//   Quick stop active / Fault reaction active: the device ramps the command linearly from its
//     value at entry to 0 at the torque slope 0x6087 (‰ of rated per second; 0: at once), then
//     itself finishes the quick stop (option 1..4: Switch on disabled; 5..8: stays, holding 0) or
//     the fault reaction (→ Fault). The ramp advances with the times given to on_frame()/poll():
//     the owner calls poll(now) at its physics rate. Quick stop option 0 and fault reaction
//     option 0 switch the torque off at once. (CiA 402 would decelerate the shaft; a torque
//     source emulating a turbine ramps its torque instead.)
//   Otherwise 0. torque_mode() tells "motor free" (kOff) from "ramping / holding 0".
//
// ---- Faults ----
//
//   raise_fault(code): Drive402 fault (transition 13), 0x603F = code, 0x1001 |= the code's
//   classes, and an EMCY (0x080 + id: code, 0x1001, 5 manufacturer bytes) when the NMT state
//   allows EMCY. The fault reset (a rising edge of controlword bit 7, by SDO, RPDO or
//   local_command()) clears 0x603F and 0x1001 and sends the EMCY "error reset" (code 0x0000,
//   register 0).
//   Raised by the device itself:
//     - heartbeat consumer (0x1016): a monitored node's heartbeat lost while the power stage is on
//       (Operation enabled, or Quick stop active) → 0x8130; with the power stage off only the
//       EMCY 0x8130 is sent (error register 0x11), the drive keeps its state (a controller that
//       made its clean stop and went away leaves the drive ready for the next one);
//     - leaving NMT operational (stop, enter pre-operational, reset communication) while the
//       power stage is on (Operation enabled or Quick stop active) → 0x8100 (config
//       fault_on_leaving_operational).
//   Both are CiA 301's error behaviour 0x1029 and CiA 402's abort connection option 0x6007
//   simplified to "fault"; the NMT state does not change.
//   An RPDO of the wrong length is refused, counted and sends EMCY 0x8210 (too short) or 0x8220
//   (too long) once per run of bad frames on that RPDO (no drive fault, 0x1001 unchanged).
//
// ---- Local control ----
//
//   The drive can be run by its own controller instead of the bus: the equipment under test
//   inside the emulator (e.g. a generator whose converter enables it and sets its torque, while
//   a CANopen master only reads its TPDO1). While set_local_control(true) is in force:
//     - the controlword 0x6040 and the target torque 0x6071 come from the local side only:
//       local_command(cw, target, now) acts as an actuated RPDO1 (0x6040, 0x6071) does at a SYNC:
//       both are stored, the controlword goes to the state machine (the same transitions; the same
//       fault-reset rule: a rising edge of bit 7 over the controlwords the drive has taken, from
//       either side), the torque command is recomputed (the same rule: torque only in Operation
//       enabled with mode display 10, see "The torque command"), and 0x6041/0x6061/0x603F/0x1001
//       are updated, at once: the local controller runs on its own clock, not on the SYNC;
//     - local_mode(m, now) selects the mode as an SDO write of 0x6060 would (refused unless 0 or in
//       0x6502); the bus may still write 0x6060 by SDO too;
//     - local_enable(now) is one step of the standard walk to Operation enabled, as a master's
//       Drive402Master does it: 0x0006, 0x0007, 0x000F from the statusword (0x0000 in Not ready
//       to switch on, Quick stop active, Fault reaction active and Fault: it never resets a
//       fault), with target torque 0;
//     - every RPDO from the bus is refused: not stored, not held for the SYNC, no EMCY; counted
//       in rpdo_refused_local (an RPDO held when local control begins is dropped);
//     - SDO writes to 0x6040 and 0x6071 are refused with 0x08000021 (CiA 301: "data cannot be
//       transferred or stored to the application because of local control"); every other object
//       (0x6060, 0x6072, 0x60B2, the communication objects) stays writable by SDO;
//     - statusword bit 9 (remote) is 0: CiA 402's "local: the controlword is not processed".
//   The bus keeps everything else: NMT, heartbeat, SDO reads, SYNC and the TPDOs (which sample
//   what the local side commanded), EMCY. Local control is the owner's wiring, not an object: it
//   works in every NMT state from power_on() on, survives NMT resets, and switching it on or off
//   changes neither the drive's state nor the stored 0x6040/0x6071 (the next command, from
//   whichever side, does). The error behaviour stays the bus's (see "Faults"): a heartbeat loss,
//   or leaving NMT operational with the power stage on, faults a locally run drive too; the
//   local side leaves the fault as the bus would, by a rising edge of bit 7 (local_command).
//
// ---- The velocity modes: the drive's own speed loop ----
//
//   In Operation enabled with mode display 9 (CSV) or 3 (PV) the torque is the drive's own PI
//   speed loop (SpeedLoop, speed_loop.hpp: bandwidth and inertia from the config, the torque
//   limited to ±0x6072), on the speed the owner gives speed_mode_torque() at its physics rate,
//   in effect at once (a drive's inner loop, not the converter's command path). Its reference:
//   CSV, 0x60FF as received (an RPDO every SYNC, or an SDO); PV, 0x60FF through the profile
//   (VelocityProfile: 0x6083 up, 0x6084 down), with statusword bit 10 "target reached" (the speed
//   within 0x606D for 0x606E ms) and bit 12 "speed is 0" (within 0x606F for 0x6070 ms). Entering
//   a velocity mode starts the loop bumplessly from the torque in force and the profile from the
//   speed; 0x606D..0x6070 are read then. Bit 11 is set while the loop is at the torque limit.
//
// ---- The twin of a drive: its own EDS ----
//
//   DriveDeviceConfig::eds set: the dictionary is the EDS's, not the one above: its objects,
//   types, access, defaults, limits and PDO-mappability (entry_spec(); an object of a type the
//   dictionary cannot hold is left out and listed in omitted_objects()), and its four RPDOs and
//   TPDOs with the EDS's default COB-IDs (valid or not), transmission types and mappings. The
//   device behaves as above through the objects the EDS has; the ones it needs are 0x6040,
//   0x6041, 0x6060, 0x6061, 0x606C, 0x6071, 0x6076 and 0x6502, each of the type CiA 402 gives it
//   (the others, 0x603F, 0x6072, 0x6077, 0x6087, 0x60B2, 0x1016, 0x1017, ..., only when present,
//   and then of their CiA 402 / 301 type): construction throws std::invalid_argument naming the
//   object otherwise. Without 0x6072 the torque is not limited, without 0x60B2 there is no
//   offset, without 0x6087 a stop ramp ends at once. The config's rated torque, velocity unit,
//   identity, heartbeat and modes must be the EDS's defaults (bench::emulated_device_config
//   takes them from it). Limits: an EDS's PDO inhibit time (sub3) and event timer (sub5) are
//   presented and kept but have no effect, and the device has four PDOs each way (a PDO the
//   EDS lacks is there, not valid and empty).
//
// ---- Writes the dictionary cannot hold (no EDS) ----
//
//   DriveDeviceConfig::accept_foreign_writes: an expedited SDO download to an object or subindex
//   the dictionary does not have is answered as done (0x60) instead of 0x06020000/0x06090011:
//   the value is kept (the first kMaxForeignWrites distinct objects; beyond, the abort as
//   before) and an upload of it answers it, but it has no effect on the drive. foreign_writes()
//   lists them, so the owner can say so once per object. It lets a drive file written for a real
//   drive (0x60C2, 0x6007, ...) run against the emulated one, which has no EDS of that drive.
//
// ---- Outputs ----
//
//   Every frame the device sends goes into a fixed queue of kQueueCapacity frames; the owner
//   drains it with pop() after each call. A full queue drops the frame and counts it.

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "wtsim/can/frame.hpp"
#include "wtsim/canopen/drive402.hpp"
#include "wtsim/canopen/eds.hpp"
#include "wtsim/canopen/heartbeat.hpp"
#include "wtsim/canopen/nmt.hpp"
#include "wtsim/canopen/object_dictionary.hpp"
#include "wtsim/canopen/pdo.hpp"
#include "wtsim/canopen/sdo.hpp"
#include "wtsim/canopen/speed_loop.hpp"

namespace wtsim::canopen {

struct DriveDeviceConfig {
  std::uint8_t node_id = 1;  // 1..127
  // 0x1000 (the low 16 bits must be 402 = 0x0192), 0x1018, 0x1008.
  DeviceIdentity identity{0x00020192, 0, 0, 0, 0, "wtsim emulated drive"};
  std::uint32_t rated_torque_mnm = 20'000;   // 0x6076, > 0
  std::uint16_t max_torque_permille = 1000;  // 0x6072 at power on
  // 0x606C's unit: 10^velocity_exponent min^-1, -6..3 (default -3: the value is min^-1 × 1000);
  // stated in 0x60A9.
  std::int8_t velocity_exponent = -3;
  std::uint16_t heartbeat_producer_ms = 100;  // 0x1017 at power on
  std::uint32_t heartbeat_consumer = 0;       // 0x1016 sub1 at power on ((node << 16) | ms)
  // 0x6502 (must include CST; the device makes torque in CST only), the power-on 0x6060 (default
  // 0: the master selects CST), 0x605A, 0x605E.
  Drive402Config drive{supported_mode_bit(kModeCst), 0, 2, 2};
  // The velocity modes' speed loop (torque_limit_nm is 0x6072's, set at every step).
  SpeedLoopConfig speed_loop{1.0, 2.0, 1.0, 0.0, 10'000'000};
  std::uint32_t torque_slope_permille_per_s = 10'000;  // 0x6087: rated torque to 0 in 100 ms
  bool fault_on_leaving_operational = true;            // see "Faults" above
  std::int64_t sdo_timeout_ns = 1'000'000'000;         // segmented SDO transfer idle timeout
  // The twin of a drive: its EDS's dictionary (see "The twin of a drive"); null: wtsim's own.
  std::shared_ptr<const Eds> eds;
  // Expedited writes to objects the dictionary lacks are taken (see "Writes the dictionary
  // cannot hold").
  bool accept_foreign_writes = false;
};
// Setup: throws std::invalid_argument (naming the field) on a configuration the device cannot
// honour.
void validate(const DriveDeviceConfig& c);

// What the device counted since construction.
struct DriveDeviceCounters {
  std::uint32_t rpdo_length_errors = 0;    // RPDO frames refused for their length
  std::uint32_t rpdo_refused_values = 0;   // RPDO-mapped 0x6060 values refused (reverted)
  std::uint32_t sync_errors = 0;           // SYNC frames of a wrong length / counter
  std::uint32_t nmt_errors = 0;            // malformed NMT commands
  std::uint32_t frames_ignored = 0;        // not for this node, or not taken in the NMT state
  std::uint32_t emcy_suppressed = 0;       // EMCYs not sent: the NMT state forbids EMCY
  std::uint32_t output_overflows = 0;      // frames dropped: the output queue was full
  std::uint32_t velocity_saturations = 0;  // set_actual: 0x606C clamped to i32 (or NaN → 0)
  std::uint32_t torque_saturations = 0;    // set_actual: 0x6077 clamped to i16 (or NaN → 0)
  std::uint32_t heartbeat_losses = 0;      // consumer: monitored heartbeats lost
  std::uint32_t rpdo_refused_local = 0;    // RPDO frames refused: local control in force
  // SDO uploads of 0x6061:00 answered with 10 (CST): a master confirming the torque mode.
  std::uint32_t cst_confirmations = 0;
};

// An SDO download the device took for an object its dictionary does not have.
struct ForeignWrite {
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::uint8_t size = 0;  // bytes (1..4)
  std::uint32_t value = 0;
  std::uint32_t count = 0;  // downloads taken
};

class DriveDevice {
 public:
  static constexpr std::size_t kMaxForeignWrites = 32;
  static constexpr std::size_t kPdoCount = 4;          // RPDO1..4, TPDO1..4
  static constexpr std::uint8_t kConsumerEntries = 4;  // 0x1016 sub1..4
  static constexpr std::size_t kQueueCapacity = 32;

  // Setup: validate(c) (throws), builds the dictionary, the PDOs and the SDO server (allocates).
  // The node is in Initialisation until power_on().
  explicit DriveDevice(const DriveDeviceConfig& c);
  // The dictionary's hooks point at the device: neither copyable nor movable.
  DriveDevice(const DriveDevice&) = delete;
  DriveDevice& operator=(const DriveDevice&) = delete;

  // ---- the bus side (real-time safe) ----

  // Initialisation done: the drive enters Switch on disabled, the boot-up (0x700 + id, [00]) is
  // queued and the node is pre-operational; the heartbeat (0x1017) runs from now. False (nothing
  // done) unless the node is in Initialisation, i.e. once only. It resets the drive: a fault
  // raised before it is forgotten.
  bool power_on(std::int64_t now_ns) noexcept;
  // One received frame, any COB-ID: NMT (0x000), SYNC (0x080), SDO requests (0x600 + id),
  // heartbeats (0x701..0x77F, for the consumer) and RPDOs, each taken only in the NMT states
  // that allow it; the answers are queued. Other frames are ignored (and counted).
  void on_frame(const can::Frame& f, std::int64_t now_ns) noexcept;
  // Timers: the heartbeat producer, the SDO server's timeout, the heartbeat consumer (a loss
  // faults the drive), and the stop ramp. Call it often (at least every few ms, and at the
  // physics rate while a ramp runs).
  void poll(std::int64_t now_ns) noexcept;
  // The next frame to send, oldest first: false when there is none.
  bool pop(can::Frame& out) noexcept;
  std::size_t pending() const noexcept { return queue_size_; }

  // ---- the shaft side (real-time safe) ----

  // The shaft's speed (rad/s) and the torque the drive applies (N·m), for the next TPDO:
  // 0x606C = round(ω · 60 / 2π · 10^-velocity_exponent), 0x6077 = round(T / rated · 1000),
  // each saturated to its type (and counted); NaN gives 0 (counted).
  void set_actual(double speed_radps, double torque_nm) noexcept;
  // The torque to apply now (N·m), as of the last time given (see "The torque command").
  double torque_command_nm() const noexcept { return command_nm_; }
  // Operation enabled in CSV (9) or PV (3): the torque is the speed loop's (speed_mode_torque()).
  bool speed_mode() const noexcept {
    const std::int8_t m = drive_.mode_display();
    return drive_.torque_mode() == TorqueMode::kFollowTarget && (m == kModeCsv || m == kModePv);
  }
  // The velocity modes' torque at the shaft's present speed (rad/s), stepping the speed loop
  // (and PV's profile) to now; in effect at once. Call it at the physics rate while
  // speed_mode(). Outside a velocity mode it does nothing and returns torque_command_nm().
  double speed_mode_torque(double speed_radps, std::int64_t now_ns) noexcept;
  // kOff: power stage off (motor free); kFollowTarget: apply torque_command_nm(); kRampToZero:
  // quick stop / fault reaction: apply torque_command_nm(), which ramps to and holds 0.
  TorqueMode torque_mode() const noexcept { return drive_.torque_mode(); }
  // A fault of the emulated drive (code: a CiA 301/402 error code, not 0; see emcy.hpp), with up
  // to 5 manufacturer-specific EMCY bytes. Code 0 is ignored.
  void raise_fault(std::uint16_t code, std::int64_t now_ns,
                   const std::array<std::uint8_t, 5>& manufacturer = {}) noexcept;
  // Statusword bit 7 (warning). Takes effect at the next on_frame()/poll().
  void set_warning(bool on) noexcept {
    signals_.warning = on;
    dirty_ = true;
  }

  // ---- local control: the drive's own controller (real-time safe; see "Local control") ----

  // The controlword and the target torque from the local side (on) or from the bus (off, the
  // default). Takes effect at once (statusword bit 9 included).
  void set_local_control(bool on, std::int64_t now_ns) noexcept;
  bool local_control() const noexcept { return local_; }
  // The local controlword and target torque (‰ of 0x6076), as an RPDO1 actuated at a SYNC.
  // False (nothing done) unless local control is on and the node is powered on.
  bool local_command(std::uint16_t controlword, std::int16_t target_permille,
                     std::int64_t now_ns) noexcept;
  // 0x6060 from the local side. False (nothing done) unless local control is on, the node is
  // powered on and the mode is 0 or supported (0x6502).
  bool local_mode(std::int8_t mode, std::int64_t now_ns) noexcept;
  // One step towards Operation enabled: local_command(the next controlword, 0, now), the
  // controlword as Drive402Master gives it; nothing in Operation enabled (the target is left
  // alone). True when the drive is in Operation enabled after the call. False (nothing done)
  // unless local control is on and the node is powered on.
  bool local_enable(std::int64_t now_ns) noexcept;

  // ---- observation (real-time safe) ----

  NmtState nmt_state() const noexcept { return nmt_.state(); }
  DriveState drive_state() const noexcept { return drive_.state(); }
  // 0x6041 (bit 9 "remote" clear under local control).
  std::uint16_t statusword() const noexcept;
  std::uint16_t error_code() const noexcept { return drive_.error_code(); }
  const ObjectDictionary& dictionary() const noexcept { return od_; }
  const DriveDeviceCounters& counters() const noexcept { return counters_; }
  const DriveDeviceConfig& config() const noexcept { return config_; }
  // The SDO downloads taken for objects the dictionary lacks (accept_foreign_writes), in the
  // order first seen.
  std::span<const ForeignWrite> foreign_writes() const noexcept {
    return {foreign_.data(), foreign_count_};
  }
  // The EDS's objects left out of the twin's dictionary (a data type it cannot hold), as
  // "index:sub (name): data type 0x....". Empty without an EDS.
  const std::vector<std::string>& omitted_objects() const noexcept { return omitted_; }
  // rad/s per count of 0x606C, and N·m per count of the per-thousand torque objects.
  double velocity_unit_radps() const noexcept { return 1.0 / counts_per_radps_; }
  double torque_unit_nm() const noexcept { return nm_per_permille_; }

  // ---- publication (not real-time: allocates) ----

  // The device's EDS (CiA 306), from its own dictionary. VendorNumber, ProductNumber and
  // RevisionNumber are taken from the identity (0x1018), so they agree; ProductName defaults to
  // the device name. Throws as canopen::write_eds().
  std::string write_eds(EdsInfo info) const;

 private:
  static std::uint32_t on_controlword_write(void* self, const ObjectDictionary& od,
                                            const WriteRequest& w) noexcept;
  static std::uint32_t on_mode_write(void* self, const ObjectDictionary& od,
                                     const WriteRequest& w) noexcept;
  static std::uint32_t on_target_write(void* self, const ObjectDictionary& od,
                                       const WriteRequest& w) noexcept;
  static std::uint32_t on_option_write(void* self, const ObjectDictionary& od,
                                       const WriteRequest& w) noexcept;
  static std::uint32_t on_producer_write(void* self, const ObjectDictionary& od,
                                         const WriteRequest& w) noexcept;
  static std::uint32_t on_consumer_write(void* self, const ObjectDictionary& od,
                                         const WriteRequest& w) noexcept;
  static std::uint32_t on_sync_cob_write(void* self, const ObjectDictionary& od,
                                         const WriteRequest& w) noexcept;

  void push(const can::Frame& f) noexcept;
  // accept_foreign_writes: answers a request for an object the dictionary lacks; false when the
  // SDO server is to answer it.
  bool foreign_request(const can::Frame& f, can::Frame& response) noexcept;
  void send_emcy(std::uint16_t code, std::uint8_t reg,
                 const std::array<std::uint8_t, 5>& manufacturer) noexcept;
  void handle_nmt(const can::Frame& f, std::int64_t now_ns) noexcept;
  void handle_sync(const can::Frame& f, std::int64_t now_ns) noexcept;
  void handle_rpdo(const can::Frame& f) noexcept;
  // The objects of an actuated RPDO that the device acts on (0x6040, 0x6060).
  void apply_rpdo(std::size_t i) noexcept;
  // Power on / reset: reload what the dictionary's defaults say, send the boot-up.
  void initialise(std::int64_t now_ns, bool application) noexcept;
  void nmt_changed(NmtState before, NmtState after, std::int64_t now_ns) noexcept;
  void set_remapping_allowed(bool allowed) noexcept;
  // Recompute the torque command (and run the stop ramp), then publish the drive's state into
  // the dictionary and send the event-driven TPDOs; nothing when nothing they read has changed
  // since (dirty_) and no ramp runs.
  void update(std::int64_t now_ns) noexcept;
  void update_command(std::int64_t now_ns) noexcept;
  void publish() noexcept;

  // The entries the cyclic path reads and writes, found once (the constructor, once the PDOs
  // have added theirs). A twin's EDS may lack some: their handles read 0 and write nothing.
  struct Entries {
    ObjectDictionary::Handle controlword, statusword, modes, modes_display, error_code,
        error_register, velocity_actual, target_torque, torque_offset, max_torque, torque_actual,
        torque_slope, target_velocity, profile_acceleration, profile_deceleration;
  };

  DriveDeviceConfig config_;
  std::vector<std::string> omitted_;  // before od_: build_dictionary fills it
  double counts_per_radps_;
  double nm_per_permille_;
  ObjectDictionary od_;
  std::array<Rpdo, kPdoCount> rpdo_;
  std::array<Tpdo, kPdoCount> tpdo_;
  SdoServer sdo_;
  NmtSlave nmt_;
  HeartbeatProducer producer_;
  HeartbeatConsumer consumer_;
  Drive402 drive_;
  DriveSignals signals_;
  DriveDeviceCounters counters_;
  Entries e_;

  std::int64_t now_ns_ = 0;  // the time of the call in progress (for the write hooks)
  // What update() reads may have changed since it last ran: set by every path that changes the
  // drive's state, its signals, the dictionary (SDO, RPDO, local control), the NMT state or the
  // speed loop; update() clears it. The timers (poll()) and ignored frames leave it alone.
  bool dirty_ = true;
  double command_nm_ = 0.0;
  bool has_max_torque_ = true;  // 0x6072 exists (a twin's EDS may lack it: no limit)
  SpeedLoop speed_loop_;
  VelocityProfile profile_;
  SpeedStatus speed_status_;
  bool speed_active_ = false;       // the speed loop runs (a velocity mode in Operation enabled)
  std::int64_t speed_step_ns_ = 0;  // its last step
  bool limited_ = false;            // the max torque clamp acts
  bool ramping_ = false;
  double ramp_from_nm_ = 0.0;
  std::int64_t ramp_start_ns_ = 0;
  bool faulted_ = false;  // a fault was raised and not yet reset
  bool local_ = false;    // local control: 0x6040 / 0x6071 from local_command(), not the bus
  std::uint8_t error_register_ = 0;
  std::array<bool, kPdoCount> rpdo_length_bad_{};  // a run of bad-length frames: EMCY sent
  std::array<bool, kPdoCount> event_sent_{};       // event-driven TPDO: sent since NMT start
  std::array<std::uint16_t, kPdoCount> event_statusword_{};

  std::array<ForeignWrite, kMaxForeignWrites> foreign_{};
  std::size_t foreign_count_ = 0;

  std::array<can::Frame, kQueueCapacity> queue_{};
  std::size_t queue_head_ = 0;
  std::size_t queue_size_ = 0;
};

}  // namespace wtsim::canopen
