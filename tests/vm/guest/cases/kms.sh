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
kill -TERM $pid
wait $pid
rc=$?
check "lensletd exits 0 after SIGTERM (got $rc)" [ "$rc" -eq 0 ]
sleep 1
host screendump kms-after
send_file lensletd.log /tmp/lensletd.log
