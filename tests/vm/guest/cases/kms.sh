#!/bin/sh
# kms: lensletd on the kernel's bochs-drm at 3840x2160 (atomic), the replay
# camera playing one recorded frame, the simulated buttons pressing preset3.
. /cases/lib.sh
modprobe bochs
check "the DRM card appears" wait_for /proc/devices drm 10
n=0; while [ ! -e /dev/dri/card0 ] && [ $n -lt 100 ]; do sleep 0.1; n=$((n + 1)); done
check "/dev/dri/card0 exists" [ -e /dev/dri/card0 ]
# Text on the console, to see it come back after the service.
printf '\n  Lenslet VM tier: the console before lensletd\n' >/dev/tty1
sleep 1
host screendump kms-before
lensletd --config /data/kms.toml --replay /data/rec >/tmp/lensletd.log 2>&1 &
pid=$!
check "lensletd says ready" wait_for /tmp/lensletd.log 'ready:' 120
check "the press of preset3 took effect" wait_for /tmp/lensletd.log 'button preset3' 60
# The host takes screendumps until the lens array shows the offline EIA
# (the frame after the press), for at most 120 s.
host screendump-until-eia kms-running 120
check "the host saw the offline EIA on the screen ($reply)" [ "$reply" = ok ]
# Losing the mode: the connector forced off through its sysfs status (the
# kernel re-probes it, drops its modes and sends a hotplug uevent), then
# given back to detection. The service's 1 s link check sees both.
status=$(ls /sys/class/drm/card0-*/status | head -n 1)
mountpoint -q /sys/kernel/debug || mount -t debugfs debugfs /sys/kernel/debug
# crtc_active 0|1: until the kernel's atomic state has the CRTC so, for 10 s.
crtc_active() {
  n=0
  while ! grep -q "active=$1" "$state" && [ $n -lt 50 ]; do sleep 0.2; n=$((n + 1)); done
  grep -q "active=$1" "$state"
}
check "the connector has a sysfs status ($status)" [ -w "$status" ]
echo off >"$status"
check "the connector reads disconnected" [ "$(cat "$status")" = disconnected ]
check "lensletd sees the panel go" wait_for /tmp/lensletd.log 'panel disconnected' 10
# qemu's bochs-display keeps showing the last frame with the CRTC off, so
# the kernel's atomic state (debugfs) says whether the service switched it off.
state=/sys/kernel/debug/dri/0/state
check "the CRTC goes off" crtc_active 0
echo detect >"$status"
check "the connector reads connected again" [ "$(cat "$status")" = connected ]
check "lensletd sets the mode again" wait_for /tmp/lensletd.log 'panel back, mode' 10
check "the CRTC is on again" crtc_active 1
host screendump-until-eia kms-back 60
check "the host saw the offline EIA on the screen again ($reply)" [ "$reply" = ok ]
kill -TERM $pid
wait $pid
rc=$?
check "lensletd exits 0 after SIGTERM (got $rc)" [ "$rc" -eq 0 ]
sleep 1
host screendump kms-after
send_file lensletd.log /tmp/lensletd.log
