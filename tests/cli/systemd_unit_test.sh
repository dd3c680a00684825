#!/bin/sh
# Checks the installed unit as systemd reads it: `systemd-analyze verify` on
# systemd/lenslet.service as configured by CMake, with ExecStart pointing at
# the built lensletd (the installed path does not exist at test time).
# Skips (77) where systemd-analyze is missing.
#
#   sh systemd_unit_test.sh <configured lenslet.service> <lensletd binary>
set -u
UNIT=$1
LENSLETD=$2
command -v systemd-analyze > /dev/null 2>&1 || { echo "systemd-analyze not found: skipped"; exit 77; }
TMP=$(mktemp -d "${TMPDIR:-/tmp}/lenslet_unit.XXXXXX") || exit 1
trap 'rm -rf "$TMP"' EXIT
sed "s|^ExecStart=[^ ]*|ExecStart=$LENSLETD|" "$UNIT" > "$TMP/lenslet.service"
passed=0
failed=0
if out=$(systemd-analyze verify "$TMP/lenslet.service" 2>&1) && [ -z "$out" ]; then
  passed=$((passed + 1)); echo "ok - systemd-analyze verify finds nothing to complain about"
else
  failed=$((failed + 1)); echo "not ok - systemd-analyze verify:"; echo "$out" | sed 's/^/#   /'
fi
for key in "Type=notify" "WatchdogSec=" "Restart=on-failure" "RestartPreventExitStatus=78" \
  "DevicePolicy=closed" "DeviceAllow=char-drm rw" "DeviceAllow=char-usb_device rw" \
  "DeviceAllow=char-gpiochip rw" "User=lenslet"; do
  if grep -q "^$key" "$UNIT"; then
    passed=$((passed + 1)); echo "ok - unit has $key"
  else
    failed=$((failed + 1)); echo "not ok - unit has $key"
  fi
done
if grep -q "^PrivateDevices=yes" "$UNIT"; then
  failed=$((failed + 1)); echo "not ok - no PrivateDevices=yes (it would hide /dev/dri, USB and GPIO)"
else
  passed=$((passed + 1)); echo "ok - no PrivateDevices=yes"
fi
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
