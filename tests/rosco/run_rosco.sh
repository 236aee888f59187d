#!/usr/bin/env bash
# NREL's ROSCO controller, a Bladed-style DISCON library we did not write, in the loop: built
# from ../shared/third_party/rosco/ with Debian's gfortran, then the NREL 5-MW case from ROSCO's
# own DISCON.IN and Cp table, on the Table 1 bench (CANopen, wtsim simulate), in steady wind at
# 8, 14 and 25 m/s against OpenFAST's steady states with the baseline controller: rotor speed
# within 2 %, electrical power within 4 % below rated and 1.5 % above (ROSCO is tuned otherwise
# than the baseline: TSR tracking below rated, its own PI above). Then 18 m/s of class B
# turbulence: the run completes. Skipped (77) with the reason when the source is not there.
#   tests/rosco/run_rosco.sh BUILD_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
root=$(cd "$(dirname "$0")/../.." && pwd)
rosco=${WTSIM_ROSCO_DIR:-$root/../shared/third_party/rosco}
if [ ! -f "$rosco/rosco/controller/CMakeLists.txt" ] || [ ! -f "$rosco/NREL-5MW/DISCON.IN" ]; then
  echo "SKIP: no ROSCO source at $rosco (rosco/controller/CMakeLists.txt, NREL-5MW/DISCON.IN)"
  exit 77
fi
command -v gfortran >/dev/null || { echo "FAIL: gfortran is not installed (tools/install-deps test)"; exit 1; }
work=$build/rosco
mkdir -p "$work"
cmake -S "$rosco/rosco/controller" -B "$work/build" -DCMAKE_BUILD_TYPE=Release >"$work/configure.log" 2>&1 \
  || { cat "$work/configure.log"; echo "FAIL: ROSCO's configure"; exit 1; }
cmake --build "$work/build" -j "$(nproc)" >"$work/build.log" 2>&1 \
  || { cat "$work/build.log"; echo "FAIL: ROSCO's build"; exit 1; }
lib=$work/build/libdiscon.so
# The 5-MW turbine file with ROSCO as its controller.
sed "s|nrel-5mw/Cp_Ct_Cq|$root/config/turbines/nrel-5mw/Cp_Ct_Cq|" "$root/config/turbines/nrel-5mw.yaml" >"$work/turbine.yaml"
printf 'controller:\n  type: discon\n  library: %s\n  infile: %s\n' "$lib" "$rosco/NREL-5MW/DISCON.IN" >>"$work/turbine.yaml"
cd "$work"  # ROSCO writes its files here
# A sanitized build: ROSCO's own allocations are its (lsan.supp; the slow unwinder, as ROSCO is
# built without frame pointers).
export LSAN_OPTIONS="suppressions=$root/tests/rosco/lsan.supp:fast_unwind_on_malloc=0${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
fail=0
run() {  # name args...
  local name=$1
  shift
  "$build/src/wtsim" simulate "$root/config/scenarios/nrel-5mw.yaml" --set turbine="$work/turbine.yaml" \
    --out "$work/$name" "$@" >"$work/$name.log" 2>&1 || { cat "$work/$name.log"; echo "FAIL: $name: wtsim simulate"; fail=1; return 1; }
}
for point in "8 9.00 1681 0.04 0.0" "14 12.1 5000 0.015 8.13" "25 12.1 5000 0.015 23.05"; do
  set -- $point
  run "steady$1" --set wind.type=constant --set wind.mean_mps="$1" --set duration_s=200 || continue
  python3 - "$work/steady$1/telemetry.csv" "$1" "$2" "$3" "$4" "$5" <<'PY' || fail=1
import csv, math, sys
path, wind, rpm_want, kw_want, tol, pitch_ref = (sys.argv[1], float(sys.argv[2]), float(sys.argv[3]),
                                                 float(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6]))
rows = list(csv.DictReader(open(path)))[-250:]  # the last 10 s
w = sum(float(r["speed_radps"]) for r in rows) / len(rows)
rpm = w / 97.0 * 60.0 / (2.0 * math.pi)
kw = sum(0.944 * float(r["generator_torque_nm"]) * 500.0 * float(r["speed_radps"]) for r in rows) / len(rows) / 1000.0
pitch = sum(float(r["pitch_deg"]) for r in rows) / len(rows)  # reported, not held: ROSCO's own tuning
ok_rpm = abs(rpm - rpm_want) <= 0.02 * rpm_want
ok_kw = abs(kw - kw_want) <= tol * kw_want
print(f"{'ok  ' if ok_rpm and ok_kw else 'FAIL'} ROSCO at {wind:g} m/s: rotor {rpm:.3f} rpm (OpenFAST, baseline: {rpm_want}), "
      f"power {kw:.1f} kW ({kw_want:g}, within {100 * tol:g} %), pitch {pitch:.2f} deg ({pitch_ref:g})")
sys.exit(0 if ok_rpm and ok_kw else 1)
PY
done
if run turbulent --set duration_s=200; then
  python3 -c "import json,sys; j=json.load(open('$work/turbulent/summary.json')); m=j.get('metrics', j); s=m.get('stable'); print(('ok  ' if s else 'FAIL') + ' ROSCO at 18 m/s, class B: stable', s); sys.exit(0 if s else 1)" || fail=1
fi
[ $fail -eq 0 ] && echo "ROSCO: all checks passed"
exit $fail
