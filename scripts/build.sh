#!/bin/sh
# Configures and builds Lenslet into build/ (or $LENSLET_BUILD_DIR).
# Extra arguments go to the CMake configure step, e.g. -DLENSLET_SANITIZE=address.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${LENSLET_BUILD_DIR:-"$root/build"}
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=${LENSLET_BUILD_TYPE:-Release} "$@" >/dev/null
# LENSLET_BUILD_TARGETS limits the build (e.g. the sanitizer runs).
if [ -n "${LENSLET_BUILD_TARGETS:-}" ]; then
  # shellcheck disable=SC2086
  cmake --build "$build" -j"$(nproc)" --target $LENSLET_BUILD_TARGETS
else
  cmake --build "$build" -j"$(nproc)"
fi
