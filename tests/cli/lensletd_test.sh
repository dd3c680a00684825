#!/bin/sh
# End-to-end tests of the `lensletd` service on the simulated HAL (run by
# CTest as lensletd_cli): the scripted run and its dumps, exit codes,
# SIGTERM while rendering, SIGHUP with a broken and then a good file.
#
#   sh lensletd_test.sh <lensletd binary> <repo root> <lenslet binary>
#
# Prints `ok - <what>` or `not ok - <what>` per check, then
# `N passed, M failed` as the last line; exits 1 if any check failed.
set -u

if [ $# -ne 3 ]; then
  echo "usage: $0 <lensletd binary> <repo root> <lenslet binary>" >&2
  exit 2
fi
LENSLETD=$1
ROOT=$2
LENSLET=$3
TMP=$(mktemp -d "${TMPDIR:-/tmp}/lensletd_cli.XXXXXX") || exit 1
PID=
trap '[ -n "$PID" ] && kill -9 "$PID" 2>/dev/null; rm -rf "$TMP"' EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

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

# A small, quick unit: 10 x 10 lenses on a 1600 x 900 panel, the plane scene.
cat > "$TMP/unit.toml" <<'TOML'
[lens_array]
count_x = 10
count_y = 10
[panel]
width_px = 1600
height_px = 900
[camera.sim]
generator = "plane"
fps = 30.0
TOML

# "W x H" of a PNG, from its IHDR chunk (bytes 16..23, big-endian).
png_size() {
  od -An -tu1 -j16 -N8 "$1" | awk '{ printf "%d x %d", $3 * 256 + $4, $7 * 256 + $8 }'
}

# Waits up to $2 seconds for the log $1 to contain $3.
wait_for() {
  n=0
  while [ $n -lt $(($2 * 10)) ]; do
    grep -q "$3" "$1" 2>/dev/null && return 0
    sleep 0.1
    n=$((n + 1))
  done
  echo "# '$3' not in $1 after $2 s:" && sed 's/^/#   /' "$1" | tail -20
  return 1
}

# --- a scripted run with dumps ------------------------------------------------
printf '100 press preset1\n150 release preset1\n' > "$TMP/buttons.txt"
"$LENSLETD" --sim --config "$TMP/unit.toml" --frames 6 --buttons "$TMP/buttons.txt" \
  --dump "$TMP/dump" --dump-every 2 > "$TMP/run.log" 2>&1
code=$?
check "scripted --sim run exits 0 (got $code)" [ "$code" -eq 0 ]
check "every 2nd of 6 frames dumped, panel and EIA" \
  [ "$(ls "$TMP/dump" | tr '\n' ' ')" = "eia-000002.png eia-000004.png eia-000006.png panel-000002.png panel-000004.png panel-000006.png " ]
check "the panel dump is the whole panel (1600 x 900)" \
  [ "$(png_size "$TMP/dump/panel-000006.png")" = "1600 x 900" ]
check "the EIA dump is the lens-array region (280 x 280)" \
  [ "$(png_size "$TMP/dump/eia-000006.png")" = "280 x 280" ]
check "log lines carry syslog level prefixes" sh -c "grep -q '^<6>ready' '$TMP/run.log'"
check "the button press is logged with the preset it selected" \
  sh -c "grep -q 'button preset1 press: preset near (32 mm)' '$TMP/run.log'"

# --- a recording instead of the camera ------------------------------------------
"$LENSLET" record --camera sim --frames 4 --out "$TMP/visitor" > "$TMP/record.log" 2>&1
code=$?
check "lenslet record of the simulated camera exits 0 (got $code)" [ "$code" -eq 0 ]
"$LENSLETD" --sim --config "$TMP/unit.toml" --replay "$TMP/visitor" --frames 6 \
  --dump "$TMP/replayed" > "$TMP/replay.log" 2>&1
code=$?
check "lensletd --sim --replay plays it, looping past its 4 frames (got $code)" [ "$code" -eq 0 ]
check "... through the replay camera" sh -c "grep -q '^<6>camera replay, display sim' '$TMP/replay.log'"
check "... and shows 6 frames" [ -f "$TMP/replayed/eia-000006.png" ]

# --- exit codes ---------------------------------------------------------------
printf '[lens_array]\ncount_x = "ten"\n' > "$TMP/bad.toml"
"$LENSLETD" --sim --config "$TMP/bad.toml" --frames 1 > "$TMP/bad.log" 2>&1
code=$?
check "a bad configuration exits 78 (got $code)" [ "$code" -eq 78 ]
check "... naming file, line and key" \
  sh -c "grep -q 'bad.toml:2:11: lens_array.count_x = .ten.: wrong type (a string); allowed an integer' '$TMP/bad.log'"
printf '[camera]\nbackend = "nonesuch"\n' > "$TMP/nobackend.toml"
"$LENSLETD" --config "$TMP/nobackend.toml" > "$TMP/nobackend.log" 2>&1
code=$?
check "an unknown backend is a configuration error, 78 (got $code)" [ "$code" -eq 78 ]
"$LENSLETD" --frames 0 > /dev/null 2>&1
code=$?
check "bad usage exits 2 (got $code)" [ "$code" -eq 2 ]

# A mistake in a file that the configuration names is a configuration error
# too: exit 78 at once (systemd does not restart it), the log naming the file
# and the kind, and no device retries.
expect_config_error() {  # expect_config_error <what> <log> <pattern> <lensletd args...>
  what=$1
  log=$2
  pattern=$3
  shift 3
  "$LENSLETD" "$@" > "$log" 2>&1
  code=$?
  check "$what exits 78 (got $code)" [ "$code" -eq 78 ]
  check "... the log names it: $pattern" sh -c "grep -q '$pattern' '$log'"
  check "... as a configuration error, not retried" \
    sh -c "grep -q '(configuration error)' '$log' && ! grep -q 'retrying' '$log'"
}
printf 'name = "typo"\n[[object]]\ntype = "sphere"\nradius_mm = "big"\n' > "$TMP/typo-scene.toml"
expect_config_error "a typo in a scene file" "$TMP/scene.log" 'typo-scene.toml:4' \
  --sim --config "$TMP/unit.toml" --scene "$TMP/typo-scene.toml" --frames 1
printf '100 press preset1\n200 prss preset1\n' > "$TMP/typo-buttons.txt"
expect_config_error "a typo in a button script" "$TMP/buttons.log" 'typo-buttons.txt:2' \
  --sim --config "$TMP/unit.toml" --buttons "$TMP/typo-buttons.txt" --frames 1
printf '[depth]\nwidth = 640\nheigth = 480\n' > "$TMP/typo-camera.toml"
cat > "$TMP/v4l2.toml" <<TOML
[camera]
backend = "v4l2"
[camera.v4l2]
depth_device = "$TMP/no-video0"
color_device = "$TMP/no-video1"
camera_file = "typo-camera.toml"
[display]
backend = "sim"
[buttons]
backend = "none"
TOML
expect_config_error "a typo in the V4L2 camera_file" "$TMP/v4l2.log" 'typo-camera.toml:3' \
  --config "$TMP/v4l2.toml"
cp "$TMP/typo-camera.toml" "$TMP/typo-kinect.toml"
cat > "$TMP/simcam.toml" <<TOML
[camera.sim]
generator = "kinect2"
[camera.sim.kinect2]
camera_file = "typo-kinect.toml"
TOML
expect_config_error "a typo in the simulated Kinect v2's camera_file" "$TMP/simcam.log" \
  'typo-kinect.toml:3' --sim --config "$TMP/simcam.toml" --frames 1
: > "$TMP/a-file"
cat > "$TMP/dump.toml" <<TOML
[display.sim]
dump_dir = "$TMP/a-file/frames"
TOML
expect_config_error "a dump_dir that cannot be created" "$TMP/dumpdir.log" 'dump_dir' \
  --sim --config "$TMP/dump.toml" --frames 1

# --- SIGTERM while rendering -----------------------------------------------------
"$LENSLETD" --sim --config "$TMP/unit.toml" > "$TMP/term.log" 2>&1 &
PID=$!
check "unlimited run gets ready" wait_for "$TMP/term.log" 60 "ready"
sleep 1
kill -TERM "$PID"
wait "$PID"
code=$?
PID=
check "SIGTERM exits 0 (got $code)" [ "$code" -eq 0 ]
check "... after stopping cleanly" sh -c "grep -q 'SIGTERM: shutting down' '$TMP/term.log' && grep -q 'stopping after' '$TMP/term.log'"

# --- SIGHUP ---------------------------------------------------------------------
cp "$TMP/unit.toml" "$TMP/live.toml"
"$LENSLETD" --sim --config "$TMP/live.toml" > "$TMP/hup.log" 2>&1 &
PID=$!
check "reload run gets ready" wait_for "$TMP/hup.log" 60 "ready"
printf '[presets]\nstart = 9\n' >> "$TMP/live.toml"
kill -HUP "$PID"
check "SIGHUP with a broken file is refused, naming the problem" \
  wait_for "$TMP/hup.log" 30 "new configuration refused, the running one is kept: .*live.toml:.*presets.start"
check "... and the service keeps running" kill -0 "$PID"
cp "$TMP/unit.toml" "$TMP/live.toml"
cat >> "$TMP/live.toml" <<'TOML'
[[presets.plane]]
name = "close"
depth_mm = 30.0
TOML
kill -HUP "$PID"
check "SIGHUP with a good file applies it" \
  wait_for "$TMP/hup.log" 30 "configuration reloaded from .*live.toml; preset close (30 mm)"
kill -TERM "$PID"
wait "$PID"
code=$?
PID=
check "then SIGTERM still exits 0 (got $code)" [ "$code" -eq 0 ]

# --bench-live: the recorded session through the live path; the accounts
# add up (dropped never exceeds the frames that arrived). Speed is not
# asserted; at 30 fps about 30 frames arrive in the 1 s window.
"$LENSLETD" --bench-live --seconds 1 >"$TMP/live.out" 2>"$TMP/live.err"
code=$?
check "--bench-live exits 0 (got $code)" [ "$code" -eq 0 ]
check "--bench-live names the recorded frame" \
  grep -qF "# recorded frame $ROOT/tests/data/rgbd/kinect2-overhead" "$TMP/live.out"
check "--bench-live prints the per-thread CPU line" grep -q '^cpu_ms_per_frame usb=' "$TMP/live.out"
check "--bench-live prints its live line" grep -qE '^live fps=[0-9.]+ latency_ms_median=[0-9.]+ latency_ms_p95=[0-9.]+ dropped=[0-9]+ of=[0-9]+ never_decoded=[0-9]+ replaced_in_handoff=[0-9]+ never_shown=[0-9]+ .* limit=(camera|decode|render|present)$' "$TMP/live.out"
live_of=$(sed -n 's/^live .* of=\([0-9]*\) .*/\1/p' "$TMP/live.out")
live_dropped=$(sed -n 's/^live .* dropped=\([0-9]*\) .*/\1/p' "$TMP/live.out")
check "--bench-live: frames arrived (of=$live_of) and dropped=$live_dropped <= of" \
  awk -v o="${live_of:-x}" -v d="${live_dropped:-x}" 'BEGIN { exit !(o + 0 >= 10 && d + 0 <= o + 0) }'

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
