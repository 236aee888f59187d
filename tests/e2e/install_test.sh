#!/usr/bin/env bash
# cmake --install lays out programs, /etc defaults, units and vcan-setup; a CPack Debian package
# builds from the same rules with Debian's paths.
set -eu
build=$1
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
cmake --install "$build" --prefix "$work/p" >/dev/null
for f in bin/wtsim bin/wtsim-controller bin/wtsim-emulator etc/wtsim/scenarios/table1.yaml \
         etc/wtsim/can/wtsim.dbc etc/wtsim/can/wtsim-drive.eds lib/systemd/system/wtsim.target \
         lib/systemd/system/wtsim-controller.service lib/systemd/system/wtsim-emulator.service \
         lib/sysusers.d/wtsim.conf lib/systemd/network/80-vcan0.netdev \
         lib/modules-load.d/wtsim-can.conf share/wtsim/vcan-setup/vm-run \
         share/wtsim/plot_campaign.py; do
  [ -e "$work/p/$f" ] || fail "not installed: $f"
done
grep -q "ExecStart=$work/p/bin/wtsim-controller --config $work/p/etc/wtsim/scenarios/table1.yaml" \
  "$work/p/lib/systemd/system/wtsim-controller.service" || fail "unit paths not those installed"
(cd "$build" && cpack -G DEB -B "$work/deb" >/dev/null) || fail "cpack"
deb=$(ls "$work"/deb/wtsim_*.deb)
list=$(dpkg-deb -c "$deb" | awk '{print $6}')
for f in ./usr/bin/wtsim-controller ./etc/wtsim/scenarios/table1.yaml \
         ./usr/lib/systemd/system/wtsim.target ./usr/share/wtsim/vcan-setup/setup; do
  grep -qx "$f" <<<"$list" || fail "package lacks $f"
done
dpkg-deb --fsys-tarfile "$deb" | tar xO ./usr/lib/systemd/system/wtsim-emulator.service \
  | grep -q "ExecStart=/usr/bin/wtsim-emulator --config /etc/wtsim/scenarios/table1.yaml" \
  || fail "packaged unit does not name /usr/bin and /etc/wtsim"
dpkg-deb -I "$deb" conffiles | grep -q /etc/wtsim/scenarios/table1.yaml || fail "no conffiles"
echo "1 passed, 0 failed"
