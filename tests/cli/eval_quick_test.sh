#!/bin/sh
# lenslet eval --quick end to end: every output is written, the polygon
# methods beat the point cloud (see the check below for exactly where), and
# the same seed gives the same numbers.
# Usage: eval_quick_test.sh LENSLET_BINARY
set -u
lenslet=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
passed=0
failed=0
check() {  # check "description" command...
  what=$1
  shift
  if "$@"; then
    echo "ok - $what"
    passed=$((passed + 1))
  else
    echo "not ok - $what"
    failed=$((failed + 1))
    return 1
  fi
}

"$lenslet" eval --quick --out "$tmp/a" >"$tmp/a.out" 2>"$tmp/a.err"
check "eval --quick exits 0" test $? -eq 0 || cat "$tmp/a.err"
check "it printed a progress line per cell" test "$(grep -c '^eval \[' "$tmp/a.err")" -ge 2
for f in results.csv results.md psnr.png; do
  check "wrote $f" test -s "$tmp/a/$f"
done
check "results.csv has the documented header" \
  test "$(head -n 1 "$tmp/a/results.csv")" = "scene,plane_mm,method,psnr_db,ssim,reference"
check "results.csv has rows for the three references" \
  test "$(tail -n +2 "$tmp/a/results.csv" | cut -d, -f6 | sort -u | tr '\n' ' ')" = "camera_measured camera_visible full "
check "results.csv has rows for four methods" \
  test "$(tail -n +2 "$tmp/a/results.csv" | cut -d, -f3 | sort -u | tr '\n' ' ')" = "points polygon polygon-edge polygon-outline "
check "results.csv has the paper's three scenes" \
  test "$(tail -n +2 "$tmp/a/results.csv" | cut -d, -f1 | sort -u | tr '\n' ' ')" = "basic complicated multi "

# Silhouettes: a row per polygon method for every real frame and built-in
# scene, and polygon-outline leaves less unlit than polygon-edge on each.
check "silhouettes.csv has the documented header" \
  test "$(head -n 1 "$tmp/a/silhouettes.csv")" = "source,kind,method,skins_percent,missing_percent,tile_skins_percent,tile_missing_percent"
for source in kinect2-overhead pcl-milk-carton tum-fr3-office basic complicated multi visitor; do
  check "silhouettes.csv has $source for three methods" \
    test "$(grep -c "^$source," "$tmp/a/silhouettes.csv")" -eq 3
done
awk -F, 'NR > 1 { m[$1 "," $3] = $5; src[$1] = 1 }
  END { bad = 0; for (s in src) if (!(m[s ",polygon-outline"] < m[s ",polygon-edge"])) { print s; bad++ }
        exit bad > 0 }' "$tmp/a/silhouettes.csv" >"$tmp/sil.txt"
check "polygon-outline leaves less unlit than polygon-edge everywhere" test $? -eq 0 || cat "$tmp/sil.txt"
check "results.md has the silhouette table" grep -q '^## Silhouettes' "$tmp/a/results.md"
# Against the depth pixels' own tiles polygon-outline keeps its skins within
# the goal (0.5 %) on every frame.
awk -F, 'NR > 1 && $3 == "polygon-outline" && !($6 <= 0.5) { print $1 ": " $6 " %"; bad++ }
  END { exit bad > 0 }' "$tmp/a/silhouettes.csv" >"$tmp/tiles.txt"
check "polygon-outline's skins against the depth pixels' tiles are within 0.5 % everywhere" \
  test $? -eq 0 || cat "$tmp/tiles.txt"

# What the paper's comparison must show in our simulation (docs/RESULTS.md):
# both polygon methods beat the point cloud in SSIM in every cell, in PSNR in
# every cell at 32 mm (where the paper's lateral scale leaves the point cloud
# its holes), and in PSNR on average over all cells.
awk -F, 'NR > 1 && $6 == "full" { p[$1 "," $2 "," $3] = $4; s[$1 "," $2 "," $3] = $5; cells[$1 "," $2] = $2 }
  END {
    bad = 0; n = 0; sum_pts = 0; sum_poly = 0; sum_edge = 0
    for (c in cells) {
      n++
      sum_pts += p[c ",points"]; sum_poly += p[c ",polygon"]; sum_edge += p[c ",polygon-edge"]
      if (!(s[c ",polygon"] > s[c ",points"]) || !(s[c ",polygon-edge"] > s[c ",points"])) {
        print "SSIM, cell " c ": points " s[c ",points"] " polygon " s[c ",polygon"] " polygon-edge " s[c ",polygon-edge"]; bad++
      }
      if (cells[c] == 32 && (!(p[c ",polygon"] > p[c ",points"]) || !(p[c ",polygon-edge"] > p[c ",points"]))) {
        print "PSNR at 32 mm, cell " c ": points " p[c ",points"] " polygon " p[c ",polygon"] " polygon-edge " p[c ",polygon-edge"]; bad++
      }
    }
    if (n == 0) { print "no cells"; exit 1 }
    if (!(sum_poly > sum_pts) || !(sum_edge > sum_pts)) {
      print "mean PSNR: points " sum_pts / n " polygon " sum_poly / n " polygon-edge " sum_edge / n; bad++
    }
    exit bad > 0
  }' "$tmp/a/results.csv" >"$tmp/cells.txt"
check "polygon methods beat points: SSIM in every cell, PSNR at 32 mm and on average" \
  test $? -eq 0 || cat "$tmp/cells.txt"

# Against what the camera sees, no capture-based method scores lower than
# against the full scene, and on average every one scores higher (tops,
# backs and disocclusions are gone; a scene whose every displayed surface
# faces the camera, like basic, scores the same).
awk -F, 'NR > 1 { p[$1 "," $2 "," $3 "," $6] = $4; key[$1 "," $2 "," $3] = 1 }
  END {
    bad = 0; n = 0; gain = 0
    for (k in key) {
      n++; gain += p[k ",camera_visible"] - p[k ",full"]
      if (p[k ",camera_visible"] < p[k ",full"] - 0.001) {
        print k ": camera_visible " p[k ",camera_visible"] " < full " p[k ",full"]; bad++
      }
    }
    if (!(n > 0 && gain / n > 0.1)) { print "mean gain " gain / n " dB"; bad++ }
    exit bad > 0
  }' "$tmp/a/results.csv" >"$tmp/visible.txt"
check "no method scores lower against the camera-visible reference, and all gain on average" \
  test $? -eq 0 || cat "$tmp/visible.txt"
check "results.md shows the camera-visible table" \
  grep -q '^## Against what the camera sees (reference camera_visible)' "$tmp/a/results.md"
check "results.md shows the camera-measured table" \
  grep -q '^## Against what the camera measures (reference camera_measured)' "$tmp/a/results.md"

# Steadiness: one line per scene, and the temporal depth filter steadies each.
for scene in basic complicated multi; do
  line=$(grep "^flicker $scene: " "$tmp/a/results.md")
  check "results.md states the flicker of $scene ($line)" \
    awk -v l="$line" 'BEGIN { n = split(l, w, " "); f = w[3] + 0; u = w[6] + 0;
      exit !(n >= 7 && f > u && f > 20) }'
done

"$lenslet" eval --quick --out "$tmp/b" >/dev/null 2>&1
check "the same seed gives the same numbers" cmp -s "$tmp/a/results.csv" "$tmp/b/results.csv"

"$lenslet" eval --quick --seed 7 --out "$tmp/c" >/dev/null 2>&1
check "another seed gives other numbers" sh -c "! cmp -s '$tmp/a/results.csv' '$tmp/c/results.csv'"

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
