# The emulated generator: wtsim-emulator's second CiA 402 drive at node 2, on the same shaft as
# the drive of wtsim-emulated.yaml, taking the generator torque of the turbine's law in cyclic
# synchronous torque. Same keys as wtsim-emulated.yaml (include/wtsim/config/drive_file.hpp).
name: wtsim emulated generator
node_id: 2
rated_torque_nm: 100.0      # 0x6076 = 100000 mN m; 1 per thousand = 0.1 N m
max_torque_permille: 4000   # +-400 N m
velocity_unit_rpm: 0.001
heartbeat_ms: 100
consumer_heartbeat_ms: 300
verify_rated_torque: true
verify_velocity_unit: true   # 0x60A9 = 0xFDB44700: 10^-3 min^-1
pdo_mapping: default
timeouts:
  boot_up_ms: 5000
  sdo_ms: 500
  state_step_ms: 1000
