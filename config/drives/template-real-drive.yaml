# A drive file for YOUR drive: copy this file, fill it in from the drive's manual and its EDS,
# and give it to the controller in place of wtsim-emulated.yaml. Or start from a draft written
# for you: `wtsim drive from-eds DRIVE.eds --node N --out my-drive.yaml` (from the EDS), or
# `wtsim drive probe --interface can0 --node N --out my-drive.yaml` (from the drive itself, by
# SDO uploads only); each choice is explained in the draft (README: "Commissioning a drive"). Every key is here with what it
# means; the loader (include/wtsim/config/drive_file.hpp) checks each value and refuses unknown
# keys, naming file:line:column and the key.
#
# What the controller's CANopen master does with it, in order (CiA 301 / CiA 402):
#   1. NMT reset communication, then it waits for the drive's boot-up (0x700 + node_id [00]);
#   2. reads 0x1000 (the low 16 bits must be 402: a CiA 402 drive) and, when `identity` is
#      given, 0x1018:01 vendor id and 0x1018:02 product code; 0x6076 when verify_rated_torque,
#      0x60A9 when verify_velocity_unit;
#   3. writes 0x6060 = 10 (cyclic synchronous torque), the PDO mapping when `pdo_mapping` is
#      given, 0x1017 = heartbeat_ms, then every `sdo_writes` entry, in order; any SDO abort stops
#      the start-up with the object, the abort code and its meaning;
#   4. NMT start; then every cycle SYNC, the drive's TPDO1, the master's RPDO1 (controlword +
#      target torque 0) while it walks the drive to Operation enabled (0x06, 0x07, 0x0F);
#   5. only then does the controller's torque go out.
# The stop: target torque 0, then 0x07 and 0x06 until Ready to switch on, then NMT pre-operational.
#
# Integers may be decimal or hexadecimal (0x...). Do not write leading zeros: YAML reads 010 as
# octal 8, so the loader refuses them.

name: my drive              # a label for logs

# The drive's EDS (CiA 306) from its vendor, relative to this file. With it, the emulated drive
# is this drive's twin (its objects, types, access, defaults and PDOs, with wtsim's shaft), so
# `wtsim simulate` checks every write and the mapping below exactly as the drive will, and
# `wtsim campaign --realtime` predicts each run with it. Without it the emulated drive takes the
# writes it cannot hold and warns once per object. The template's values are those of the
# example EDS it names (a fictional Acme AX35, config/can/acme-ax35.eds): replace both.
eds: ../can/acme-ax35.eds

# The drive's CANopen node id (1..127), as set on the drive (switches, keypad or its tool).
node_id: 35

# --- units -------------------------------------------------------------------------------------
# Motor rated torque in N m: CiA 402 torques (0x6071 target, 0x6077 actual, 0x6072 max) are in
# per thousand of it. Take it from 0x6076 (mN m) of the drive, or the motor's nameplate as the
# drive was commissioned. The wire resolution is rated/1000: choose a drive rating near the
# bench's torque range.
rated_torque_nm: 120.0
# Targets are clamped to +- this many per thousand of rated (the drive's own 0x6072 should allow
# at least as much; write it below in sdo_writes if needed). 1..32767.
max_torque_permille: 2500
# One unit of 0x606C (velocity actual value), in min^-1 (rpm). Drives differ: 1 for whole rpm,
# 0.001 for milli-rpm, 60/increments-per-revolution for increments/s (a 4096-count encoder:
# 0.0146484375). 0x60A9 (SI unit velocity) or the manual says which.
velocity_unit_rpm: 0.01
# Read 0x6076 back at start-up and stop if it is not round(1000 rated_torque_nm) mN m. Leave on
# unless the drive has no 0x6076.
verify_rated_torque: true
# Read 0x60A9 (SI unit velocity, optional in CiA 402) and stop if it is not velocity_unit_rpm as
# 10^e min^-1 (e.g. 0xFDB44700 for 0.001 min^-1). Only for a drive that has 0x60A9 and a
# power-of-ten unit.
verify_velocity_unit: true

# --- heartbeat ---------------------------------------------------------------------------------
# The drive's heartbeat period, written to its 0x1017 (ms; 0: none, and then
# consumer_heartbeat_ms must be 0).
heartbeat_ms: 50
# The master declares the drive lost after this long without a heartbeat (ms): above
# heartbeat_ms, usually 2 to 3 times it; 0: not watched.
consumer_heartbeat_ms: 150

# --- identity (optional) -----------------------------------------------------------------------
# Checked against 0x1018:01 and 0x1018:02 when given: the EDS's [DeviceInfo] VendorNumber and
# ProductNumber. Remove the block to not check.
identity:
  vendor_id: 0x000004A3
  product_code: 0x00350120

# --- extra SDO writes --------------------------------------------------------------------------
# Written in this order after 0x6060, the mapping and 0x1017, each checked. size: 1, 2 or 4
# bytes (the object's type: u8/i8 1, u16/i16 2, u32/i32 4); value: within that size, negative
# values for signed objects. The master writes 0x6060 and 0x1017 itself: they are refused here.
sdo_writes:
  # Max torque 0x6072 (u16, per thousand of rated): at least max_torque_permille.
  - {index: 0x6072, subindex: 0, size: 2, value: 2500}
  # Interpolation time period 0x60C2 = 40 x 10^-3 s: the SYNC period the drive should expect.
  - {index: 0x60C2, subindex: 1, size: 1, value: 40}
  - {index: 0x60C2, subindex: 2, size: 1, value: -3}
  # The drive watches the master's heartbeat (0x1016:01 = master node id << 16 | time in ms;
  # the master is node 16 by default and beats every 100 ms): 0x00100000 | 300 ms.
  - {index: 0x1016, subindex: 1, size: 4, value: 0x0010012C}
  # Abort connection option 0x6007 (i16): what the drive does on a lost heartbeat; 2 = disable
  # voltage, 3 = quick stop (see the manual).
  - {index: 0x6007, subindex: 0, size: 2, value: 3}
  # Quick stop option 0x605A (i16): 2 = quick stop ramp, then Switch on disabled.
  - {index: 0x605A, subindex: 0, size: 2, value: 2}
  # The PDOs the master does not use but the drive ships valid, made not valid (COB-ID bit 31),
  # so they do not load the bus: RPDO2 (0x300 + 35) and TPDO2..4 (0x280/0x380/0x480 + 35).
  - {index: 0x1401, subindex: 1, size: 4, value: 0x80000323}
  - {index: 0x1801, subindex: 1, size: 4, value: 0x800002A3}
  - {index: 0x1802, subindex: 1, size: 4, value: 0x800003A3}
  - {index: 0x1803, subindex: 1, size: 4, value: 0x800004A3}

# --- PDO mapping -------------------------------------------------------------------------------
# `default`: the drive's own mapping is used as it is and must be
#   RPDO1 (0x200 + id): 0x6040 controlword u16, 0x6071 target torque i16;
#   TPDO1 (0x180 + id): 0x6041 statusword u16, 0x606C velocity actual i32, 0x6077 torque actual
#   i16; both synchronous (transmission type 1).
# Otherwise give the entries, and the master remaps both PDOs (COB-ID not valid, transmission
# type 1, mapping count 0, the entries, the count, COB-ID valid). RPDO1 must map exactly 0x6040
# and 0x6071 (16 bits each, any order); TPDO1 must map 0x6041 (16) and 0x606C (32), may map 0x6077
# (16) and other objects (skipped); 8 bytes at most each. The AX35 ships RPDO1 = 0x6040 + 0x6060
# and TPDO1 = 0x6041 + 0x6061 (its EDS says so), not the master's layout: it is remapped here.
pdo_mapping:
  rpdo1:
    - {index: 0x6040, subindex: 0, bits: 16}
    - {index: 0x6071, subindex: 0, bits: 16}
  tpdo1:
    - {index: 0x6041, subindex: 0, bits: 16}
    - {index: 0x606C, subindex: 0, bits: 32}
    - {index: 0x6077, subindex: 0, bits: 16}

# --- timeouts (ms, 1..600000) ------------------------------------------------------------------
timeouts:
  boot_up_ms: 10000   # NMT reset communication -> boot-up (some drives take seconds)
  sdo_ms: 1000        # each SDO request -> its answer
  state_step_ms: 2000 # each CiA 402 state on the way up (and down); also the first TPDO1
