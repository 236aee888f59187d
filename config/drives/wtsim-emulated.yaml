# The emulated drive: wtsim-emulator's CiA 402 drive at node 1, the motor that plays the
# turbine's rotor on the bench, in cyclic synchronous torque (CST). The controller's CANopen
# master reads this file (include/wtsim/config/drive_file.hpp lists every key; see
# template-real-drive.yaml for a real drive). The values must agree with the emulator's object
# dictionary (its EDS): verify_rated_torque reads 0x6076 back and stops the start-up if it differs.
name: wtsim emulated drive
node_id: 1
rated_torque_nm: 100.0      # 0x6076 = 100000 mN m: the reference of every per-thousand torque;
                            # 1 per thousand = 0.1 N m on the wire
max_torque_permille: 4000   # targets clamped to +-400 N m (the bench's protection limit)
velocity_unit_rpm: 0.001    # one 0x606C unit = 0.001 min^-1 (1.05e-4 rad/s)
heartbeat_ms: 100           # written to the drive's 0x1017
consumer_heartbeat_ms: 300  # the master declares the drive lost after 300 ms without one
verify_rated_torque: true
verify_velocity_unit: true   # 0x60A9 = 0xFDB44700: 10^-3 min^-1
pdo_mapping: default        # RPDO1 controlword + target torque, TPDO1 statusword + velocity
                            # actual + torque actual: the emulator's own mapping
timeouts:
  boot_up_ms: 5000          # NMT reset communication -> boot-up
  sdo_ms: 500               # each SDO request -> its answer
  state_step_ms: 1000       # each CiA 402 state on the way to Operation enabled (and back)
