#!/bin/sh
# Installs what is missing, builds, and runs the whole test suite.
# LENSLET_SANITIZE=address|thread builds into build-<sanitizer>/ instead and
# runs the tests that the sanitizer is meant for.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/setup-debian.sh"
sanitize=${LENSLET_SANITIZE:-}
if [ -n "$sanitize" ]; then
  export LENSLET_BUILD_DIR="$root/build-$sanitize"
  export LENSLET_BUILD_TYPE=RelWithDebInfo
  export LENSLET_BUILD_TARGETS="lenslet_unit_tests lenslet lensletd lenslet_kinect1_fakenect_test lenslet_kinect2_hardware_test"
  "$root/scripts/build.sh" -DLENSLET_SANITIZE="$sanitize"
else
  "$root/scripts/build.sh"
fi
build=${LENSLET_BUILD_DIR:-"$root/build"}
cd "$build"
# TSan: the threaded code (pool, renderers, the ray scene, every HAL backend,
# the render worker and the service's loop with it). Debian's Embree
# and TBB are not instrumented; tests/sanitizers/tsan.supp silences their
# internals.
if [ "$sanitize" = thread ]; then
  # ignore_noninstrumented_modules: accesses made inside Embree, TBB and
  # libstdc++ (no TSan instrumentation) are not judged; ours still are.
  export TSAN_OPTIONS="suppressions=$root/tests/sanitizers/tsan.supp halt_on_error=1 ignore_noninstrumented_modules=1"
  # The service's CIIR focus test is left to the plain and ASan runs: it is
  # a sweep of the same loop, ten times slower under TSan.
  ctest --output-on-failure -j2 -R 'ThreadPool|PointCloudEia|PolygonEia|RayScene|Hal|SimWorld|Firmware' \
    -E 'PresetButtonsMoveTheSharpestPlane|SimWorldFlicker'
elif [ "$sanitize" = address ]; then
  # Everything but the evaluation, the per-ISA reruns and the flicker
  # measurement, which the plain run covers (3x slower here), and the VM tier.
  ctest --output-on-failure -j"$(nproc)" -E 'lenslet_eval_quick|embree_isa_|SimWorldFlicker' -LE vm
else
  # The VM tier (label vm) runs on its own: scripts/vm-test.sh.
  ctest --output-on-failure -j"$(nproc)" -LE vm
fi
