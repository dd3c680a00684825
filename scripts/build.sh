#!/bin/sh
# Configures and builds Lenslet into build/ (or $LENSLET_BUILD_DIR).
# Extra arguments go to the CMake configure step, e.g. -DLENSLET_SANITIZE=address.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${LENSLET_BUILD_DIR:-"$root/build"}
# Where ccache is installed (CMake uses it then), let checkouts in different
# folders share objects: paths are hashed relative to the checkout.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$root}"
export CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-true}"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=${LENSLET_BUILD_TYPE:-Release} "$@" >/dev/null
# LENSLET_BUILD_TARGETS limits the build (e.g. the sanitizer runs).
if [ -n "${LENSLET_BUILD_TARGETS:-}" ]; then
  # shellcheck disable=SC2086
  cmake --build "$build" -j"$(nproc)" --target $LENSLET_BUILD_TARGETS
else
  cmake --build "$build" -j"$(nproc)"
fi
