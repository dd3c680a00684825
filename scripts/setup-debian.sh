#!/bin/sh
# Installs every Debian 12 package that Lenslet's build, tests and tools need.
# Idempotent: apt-get skips what is already there. Run as root (or via sudo).
# Arguments name further packages that one script needs (scripts/fuzz.sh:
# clang and libFuzzer's runtime).
set -eu

PACKAGES="
  build-essential cmake pkg-config clang-format
  libembree-dev libopencv-dev libtomlplusplus-dev libspdlog-dev libfmt-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libgpiod-dev libdrm-dev libusb-1.0-0-dev libv4l-dev libfreenect-dev libfreenect-bin
  libsystemd-dev libturbojpeg0-dev libpng-dev libfreetype-dev fonts-dejavu-core
"
PACKAGES="$PACKAGES $*"

if [ "$(id -u)" -ne 0 ]; then
  SUDO=sudo
else
  SUDO=
fi

missing=""
for p in $PACKAGES; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing="$missing $p"
  fi
done

if [ -z "$missing" ]; then
  echo "setup: all packages already installed"
  exit 0
fi

echo "setup: installing$missing"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
# shellcheck disable=SC2086
$SUDO apt-get install -y -q --no-install-recommends $missing
echo "setup: done"
