#!/bin/sh
# v4l2: lensletd with the v4l2 camera on two vivid instances, each looping
# what v4l2feed plays into its video output back to its capture node: Y16
# depth (millimetres) on /dev/video0, YUYV colour on /dev/video2.
. /cases/lib.sh
modprobe bochs
modprobe vivid n_devs=2 node_types=0x101,0x101 num_inputs=1,1 input_types=0x3,0x3 \
  num_outputs=1,1 output_types=0x1,0x1
n=0; while { [ ! -e /dev/video3 ] || [ ! -e /dev/dri/card0 ]; } && [ $n -lt 100 ]; do sleep 0.1; n=$((n + 1)); done
for v in 0 1 2 3; do echo "VMTEST_SAY video$v: $(cat /sys/class/video4linux/video$v/name)"; done
check "video0 is vivid 0's capture node" [ "$(cat /sys/class/video4linux/video0/name)" = vivid-000-vid-cap ]
check "video2 is vivid 1's capture node" [ "$(cat /sys/class/video4linux/video2/name)" = vivid-001-vid-cap ]
W=640
H=480
/data/v4l2feed /dev/video0 /dev/video1 Y16 $W $H /data/depth.raw >/tmp/feed-depth.log 2>&1 &
/data/v4l2feed /dev/video2 /dev/video3 YUYV $W $H /data/color.raw >/tmp/feed-color.log 2>&1 &
check "the depth feeder streams" wait_for /tmp/feed-depth.log streaming 30
check "the colour feeder streams" wait_for /tmp/feed-color.log streaming 30
cat /tmp/feed-depth.log /tmp/feed-color.log
# A plain uAPI capture first: the driver's side alone.
/data/v4l2grab /dev/video0 Y16 $W $H 3 /data/depth.raw 30
check "a plain capture of video0 gets the depth frame back byte-equal" [ $? -eq 0 ]
/data/v4l2grab /dev/video2 YUYV $W $H 3 /data/color.raw 30
check "a plain capture of video2 gets the colour frame back byte-equal" [ $? -eq 0 ]
lensletd --config /data/v4l2.toml >/tmp/lensletd.log 2>&1 &
pid=$!
if ! wait_for /tmp/lensletd.log 'ready:' 180; then
  echo "VMTEST_CHECK fail lensletd says ready"
  send_file lensletd.log /tmp/lensletd.log
  exit 1
fi
check "the press of preset3 took effect" wait_for /tmp/lensletd.log 'button preset3' 60
host screendump-until-eia v4l2-running 150
check "the host saw the offline EIA on the screen ($reply)" [ "$reply" = ok ]
kill -TERM $pid
wait $pid
rc=$?
check "lensletd exits 0 after SIGTERM (got $rc)" [ "$rc" -eq 0 ]
send_file lensletd.log /tmp/lensletd.log
