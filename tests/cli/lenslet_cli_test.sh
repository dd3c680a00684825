#!/bin/sh
# End-to-end tests of the `lenslet` command line (run by CTest as lenslet_cli).
#
#   sh lenslet_cli_test.sh <lenslet binary> <repo root> <test data dir>
#
# Prints `ok - <what>` or `not ok - <what>` per check (with `#` lines saying
# why on failure), then `N passed, M failed` as the last line. Exits 1 if any
# check failed, 2 on bad arguments. POSIX sh (runs under dash).
set -u

if [ $# -ne 3 ]; then
  echo "usage: $0 <lenslet binary> <repo root> <test data dir>" >&2
  exit 2
fi
LENSLET=$1
ROOT=$2
DATA=$3

if [ ! -x "$LENSLET" ]; then
  echo "not ok - lenslet binary '$LENSLET' exists and is executable"
  echo "0 passed, 1 failed"
  exit 1
fi

TMP=$(mktemp -d "${TMPDIR:-/tmp}/lenslet_cli.XXXXXX") || {
  echo "not ok - mktemp -d"
  echo "0 passed, 1 failed"
  exit 1
}
trap 'rm -rf "$TMP"' EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

KINECT=$DATA/rgbd/kinect2-overhead
DEPTH=$KINECT/depth_0_mm.png
COLOR=$KINECT/color_0.png
CAMERA=$ROOT/config/cameras/kinect2-overhead.toml
CONFIG=$ROOT/config/lenslet.toml
TUM=$DATA/rgbd/tum-fr3-office

PASSED=0
FAILED=0
# Reasons for the check being evaluated; empty = it passed.
WHY=

# --- helpers ---------------------------------------------------------------

fail() { WHY="${WHY}# $*
"; }

# Ends a check: prints ok / not ok, and the reasons and the command's output
# on failure.
report() {
  if [ -z "$WHY" ]; then
    PASSED=$((PASSED + 1))
    echo "ok - $1"
  else
    FAILED=$((FAILED + 1))
    echo "not ok - $1"
    printf '%s' "$WHY"
    if [ -n "${LAST_CMD:-}" ]; then
      echo "#   command: $LAST_CMD"
      sed 's/^/#   stdout: /' "$TMP/stdout" 2>/dev/null | head -n 20
      sed 's/^/#   stderr: /' "$TMP/stderr" 2>/dev/null | head -n 20
    fi
  fi
  WHY=
  LAST_CMD=
}

# run ARGS...: runs lenslet; exit status in RC, output in $TMP/stdout, stderr.
run() {
  LAST_CMD="lenslet $*"
  "$LENSLET" "$@" >"$TMP/stdout" 2>"$TMP/stderr"
  RC=$?
  cat "$TMP/stderr" >>"$TMP/all_stderr"
}

expect_rc() {
  [ "$RC" -eq "$1" ] || fail "exit status $RC, expected $1"
}

# expect_in FILE TEXT...: each TEXT occurs literally in FILE.
expect_in() {
  f=$1
  shift
  for needle in "$@"; do
    grep -qF -e "$needle" "$f" || fail "$(basename "$f") lacks '$needle'"
  done
}
expect_stdout() { expect_in "$TMP/stdout" "$@"; }
expect_stderr() { expect_in "$TMP/stderr" "$@"; }

# expect_line_re FILE ERE: some line of FILE matches the extended regex.
expect_line_re() {
  grep -qE -e "$2" "$1" || fail "no line of $(basename "$1") matches /$2/"
}

expect_no_file() {
  [ ! -e "$1" ] || fail "'$1' was written although the command failed"
}

# png_size FILE: prints WIDTHxHEIGHT from the PNG signature and IHDR chunk
# (bytes 17-24 are the big-endian width and height), or nothing if FILE is
# not a PNG.
png_size() {
  [ -f "$1" ] || return 0
  # shellcheck disable=SC2046
  set -- $(od -An -v -tu1 -N24 "$1")
  [ $# -eq 24 ] || return 0
  [ "$1 $2 $3 $4 $5 $6 $7 $8" = "137 80 78 71 13 10 26 10" ] || return 0
  [ "${13} ${14} ${15} ${16}" = "73 72 68 82" ] || return 0  # "IHDR"
  echo "$(( (${17} << 24) | (${18} << 16) | (${19} << 8) | ${20} ))x$(( (${21} << 24) | (${22} << 16) | (${23} << 8) | ${24} ))"
}

expect_png() {
  size=$(png_size "$1")
  [ "$size" = "$2" ] || fail "'$1' is ${size:-not a PNG}, expected a $2 PNG"
}

# expect_differ A B: both exist and are not byte-identical.
expect_differ() {
  if [ ! -f "$1" ] || [ ! -f "$2" ]; then
    fail "cannot compare '$1' and '$2': missing"
  elif cmp -s "$1" "$2"; then
    fail "'$1' and '$2' are identical, expected them to differ"
  fi
}

expect_same() {
  if [ ! -f "$1" ] || [ ! -f "$2" ]; then
    fail "cannot compare '$1' and '$2': missing"
  elif ! cmp -s "$1" "$2"; then
    fail "'$1' and '$2' differ, expected them to be identical"
  fi
}

# Render of the kinect2-overhead frame with extra options.
render() {
  run render --camera "$CAMERA" --depth "$DEPTH" --color "$COLOR" "$@"
}

# --- preconditions ---------------------------------------------------------

for f in "$DEPTH" "$COLOR" "$CAMERA" "$CONFIG" "$TUM/depth.png" "$TUM/color.png"; do
  [ -f "$f" ] || fail "test input '$f' is missing"
done
report "test inputs exist"

# --- 1. help ---------------------------------------------------------------

run --help
expect_rc 0
expect_stdout "Usage:" render ciir psnr bench
report "lenslet --help exits 0 and lists the subcommands"

# Each required option must be listed and marked REQUIRED.
help_check() {
  sub=$1
  shift
  run "$sub" --help
  expect_rc 0
  expect_stdout "Usage:"
  for opt in "$@"; do
    grep -qE -e "^ +$opt( |\$).*REQUIRED" "$TMP/stdout" ||
      fail "help does not list '$opt' as REQUIRED"
  done
}

help_check render --camera --depth --color --out
expect_stdout --method --scale --pickup --preset --panel-out --mesh-out --config
report "render --help exits 0 and shows --camera/--depth/--color/--out as required"

help_check ciir --eia --z --out
expect_stdout --config
report "ciir --help exits 0 and shows --eia/--z/--out as required"

help_check psnr a b
report "psnr --help exits 0 and shows the positionals a and b as required"

help_check bench
expect_stdout --frames --frame --config
report "bench --help exits 0 and lists --frames/--frame/--config"

run render --camera "$CAMERA" --depth "$DEPTH" --color "$COLOR"
expect_rc 2
expect_stderr "--out" "required"
report "render without --out exits 2 naming --out"

run
expect_rc 2
expect_stderr "subcommand"
report "lenslet without a subcommand exits 2"

# --- 2. happy path ---------------------------------------------------------

for method in polygon-outline polygon polygon-edge points; do
  out=$TMP/eia_$method.png
  render --method "$method" --out "$out"
  expect_rc 0
  expect_png "$out" 840x840
  expect_stdout "method=$method " "wrote EIA 840x840 to $out"
  report "render --method $method writes an 840x840 EIA PNG"
done
expect_differ "$TMP/eia_polygon.png" "$TMP/eia_points.png"
expect_differ "$TMP/eia_polygon.png" "$TMP/eia_polygon-edge.png"
expect_differ "$TMP/eia_polygon.png" "$TMP/eia_polygon-outline.png"
report "the four methods give different EIAs"

render --out "$TMP/eia_default.png" --panel-out "$TMP/panel.png" --mesh-out "$TMP/mesh.ply"
expect_rc 0
expect_png "$TMP/eia_default.png" 840x840
expect_png "$TMP/panel.png" 3840x2160
expect_stdout "wrote EIA 840x840" "wrote panel 3840x2160" "to $TMP/panel.png" "to $TMP/mesh.ply"
report "render --panel-out writes a 3840x2160 panel PNG"

expect_same "$TMP/eia_default.png" "$TMP/eia_polygon-outline.png"
report "render is deterministic and polygon-outline (the kiosk's) is the default method"

# PLY: header lines, counts > 0, and a file size that matches the header
# (binary little endian: the declared properties times the counts).
ply_check() {
  ply=$1
  if [ ! -f "$ply" ]; then
    fail "'$ply' was not written"
    return
  fi
  head -c 4096 "$ply" | LC_ALL=C sed -n '1,/^end_header$/p' >"$TMP/ply_header"
  [ "$(sed -n 1p "$TMP/ply_header")" = ply ] || fail "first line is not 'ply'"
  [ "$(sed -n 2p "$TMP/ply_header")" = "format binary_little_endian 1.0" ] ||
    fail "second line is not 'format binary_little_endian 1.0'"
  [ "$(tail -n 1 "$TMP/ply_header")" = end_header ] || fail "no end_header in the first 4 KiB"
  nv=$(sed -n 's/^element vertex \([0-9][0-9]*\)$/\1/p' "$TMP/ply_header")
  nf=$(sed -n 's/^element face \([0-9][0-9]*\)$/\1/p' "$TMP/ply_header")
  [ -n "$nv" ] && [ "$nv" -gt 0 ] || fail "element vertex count '${nv}' is not > 0"
  [ -n "$nf" ] && [ "$nf" -gt 0 ] || fail "element face count '${nf}' is not > 0"
  [ -n "$WHY" ] && return
  # Bytes per vertex and per face from the property lines; faces are
  # triangles (a count then 3 indices).
  expected=$(awk -v nv="$nv" -v nf="$nf" '
    function size(t) {
      if (t ~ /^(char|uchar|int8|uint8)$/) return 1
      if (t ~ /^(short|ushort|int16|uint16)$/) return 2
      if (t ~ /^(int|uint|float|int32|uint32|float32)$/) return 4
      if (t ~ /^(double|float64)$/) return 8
      return -1000000000
    }
    $1 == "element" { el = $2 }
    $1 == "property" && $2 != "list" { bytes[el] += size($2) }
    $1 == "property" && $2 == "list" { bytes[el] += size($3) + 3 * size($4) }
    $1 == "end_header" { print length_so_far + length($0) + 1 + nv * bytes["vertex"] + nf * bytes["face"]; exit }
    { length_so_far += length($0) + 1 }' "$TMP/ply_header")
  actual=$(wc -c <"$ply" | tr -d ' ')
  [ "$actual" = "$expected" ] ||
    fail "'$ply' is $actual bytes, its header ($nv vertices, $nf faces) implies $expected"
  grep -qF "wrote mesh ($nf triangles" "$TMP/stdout" ||
    fail "stdout does not report the $nf triangles of the PLY"
}
ply_check "$TMP/mesh.ply"
report "render --mesh-out writes a binary PLY with vertices and faces matching its size"

run ciir --eia "$TMP/eia_polygon.png" --z 43 --out "$TMP/ciir_polygon.png"
expect_rc 0
expect_png "$TMP/ciir_polygon.png" 840x840
expect_stdout "wrote CIIR at z=43.0mm (840x840) to $TMP/ciir_polygon.png"
report "ciir --z 43 of the polygon EIA writes an 840x840 PNG"

run ciir --eia "$TMP/eia_points.png" --z 43 --out "$TMP/ciir_points.png"
expect_rc 0
expect_png "$TMP/ciir_points.png" 840x840
report "ciir --z 43 of the points EIA writes an 840x840 PNG"

run ciir --eia "$TMP/eia_polygon.png" --z 53 --out "$TMP/ciir_polygon_53.png"
expect_rc 0
expect_png "$TMP/ciir_polygon_53.png" 840x840
expect_differ "$TMP/ciir_polygon.png" "$TMP/ciir_polygon_53.png"
report "ciir at z 43 and z 53 differ"

run psnr "$TMP/ciir_polygon.png" "$TMP/ciir_polygon.png"
expect_rc 0
[ "$(cat "$TMP/stdout")" = "psnr_db=inf ssim=1.0000" ] ||
  fail "stdout is not exactly 'psnr_db=inf ssim=1.0000'"
report "psnr of an image with itself prints psnr_db=inf ssim=1.0000"

run psnr "$TMP/ciir_polygon.png" "$TMP/ciir_points.png"
expect_rc 0
expect_line_re "$TMP/stdout" '^psnr_db=[0-9]+(\.[0-9]+)? ssim=-?[0-9]\.[0-9]{4}$'
psnr=$(sed -n 's/^psnr_db=\([0-9.]*\) ssim=.*/\1/p' "$TMP/stdout")
ssim=$(sed -n 's/^psnr_db=.* ssim=\(.*\)$/\1/p' "$TMP/stdout")
# Different models of one scene: similar but not identical.
awk -v p="${psnr:-x}" -v s="${ssim:-x}" 'BEGIN { exit !(p + 0 > 10 && p + 0 < 100 && s + 0 > 0 && s + 0 < 1) }' ||
  fail "psnr_db='$psnr' ssim='$ssim': expected 10 < psnr < 100 and 0 < ssim < 1"
report "psnr of the polygon and points CIIR prints a finite psnr_db and an ssim"

run bench --frames 1
expect_rc 0
expect_stdout "# 1 frames" "EIA 840x840" "stage=ray_pass median_ms=" "stage=ciir median_ms="
# A binary in the build tree renders the repository's own frame.
expect_stdout "# frame $ROOT/tests/data/rgbd/kinect2-overhead"
expect_line_re "$TMP/stdout" '^frame_ms=[0-9]+\.[0-9]+ fps=[0-9]+\.[0-9]$'
report "bench --frames 1 renders the repository's frame and prints the stage medians and frame_ms"


# --- 3. options change the EIA ---------------------------------------------

render --pickup direct --out "$TMP/eia_direct.png"
expect_rc 0
expect_png "$TMP/eia_direct.png" 840x840
expect_differ "$TMP/eia_direct.png" "$TMP/eia_default.png"
report "render --pickup direct differs from the default (orthoscopic)"

render --tracer embree --out "$TMP/eia_embree.png"
expect_rc 0
expect_png "$TMP/eia_embree.png" 840x840
render --tracer heightfield --out "$TMP/eia_heightfield.png"
expect_rc 0
expect_png "$TMP/eia_heightfield.png" 840x840
report "render --tracer embree and --tracer heightfield both write an 840x840 EIA"

render --scale paper --out "$TMP/eia_paper.png"
expect_rc 0
expect_png "$TMP/eia_paper.png" 840x840
expect_differ "$TMP/eia_paper.png" "$TMP/eia_default.png"
report "render --scale paper differs from the default (fill)"

# The built-in default scale is fill, so --scale fill must equal it; to see
# that --scale fill really overrides, use a configuration whose scale is paper.
render --scale fill --out "$TMP/eia_fill.png"
expect_rc 0
expect_same "$TMP/eia_fill.png" "$TMP/eia_default.png"
expect_differ "$TMP/eia_fill.png" "$TMP/eia_paper.png"
report "render --scale fill equals the built-in default (fill) and differs from paper"

sed 's/^scale = "fill"$/scale = "paper"/' "$CONFIG" >"$TMP/paper.toml"
grep -q '^scale = "paper"$' "$TMP/paper.toml" || fail "could not set scale = \"paper\" in a copy of $CONFIG"
render --config "$TMP/paper.toml" --out "$TMP/eia_cfg_paper.png"
expect_rc 0
expect_same "$TMP/eia_cfg_paper.png" "$TMP/eia_paper.png"
report "a configuration with scale = \"paper\" renders like --scale paper"

render --config "$TMP/paper.toml" --scale fill --out "$TMP/eia_cfg_paper_fill.png"
expect_rc 0
expect_differ "$TMP/eia_cfg_paper_fill.png" "$TMP/eia_cfg_paper.png"
expect_same "$TMP/eia_cfg_paper_fill.png" "$TMP/eia_fill.png"
report "render --scale fill overrides the configuration's scale = \"paper\""

render --preset 53 --out "$TMP/eia_53.png"
expect_rc 0
expect_stdout "z_c=53.0mm"
expect_differ "$TMP/eia_53.png" "$TMP/eia_default.png"
report "render --preset 53 places the subject at z_c=53 mm, a different EIA"

# --- 4. errors -------------------------------------------------------------

X=$TMP/err_out.png

render_with() {  # render_with DEPTH COLOR [CAMERA]
  run render --camera "${3:-$CAMERA}" --depth "$1" --color "$2" --out "$X"
}

missing="$TMP/no such dir/depth.png"
render_with "$missing" "$COLOR"
expect_rc 1
expect_stderr "lenslet render:" "depth image" "'$missing'" "does not exist"
expect_no_file "$X"
report "missing depth file: exit 1, message names the depth image and its path"

render_with "$TMP" "$COLOR"
expect_rc 1
expect_stderr "'$TMP'" "not a regular file"
report "a folder given as depth: exit 1, message names the path"

render_with "$TUM/depth.png" "$COLOR"
expect_rc 1
expect_stderr "'$TUM/depth.png'" "640x480" "512x424" "depth"
expect_no_file "$X"
report "640x480 depth with the 512x424 camera file: exit 1, message has the path and both sizes"

render_with "$COLOR" "$COLOR"
expect_rc 1
expect_stderr "depth image '$COLOR'" "8-bit" "16-bit"
expect_no_file "$X"
report "8-bit colour PNG given as depth: exit 1, message names the path and 16-bit"

render_with "$DEPTH" "$TUM/color.png"
expect_rc 1
expect_stderr "colour image '$TUM/color.png'" "640x480" "512x424"
expect_no_file "$X"
report "640x480 colour with the 512x424 camera file: exit 1, message has the path and both sizes"

render_with "$DEPTH" "$TMP/missing_color.png"
expect_rc 1
expect_stderr "colour image '$TMP/missing_color.png'" "does not exist"
report "missing colour file: exit 1, message names the path"

# Issue 9: libpng's own "libpng error: Read Error" came before our message.
head -c 3000 "$DEPTH" >"$TMP/truncated_depth.png"
render_with "$TMP/truncated_depth.png" "$COLOR"
expect_rc 1
expect_stderr "depth image '$TMP/truncated_depth.png'" "truncated PNG"
grep -q libpng "$TMP/stderr" && fail "stderr has libpng's own message"
[ "$(wc -l <"$TMP/stderr")" -eq 1 ] || fail "stderr has $(wc -l <"$TMP/stderr") lines, expected our one message"
expect_no_file "$X"
report "truncated depth PNG: exit 1, only our message (naming the path) on stderr"

render_with "$DEPTH" "$COLOR" "$TMP/no_camera.toml"
expect_rc 1
expect_stderr "camera file '$TMP/no_camera.toml'" "does not exist"
expect_no_file "$X"
report "camera file that does not exist: exit 1, message names the path"

# A valid camera file, and the same with one unknown key on line 10.
write_camera() {  # write_camera FILE [EXTRA LINE IN [depth]]
  {
    echo '# kinect2-overhead camera, written by lenslet_cli_test.sh'
    echo 'description = "test camera"'
    echo ''
    echo '[depth]'
    echo 'width = 512'
    echo 'height = 424'
    echo 'fx = 364.4201'
    echo 'fy = 364.4201'
    echo 'cx = 263.3539'
    [ $# -gt 1 ] && echo "$2"
    echo 'cy = 199.5674'
    echo 'distortion = [0.0, 0.0, 0.0, 0.0, 0.0]'
    echo ''
    echo '[color]'
    echo 'width = 512'
    echo 'height = 424'
    echo 'fx = 364.4201'
    echo 'fy = 364.4201'
    echo 'cx = 263.3539'
    echo 'cy = 199.5674'
    echo 'distortion = [0.0, 0.0, 0.0, 0.0, 0.0]'
  } >"$1"
}
write_camera "$TMP/good_camera.toml"
render_with "$DEPTH" "$COLOR" "$TMP/good_camera.toml"
expect_rc 0
expect_png "$X" 840x840
report "a camera file written by the test is accepted"
rm -f "$X"

write_camera "$TMP/unknown_key_camera.toml" 'focal_length_mm = 3.6'
render_with "$DEPTH" "$COLOR" "$TMP/unknown_key_camera.toml"
expect_rc 1
expect_stderr "$TMP/unknown_key_camera.toml:10:" "unknown key" "focal_length_mm"
expect_no_file "$X"
report "camera file with an unknown key: exit 1, message has the file, line 10 and the key"

sed 's/^pitch_mm = 5\.0$/pitch_mm = -5/' "$CONFIG" >"$TMP/bad_pitch.toml"
line=$(grep -n '^pitch_mm = -5$' "$TMP/bad_pitch.toml" | cut -d: -f1)
if [ -z "$line" ]; then
  fail "could not set pitch_mm = -5 in a copy of $CONFIG"
else
  render --config "$TMP/bad_pitch.toml" --out "$X"
  expect_rc 1
  expect_stderr "$TMP/bad_pitch.toml:$line:" "pitch_mm" "-5" "out of range"
  expect_no_file "$X"
fi
report "config with pitch_mm = -5: exit 1, message has the file, line ${line:-?}, the key and the value"

run ciir --config "$TMP/bad_pitch.toml" --eia "$TMP/eia_default.png" --z 43 --out "$X"
expect_rc 1
expect_stderr "lenslet ciir:" "$TMP/bad_pitch.toml:${line:-?}:" "pitch_mm"
expect_no_file "$X"
report "ciir with the pitch_mm = -5 config: exit 1, message has the file, line and key"

render --config "$TMP/no_config.toml" --out "$X"
expect_rc 2
expect_stderr "--config" "$TMP/no_config.toml"
report "render --config that does not exist: exit 2, message names the path"

render --method bogus --out "$X"
expect_rc 2
expect_stderr "--method" "bogus"
expect_no_file "$X"
report "render --method bogus: exit 2, message names the option and the value"

render --preset 9999 --out "$X"
expect_rc 2
expect_stderr "--preset" "9999"
expect_no_file "$X"
report "render --preset 9999 (out of -500 .. 500): exit 2, message names the option and the value"

render --depth-scale 1 --out "$X"
expect_rc 1
expect_stderr "$DEPTH" "working range" "--depth-scale"
expect_no_file "$X"
report "render --depth-scale 1 of a mm image: exit 1, no depth in range, hints at --depth-scale"

run ciir --eia "$TMP/panel.png" --z 43 --out "$X"
expect_rc 1
expect_stderr "lenslet ciir:" "$TMP/panel.png" "3840x2160" "840x840"
expect_no_file "$X"
report "ciir of the 3840x2160 panel image: exit 1, message names the file, its size and 840x840"

run ciir --eia "$TMP/eia_default.png" --z 0 --out "$X"
expect_rc 2
expect_stderr "--z" "0"
expect_no_file "$X"
report "ciir --z 0: exit 2, message names --z"

run psnr "$TMP/eia_default.png" "$TMP/panel.png"
expect_rc 1
expect_stderr "lenslet psnr:" "$TMP/eia_default.png" "840x840" "$TMP/panel.png" "3840x2160"
[ -s "$TMP/stdout" ] && fail "stdout is not empty"
report "psnr of 840x840 and 3840x2160 images: exit 1, message names both files and sizes"

run psnr "$TMP/eia_default.png" "$TMP/missing.png"
expect_rc 1
expect_stderr "$TMP/missing.png" "does not exist"
report "psnr with a missing image: exit 1, message names the path"

nodir=$TMP/no_such_folder
render --out "$nodir/eia.png"
expect_rc 1
expect_stderr "$nodir/eia.png" "$nodir" "does not exist"
expect_no_file "$nodir"
report "render --out into a missing folder: exit 1, message names the path and the folder"

render --out "$X" --panel-out "$nodir/panel.png"
expect_rc 1
expect_stderr "$nodir/panel.png" "does not exist"
expect_no_file "$X"
report "render --panel-out into a missing folder: exit 1 before any work, no EIA left behind"
rm -f "$X"

render --out "$X" --mesh-out "$nodir/mesh.ply"
expect_rc 1
expect_stderr "$nodir/mesh.ply" "does not exist"
expect_no_file "$X"
report "render --mesh-out into a missing folder: exit 1 before any work, no EIA left behind"
rm -f "$X"

run ciir --eia "$TMP/eia_default.png" --z 43 --out "$nodir/ciir.png"
expect_rc 1
expect_stderr "lenslet ciir:" "$nodir/ciir.png" "does not exist"
report "ciir --out into a missing folder: exit 1, message names the path"

run bench --frames 1 --frame "$nodir"
expect_rc 2
expect_stderr "--frame" "$nodir"
report "bench --frame of a missing folder: exit 2, message names the path"

run ciir --eia "$TMP/eia_default.png" --z nan --out "$TMP/nan.png"
expect_rc 2
expect_stderr "--z" "nan"
expect_no_file "$TMP/nan.png"
report "ciir --z nan is refused as a bad option value"

render --out "$TMP/zero.png" --preset 0
expect_rc 2
expect_stderr "--preset"
expect_no_file "$TMP/zero.png"
report "render --preset 0 (the lens plane) is refused"

# --- 5. record and probe ----------------------------------------------------

help_check record --camera --out
expect_stdout --frames --seconds --config
report "record --help exits 0 and shows --camera/--out as required"

# png_bit_depth FILE: the IHDR bit depth (byte 25) of a PNG.
png_bit_depth() {
  od -An -v -tu1 -j24 -N1 "$1" 2>/dev/null | tr -d ' '
}

REC=$TMP/rec
run record --camera sim --frames 3 --out "$REC"
expect_rc 0
expect_stdout "recorded 3/3 frames, 0 dropped" "recorded 3 frames in " "to $REC" \
  "; 0 kept the camera's JPEG as sent"
[ "$(sed -n 1p "$REC/frames.csv" 2>/dev/null)" = "index,sequence,timestamp_ns,depth,color,color_as_sent" ] ||
  fail "frames.csv does not start with the header index,sequence,timestamp_ns,depth,color,color_as_sent"
[ "$(wc -l <"$REC/frames.csv" 2>/dev/null | tr -d ' ')" = 4 ] || fail "frames.csv has not 1 + 3 lines"
for i in 1 2 3; do
  row=$(sed -n "$((i + 1))p" "$REC/frames.csv" 2>/dev/null)
  echo "$row" | grep -qE "^$i,$((i - 1)),[0-9]+,depth/00000$i\.png,color/00000$i\.png,\$" ||
    fail "frames.csv row $i is '$row'"
  expect_png "$REC/depth/00000$i.png" 512x424
  [ "$(png_bit_depth "$REC/depth/00000$i.png")" = 16 ] || fail "depth/00000$i.png is not 16-bit"
  expect_png "$REC/color/00000$i.png" 512x424
done
t1=$(sed -n 2p "$REC/frames.csv" | cut -d, -f3)
t3=$(sed -n 4p "$REC/frames.csv" | cut -d, -f3)
# The sim camera runs at 30 Hz: two intervals are 66.7 ms (within 1 ms).
awk -v a="${t1:-0}" -v b="${t3:-0}" 'BEGIN { d = b - a; exit !(d > 65666666 && d < 67666668) }' ||
  fail "timestamps $t1 .. $t3 are not two 30 Hz intervals apart"
expect_in "$REC/camera.toml" "[depth]" "width = 512" "height = 424" "[color]"
report "record --camera sim --frames 3 writes camera.toml, frames.csv and 3 16-bit depth and colour PNGs"

run record --camera sim --frames 3 --out "$REC"
expect_rc 1
expect_stderr "lenslet record:" "$REC" "not empty"
[ "$(wc -l <"$REC/frames.csv" | tr -d ' ')" = 4 ] || fail "the existing recording was changed"
report "record into a non-empty folder: exit 1, message names it, the recording is untouched"

run record --camera bogus --frames 3 --out "$TMP/rec_bogus"
expect_rc 2
expect_stderr "--camera bogus" "sim" "replay"
expect_no_file "$TMP/rec_bogus"
report "record --camera bogus: exit 2, message lists the registered backends"

run record --camera sim --frames 3 --seconds 1 --out "$TMP/rec_both"
expect_rc 2
expect_no_file "$TMP/rec_both"
report "record with both --frames and --seconds: exit 2"

printf '[camera.replay]\nfolder = "rec"\npace = "fast"\n' >"$TMP/replay.toml"
run record --camera replay --config "$TMP/replay.toml" --frames 5 --out "$TMP/rec_replay"
expect_rc 0
seqs=$(sed 1d "$TMP/rec_replay/frames.csv" 2>/dev/null | cut -d, -f2 | tr '\n' ' ')
[ "$seqs" = "0 1 2 3 4 " ] || fail "replayed sequences are '$seqs', expected '0 1 2 3 4 '"
expect_same "$REC/depth/000001.png" "$TMP/rec_replay/depth/000001.png"
expect_same "$REC/color/000003.png" "$TMP/rec_replay/color/000003.png"
expect_same "$REC/depth/000001.png" "$TMP/rec_replay/depth/000004.png"
report "recording the replay of a recording gives its files back, looping with continued sequences"

printf '[camera.replay]\nfolder = "rec"\npase = "fast"\n' >"$TMP/replay_typo.toml"
run record --camera replay --config "$TMP/replay_typo.toml" --frames 1 --out "$TMP/rec_typo"
expect_rc 1
expect_stderr "$TMP/replay_typo.toml:3:" "camera.replay.pase"
expect_no_file "$TMP/rec_typo"
report "record with an unknown key in [camera.replay]: exit 1, message has file, line and key"

# Ctrl-C: the frames recorded so far are all kept, and listed.
LAST_CMD="lenslet record --camera sim --out $TMP/rec_int (SIGINT while recording)"
"$LENSLET" record --camera sim --out "$TMP/rec_int" >"$TMP/stdout" 2>"$TMP/stderr" &
pid=$!
(sleep 20 && kill -KILL "$pid" 2>/dev/null) &
watchdog=$!
# The first progress line shows that recording (and the SIGINT handler) runs.
tries=0
while ! grep -qF "recorded" "$TMP/stdout" 2>/dev/null && [ $tries -lt 100 ]; do
  sleep 0.1
  tries=$((tries + 1))
done
sleep 0.5
kill -INT "$pid"
wait "$pid"
RC=$?
kill "$watchdog" 2>/dev/null
expect_rc 0
n=$(tr '\r' '\n' <"$TMP/stdout" | sed -n 's/^interrupted: recorded \([0-9][0-9]*\) frames in .*/\1/p')
rows=$(sed 1d "$TMP/rec_int/frames.csv" 2>/dev/null | wc -l | tr -d ' ')
if [ -z "$n" ] || [ "$n" -lt 1 ]; then
  fail "no 'interrupted: recorded N frames' with N > 0 on stdout"
elif [ "$rows" != "$n" ]; then
  fail "frames.csv lists $rows frames, the summary says $n"
fi
for f in $(sed 1d "$TMP/rec_int/frames.csv" 2>/dev/null | cut -d, -f4,5 | tr ',' ' '); do
  [ -s "$TMP/rec_int/$f" ] || fail "$f is listed but missing"
done
report "record stopped by SIGINT exits 0 and keeps every frame it reports"

run probe
case $RC in
  0) expect_stdout BACKEND KIND ID FIRMWARE MODES PROBLEM ;;
  1) expect_stdout "hint:" ;;
  *) fail "exit status $RC, expected 0 (a usable camera) or 1 (none)" ;;
esac
[ "$RC" -ne 1 ] || grep -qF -e "no camera found" -e "BACKEND" "$TMP/stdout" ||
  fail "exit 1 without 'no camera found' or a table"
report "probe exits 0 with a table or 1 with a hint"

# --- eval --scene: a user's own scene file beside the built-in ones -------

cat >"$TMP/own_scene.toml" <<EOT
name = "own"
subject = ["ball", "pyramid"]

[[object]]
name = "ball"
type = "sphere"
radius_mm = 100
segments = 64
pose = { position_mm = [-120, 0, 1100] }
texture = { type = "checker", squares = [16, 8], colors = ["#c83c28", "#f5f0e6"] }

[[object]]
name = "pyramid"
type = "mesh"
file = "$ROOT/sim/scenes/meshes/pyramid.obj"
scale = 100.0
pose = { position_mm = [140, 0, 1150] }
texture = { type = "stripes", period = 0.05, colors = ["#1e3c8c", "#e6e6dc"] }
EOT
run eval --quick --scene "$TMP/own_scene.toml" --out "$TMP/eval_own"
expect_rc 0
expect_stderr "eval [" " own 43 mm: points "
[ "$(grep -c '^own,' "$TMP/eval_own/results.csv" 2>/dev/null)" = 36 ] ||
  fail "results.csv lacks the 36 rows of scene 'own' (3 planes x 4 methods x 3 references)"
[ "$(grep -c '^own,scene,' "$TMP/eval_own/silhouettes.csv" 2>/dev/null)" = 3 ] ||
  fail "silhouettes.csv lacks the 3 rows of scene 'own'"
expect_in "$TMP/eval_own/results.md" "flicker own: " "| own |"
report "eval --scene FILE evaluates the file's scene (a PLY/OBJ mesh included) beside the built-in ones"

run eval --quick --scene "$TMP/own_scene.toml" --scene "$TMP/own_scene.toml" --out "$TMP/eval_twice"
expect_rc 1
expect_stderr "--scene" "own_scene.toml" "'own' is already taken"
report "eval --scene refuses a scene name given twice, naming the file"

sed 's/radius_mm = 100/radius_mm = -5/' "$TMP/own_scene.toml" >"$TMP/bad_scene.toml"
run eval --quick --scene "$TMP/bad_scene.toml" --out "$TMP/eval_bad"
expect_rc 1
expect_stderr "bad_scene.toml" "radius_mm"
report "eval --scene with a bad scene file exits 1 naming the file and key"

# No command above may have ended in the catch-all of main().
LAST_CMD=
if grep -F "internal error" "$TMP/all_stderr" >"$TMP/internal" 2>/dev/null; then
  fail "internal errors were reported: $(head -n 3 "$TMP/internal" | tr '\n' ' ')"
fi
report "no command above ended in an internal error"

echo "$PASSED passed, $FAILED failed"
[ "$FAILED" -eq 0 ]
