#!/bin/sh
# The main job: installs what is missing, builds, then runs the kiosk
# service lensletd on its simulated hardware (simulated Kinect v2, panel
# and buttons, in simulated time) for 48 frames while a scripted visitor
# presses the preset buttons, and writes what the panel showed.
# Usage: scripts/run.sh [OUTPUT_DIR]   (default: out/)
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-"$root/out"}
"$root/scripts/setup-debian.sh"
"$root/scripts/build.sh"
build=${LENSLET_BUILD_DIR:-"$root/build"}
rm -rf "$out/lensletd"
mkdir -p "$out/lensletd"

"$build/firmware/lensletd" --sim --config "$root/config/lenslet.toml" \
  --scene visitor --frames 48 --buttons "$root/sim/buttons/demo.txt" \
  --dump "$out/lensletd" --dump-every 8

echo "lensletd showed 48 frames; every 8th is in $out/lensletd:"
echo "  panel-NNNNNN.png (the whole 3840x2160 panel) and eia-NNNNNN.png (the lens-array region)"
