#!/bin/sh
# The main job: installs what is missing, builds, then renders the EIA of a
# real Kinect v2 frame (polygon model and the point-cloud baseline) with the
# default configuration and reconstructs it by CIIR at each depth preset.
# Usage: scripts/run.sh [OUTPUT_DIR]   (default: out/)
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-"$root/out"}
"$root/scripts/setup-debian.sh"
"$root/scripts/build.sh"
lenslet=${LENSLET_BUILD_DIR:-"$root/build"}/tools/lenslet/lenslet
frame="$root/../shared/data/rgbd/kinect2-overhead"
mkdir -p "$out"

for method in polygon points; do
  mesh_option=""
  [ "$method" = polygon ] && mesh_option="--mesh-out $out/model.ply"
  # shellcheck disable=SC2086
  "$lenslet" render --config "$root/config/lenslet.toml" \
    --camera "$root/config/cameras/kinect2-overhead.toml" \
    --depth "$frame/depth_0_mm.png" --color "$frame/color_0.png" \
    --method "$method" --preset 43 \
    --out "$out/eia-$method.png" --panel-out "$out/panel-$method.png" $mesh_option
  for z in 32 43 53; do
    "$lenslet" ciir --config "$root/config/lenslet.toml" --eia "$out/eia-$method.png" --z "$z" \
      --out "$out/ciir-$method-${z}mm.png"
  done
done
printf 'point cloud against polygon, CIIR at 43 mm: '
"$lenslet" psnr "$out/ciir-points-43mm.png" "$out/ciir-polygon-43mm.png"
echo "Lenslet wrote its EIAs, panel images, CIIR reconstructions and model.ply to $out"
