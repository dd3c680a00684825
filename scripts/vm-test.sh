#!/bin/sh
# The VM tier: the real lensletd against the kernel's own KMS, V4L2 and GPIO
# drivers and under real systemd, in qemu (docs/vm-tier.md).
#
#   scripts/vm-test.sh [CASE...] [--keep DIR]     # cases: kms v4l2 gpio systemd
#
# Builds first (scripts/build.sh), installs what it needs with apt, caches
# the kernel and the images under build/vm/. One line per case:
# case=<name> result=pass|fail|skip seconds=<n>. Exits 1 if a case failed,
# 77 if every case skipped.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${LENSLET_BUILD_DIR:-"$root/build"}
if [ -z "${LENSLET_VM_NO_BUILD:-}" ]; then
  "$root/scripts/setup-debian.sh"
  "$root/scripts/build.sh"
fi
exec python3 "$root/tests/vm/vmtest.py" --build "$build" "$@"
