#!/bin/sh
# Configures and builds Lenslet into build/ (or $LENSLET_BUILD_DIR).
# Extra arguments go to the CMake configure step, e.g. -DLENSLET_SANITIZE=address.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${LENSLET_BUILD_DIR:-"$root/build"}
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=${LENSLET_BUILD_TYPE:-Release} "$@" >/dev/null
cmake --build "$build" -j"$(nproc)"
