# Runs inside vcan-setup/vm-run (busybox sh, vcan0 up, wtsim on PATH, outputs to $WTSIM_OUT).
# The emulated drive (node 1) driven by a CANopen master that is not wtsim's controller: this
# script, with plain cansend frames only (NMT, SDO, SYNC, RPDO), following CiA 301 / CiA 402 and
# the drive's EDS (config/can/wtsim-drive.eds). candump records the whole session; every SDO
# answer is also waited for and saved, for tests/e2e/check_third_party.py on the host.
#
#   1. NMT reset communication of node 1, wait for its boot-up (701#00)
#   2. SDO uploads (expedited): 0x1000, 0x1018:01/02 and a few more; 0x1008 (segmented)
#   3. SDO download 0x6060 = 10 (CST)
#   4. TPDO1 remapped by CiA 301's sequence: 0x1800:01 bit 31 set, 0x1800:02 = 1, 0x1A00:00 = 0,
#      0x1A00:01 = 0x60410010 (statusword), 0x1A00:02 = 0x606C0020 (velocity actual),
#      0x1A00:00 = 2, 0x1800:01 = $NODEID+0x40000180 (the EDS's COB-ID, bit 31 clear); read back
#   5. NMT start, then cycles (RPDO1 201#<controlword LE16><target torque LE16>, then SYNC):
#      0x0000, 0x0006, 0x0007, 0x000F with target 0; 0x000F with target +100 per thousand
#      (10 N m: rated 100 N m) for about 2 s; target 0; 0x0007, 0x0006; NMT enter pre-operational
#
# Every object is written only where the EDS allows it (AccessType rw or rww), and the mapping
# only in pre-operational. The transmission type is written while the PDO is not valid (bit 31
# set), as CANopen tools do (it may be written at any time).
set -u
o=$WTSIM_OUT/third_party
mkdir -p $o
sdo_log=$o/sdo.txt
: > $sdo_log
failures=0
fail() { echo "third_party_master: $*"; echo "$*" >> $o/failures.txt; failures=$((failures + 1)); }

candump -L vcan0 > $o/candump.log &
dump=$!
sleep 0.3

# Node 1 only (can.generator_mode=none). The RPDO watchdog is off (emulator.watchdog_cycles=0):
# a shell's cansend timing is irregular under software emulation (a fork and exec per frame),
# and a late RPDO must not fault the drive; the script is the only master and the drive's
# heartbeat consumer (0x1016:01, node 16) never sees a heartbeat, so it never starts monitoring.
candump -L -n 1 -T 20000 vcan0,701:7FF > $o/power_on.txt &
wait_up=$!
sleep 0.2
wtsim-emulator --config config/scenarios/table1.yaml --interface vcan0 \
  --set can.generator_mode=none --set emulator.watchdog_cycles=0 \
  --summary-json $o/emulator.json > $o/emulator.out 2>&1 &
emu=$!
wait $wait_up
[ -s $o/power_on.txt ] || fail "the emulator sent nothing on 0x701 within 20 s"
sleep 0.3

# ---- NMT reset communication, boot-up ----
# Heartbeats (701#7F every 100 ms) share 0x701 with the boot-up: take the next 6 frames there
# (about 0.5 s) and look for 701#00 among them.
candump -L -n 6 -T 3000 vcan0,701:7FF > $o/boot_up.txt &
w=$!
sleep 0.15
cansend vcan0 000#8201
wait $w
grep -q ' 701#00$' $o/boot_up.txt || fail "no boot-up (701#00) after NMT reset communication"
sleep 0.2

# ---- SDO ----
# sdo NAME DATA: the request 601#DATA (8 bytes), then its answer on 0x581 (candump -n 1, 3 s
# timeout); "NAME|601#DATA|<the answer's candump -L line, or TIMEOUT>" goes to sdo.txt and the
# answer's 8 data bytes to $answer.
answer=""
sdo() {
  candump -L -n 1 -T 3000 vcan0,581:7FF > $o/sdo_answer.txt &
  sw=$!
  sleep 0.15
  cansend vcan0 601#$2
  wait $sw
  line=$(cat $o/sdo_answer.txt)
  if [ -z "$line" ]; then
    echo "$1|601#$2|TIMEOUT" >> $sdo_log
    fail "SDO $1 (601#$2): no answer within 3 s"
    answer=""
    return
  fi
  echo "$1|601#$2|$line" >> $sdo_log
  answer=${line#*#}
  case "$answer" in
    80*) fail "SDO $1 (601#$2) aborted: 581#$answer" ;;
  esac
}

# Expedited uploads (0x40): the identity and the EDS defaults.
sdo device_type 4000100000000000           # 0x1000
sdo vendor_id 4018100100000000             # 0x1018:01
sdo product_code 4018100200000000          # 0x1018:02
sdo producer_heartbeat 4017100000000000    # 0x1017
sdo supported_modes 4002650000000000       # 0x6502
sdo rated_torque 4076600000000000          # 0x6076
sdo si_unit_velocity 40A9600000000000      # 0x60A9
sdo max_torque 4072600000000000            # 0x6072
sdo tpdo1_cob_id 4000180100000000          # 0x1800:01 before the remapping
sdo tpdo1_map_count 40001A0000000000       # 0x1A00:00 before the remapping
# A segmented upload (0x1008, a visible string): initiate, then segments with the toggle bit
# until one says it is the last (command byte bit 0).
sdo device_name 4008100000000000
toggle=0
n=0
case "$answer" in
  41*)
    while [ $n -lt 8 ]; do
      n=$((n + 1))
      if [ $toggle = 0 ]; then req=6000000000000000; else req=7000000000000000; fi
      sdo device_name_segment_$n $req
      [ -n "$answer" ] || break
      cmd=${answer%"${answer#??}"}
      case "$cmd" in
        80) break ;;
        ?[13579BDFbdf]) break ;;  # c = 1: the last segment
      esac
      toggle=$((1 - toggle))
    done ;;
  *) fail "0x1008: no segmented upload initiate (581#$answer)" ;;
esac

# Modes of operation (rww, i8): CST; the display (ro) follows.
sdo mode_cst 2F6060000A000000              # 0x6060 = 10
sdo mode_display 4061600000000000          # 0x6061

# TPDO1 remapped (pre-operational), CiA 301's sequence.
sdo tpdo1_invalid 23001801810100C0         # 0x1800:01 = 0xC0000181 (bit 31: not valid)
sdo tpdo1_type 2F00180201000000            # 0x1800:02 = 1 (synchronous, every SYNC)
sdo tpdo1_map_clear 2F001A0000000000       # 0x1A00:00 = 0
sdo tpdo1_map_1 23001A0110004160           # 0x1A00:01 = 0x60410010 statusword
sdo tpdo1_map_2 23001A0220006C60           # 0x1A00:02 = 0x606C0020 velocity actual value
sdo tpdo1_map_count_2 2F001A0002000000     # 0x1A00:00 = 2
sdo tpdo1_valid 2300180181010040           # 0x1800:01 = 0x40000181 ($NODEID+0x40000180)
# Read back.
sdo tpdo1_map_count_rb 40001A0000000000
sdo tpdo1_map_1_rb 40001A0100000000
sdo tpdo1_map_2_rb 40001A0200000000
sdo tpdo1_cob_id_rb 4000180100000000
sdo tpdo1_type_rb 4000180200000000

# ---- NMT start, CST cycles ----
cansend vcan0 000#0101
sleep 0.2
# cycle CW TQ: RPDO1 (controlword, target torque: 2 bytes little-endian each, as hex), then SYNC;
# the drive actuates the RPDO at that SYNC and answers with TPDO1.
cycle() {
  cansend vcan0 201#$1$2
  cansend vcan0 080#
  sleep 0.04
}
cycles() {  # CW TQ N
  i=0
  while [ $i -lt $3 ]; do cycle $1 $2; i=$((i + 1)); done
}
now_cs() {  # centiseconds since boot, into $cs (no fork)
  read -r up rest < /proc/uptime
  cs=$((${up%.*} * 100 + 1${up#*.} - 100))
}
for_cs() {  # CW TQ CENTISECONDS MIN: cycles for about that long, and at least MIN of them
  now_cs
  end=$((cs + $3))
  i=0
  while [ $cs -lt $end ] || [ $i -lt $4 ]; do cycle $1 $2; i=$((i + 1)); now_cs; done
}
echo "== cycles: to Operation enabled"
cycles 0000 0000 3       # disable voltage: stays Switch on disabled
cycles 0600 0000 3       # shutdown: Ready to switch on
cycles 0700 0000 3       # switch on: Switched on
cycles 0F00 0000 3       # enable operation: Operation enabled
# Under software emulation a cycle takes about 0.2 s (each cansend is a fork and exec), so
# each phase also has a minimum number of cycles.
for_cs 0F00 0000 100 6   # 1 s at target 0: the speed is flat
echo "== cycles: +100 per thousand (10 N m)"
for_cs 0F00 6400 200 12  # 2 s at +100 per thousand
echo "== cycles: back to 0, disable"
for_cs 0F00 0000 150 8   # target 0: 0.18 s later the speed is flat again
cycles 0700 0000 3       # disable operation: Switched on
cycles 0600 0000 3       # shutdown: Ready to switch on
cansend vcan0 000#8001   # NMT enter pre-operational
sleep 0.5

kill -TERM $emu
wait $emu
echo $? > $o/emulator.rc
sleep 0.2
kill $dump
wait $dump 2>/dev/null
echo $failures > $o/script_failures
echo "== third-party master done ($failures problems seen by the script)"
