#!/usr/bin/env bash
# vm-run --forward: a server in the VM (busybox httpd on 8080) answers on the host's
# 127.0.0.1:PORT, from 10.0.2.2 (qemu's user networking) as the VM sees it; inside, 127.0.0.1
# works too and WTSIM_VM_FORWARD=1; a bad --forward exits 2 with a message naming the option.
set -u
root=$(cd "$(dirname "$0")/../.." && pwd)
build=$1
vmrun="$root/vcan-setup/vm-run"
work=$(mktemp -d)
vm=""
# vm-run runs in a process group of its own (set -m below) so that a failing test stops its qemu too.
cleanup() { [ -n "$vm" ] && kill -- -"$vm" 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "FAIL: $*"; [ -f "$work/vm.log" ] && sed 's/^/  vm-run: /' "$work/vm.log"; exit 1; }

# Usage errors come before any boot.
for bad in 8080 0:8080 8080:65536 x:8080 8080:; do
  msg=$("$vmrun" --build "$build" --forward "$bad" -- true 2>&1); rc=$?
  [ $rc -eq 2 ] || fail "--forward '$bad': exit $rc, expected 2"
  grep -q -e '--forward' <<<"$msg" || fail "--forward '$bad': message does not name the option: $msg"
done

# A free port now; qemu binds it a moment later (a race, but only with this machine's other work).
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
token=$(od -An -tx1 -N16 /dev/urandom | tr -d ' \n')
# In the VM: serve the token, fetch it once over lo, then serve until the host has fetched
# /done (its marker that it got the token), 180 s at most (slow software emulation included).
cmd=$(cat <<EOF
echo "fwd=\${WTSIM_VM_FORWARD-}" > \$WTSIM_OUT/env
mkdir -p /tmp/www && echo $token > /tmp/www/token.txt
httpd -f -vv -p 8080 -h /tmp/www 2> /tmp/httpd.log & h=\$!
i=0
until wget -q -O \$WTSIM_OUT/local.txt http://127.0.0.1:8080/token.txt || [ \$i -ge 50 ]; do
  sleep 0.1; i=\$((i + 1))
done
i=0
until grep -q 'url:/done' /tmp/httpd.log || [ \$i -ge 1800 ]; do sleep 0.1; i=\$((i + 1)); done
kill \$h; cp /tmp/httpd.log \$WTSIM_OUT/httpd.log
EOF
)
start=$(date +%s.%N)
set -m
"$vmrun" --build "$build" --forward "$port:8080" --timeout 300 --out "$work/out" -- "$cmd" \
  > "$work/vm.log" 2>&1 &
vm=$!
set +m
# Poll until the token comes back, the VM is gone, or 240 s (boot under software emulation can
# take ~30 s on a loaded machine); before the VM's server listens, qemu resets the connection.
got="" deadline=$((SECONDS + 240))
while [ $SECONDS -lt $deadline ] && kill -0 "$vm" 2>/dev/null; do
  body=$(curl -s --max-time 5 "http://127.0.0.1:$port/token.txt") && [ "$body" = "$token" ] \
    && { got=$(date +%s.%N); break; }
  sleep 0.2
done
[ -n "$got" ] || fail "the token never came back through 127.0.0.1:$port"
# The marker; repeated while the VM runs in case one request is lost.
while kill -0 "$vm" 2>/dev/null; do
  curl -s --max-time 5 "http://127.0.0.1:$port/done" > /dev/null
  [ $SECONDS -lt $((deadline + 60)) ] || break
  sleep 0.5
done
wait "$vm"; rc=$?; vm=""
end=$(date +%s.%N)
[ $rc -eq 0 ] || fail "vm-run exited $rc, expected 0"
grep -q "^fwd=1$" "$work/out/env" || fail "WTSIM_VM_FORWARD not 1 in the VM: $(cat "$work/out/env" 2>/dev/null)"
[ "$(cat "$work/out/local.txt" 2>/dev/null)" = "$token" ] || fail "127.0.0.1:8080 inside the VM did not serve the token"
# busybox httpd logs the peer as [::ffff:10.0.2.2]:PORT (an IPv6 socket) or 10.0.2.2:PORT.
grep -Eq '(^|\[::ffff:)10\.0\.2\.2\]?:[0-9]+: url:/token\.txt' "$work/out/httpd.log" \
  || fail "the VM's server did not see the host's request from 10.0.2.2: $(cat "$work/out/httpd.log" 2>/dev/null)"
awk -v a="$start" -v g="$got" -v b="$end" \
  'BEGIN{printf "token through 127.0.0.1:%s after %.1f s (boot + fetch); vm-run done after %.1f s\n", "'"$port"'", g-a, b-a}'
echo "1 passed, 0 failed"
