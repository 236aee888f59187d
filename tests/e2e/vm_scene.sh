# Sourced by the VM scene runners (run_identify_vm.sh, run_campaign_vm.sh, run_third_party_vm.sh,
# run_faults_vm.sh): vm_scene SCENE BUILD_DIR [--kernel stock|rt] [--out DIR] runs tests/e2e/SCENE
# (busybox sh) inside vcan-setup/vm-run and leaves, for the runner's host-side steps, root (the
# repository), build (BUILD_DIR) and out (DIR, or a temporary directory removed on exit) set. With
# --kernel rt, uname -v must say PREEMPT_RT. VM_SCENE_TIMEOUT: vm-run's --timeout in seconds (600).
# VM_SCENE_FILES: paths (space-separated) for vm-run --file (in the VM as /wtsim/files/NAME).
vm_scene() {
  local scene=$1 usage
  usage="usage: $(basename "$0") BUILD_DIR [--kernel stock|rt] [--out DIR]"
  shift
  root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
  [ $# -ge 1 ] || { echo "$usage" >&2; exit 2; }
  build=$1
  shift
  local kernel=stock keep=""
  while [ $# -gt 0 ]; do
    case "$1" in
      --kernel) kernel=$2; shift 2 ;;
      --out) keep=$2; shift 2 ;;
      *) echo "$usage" >&2; exit 2 ;;
    esac
  done
  if [ -n "$keep" ]; then
    out=$keep
    mkdir -p "$out"
  else
    out=$(mktemp -d /tmp/wtsim-vm-scene.XXXXXX)
    trap 'rm -rf "$out"' EXIT
  fi
  local files=() f
  for f in ${VM_SCENE_FILES:-}; do files+=(--file "$f"); done
  "$root/vcan-setup/vm-run" --kernel "$kernel" --build "$build/src" --timeout "${VM_SCENE_TIMEOUT:-600}" --out "$out" ${files[@]+"${files[@]}"} -- \
    "uname -v > \$WTSIM_OUT/uname; $(cat "$root/tests/e2e/$scene")"
  echo "kernel: $(cat "$out/uname")"
  if [ "$kernel" = rt ] && ! grep -q PREEMPT_RT "$out/uname"; then
    echo "FAIL: --kernel rt booted a kernel whose uname -v lacks PREEMPT_RT"
    exit 1
  fi
}
