#!/bin/sh
# The staged install (DESTDIR) stands on its own: the installed `lenslet
# bench` renders the installed frame with the installed camera file, and the
# installed `lensletd --sim` reads the simulated Kinect v2's camera file from
# the installed tree, not from the source tree beside the build.
#
#   sh install_test.sh <cmake> <build dir>
#
# Prints `ok - <what>` or `not ok - <what>` per check, then
# `N passed, M failed` as the last line; exits 1 if any check failed.
set -u
if [ $# -ne 2 ]; then
  echo "usage: $0 <cmake> <build dir>" >&2
  exit 2
fi
CMAKE=$1
BUILD=$2
TMP=$(mktemp -d "${TMPDIR:-/tmp}/lenslet_install.XXXXXX") || exit 1
trap 'rm -rf "$TMP"' EXIT

passed=0
failed=0
check() {  # check <what> <command...>
  what=$1
  shift
  if "$@"; then
    passed=$((passed + 1))
    echo "ok - $what"
  else
    failed=$((failed + 1))
    echo "not ok - $what"
  fi
}

STAGE=$TMP/stage
DESTDIR=$STAGE "$CMAKE" --install "$BUILD" --prefix /usr > "$TMP/install.log" 2>&1
code=$?
check "cmake --install into DESTDIR exits 0 (got $code)" [ "$code" -eq 0 ]
SHARE=$STAGE/usr/share/lenslet
check "the benchmark frame and its licence are installed" \
  [ -f "$SHARE/rgbd/kinect2-overhead/depth_0_mm.png" -a -f "$SHARE/rgbd/kinect2-overhead/LICENSE" ]
check "the camera files are installed" [ -f "$SHARE/cameras/kinect2-196605135147.toml" ]

"$STAGE/usr/bin/lenslet" bench --frames 1 > "$TMP/bench.out" 2> "$TMP/bench.err"
code=$?
check "the installed lenslet bench exits 0 (got $code)" [ "$code" -eq 0 ]
check "... rendering the installed frame with the installed camera file" \
  grep -q "^# frame $SHARE/rgbd/kinect2-overhead, camera $SHARE/cameras/kinect2-overhead.toml$" \
  "$TMP/bench.out"

cat > "$TMP/unit.toml" <<'TOML'
[lens_array]
count_x = 6
count_y = 6
[panel]
width_px = 640
height_px = 480
[camera.sim.kinect2]
render_color = false
TOML
"$STAGE/usr/sbin/lensletd" --sim --config "$TMP/unit.toml" --frames 1 > "$TMP/run.log" 2>&1
code=$?
check "the installed lensletd --sim shows a frame (got $code)" [ "$code" -eq 0 ]
# Spoil the installed camera file: the run must now fail on that very file.
printf '[depth]\nwidth = "spoilt"\n' > "$SHARE/cameras/kinect2-196605135147.toml"
"$STAGE/usr/sbin/lensletd" --sim --config "$TMP/unit.toml" --frames 1 > "$TMP/spoilt.log" 2>&1
code=$?
check "... and it reads the simulated Kinect v2's camera file from the install (exit $code)" \
  sh -c "[ $code -eq 78 ] && grep -q '$SHARE/cameras/kinect2-196605135147.toml' '$TMP/spoilt.log'"

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
