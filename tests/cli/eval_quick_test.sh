#!/bin/sh
# lenslet eval --quick end to end: every output is written, the polygon
# methods beat the point cloud in PSNR in every (scene, plane) cell, and the
# same seed gives the same numbers.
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
  test "$(head -n 1 "$tmp/a/results.csv")" = "scene,plane_mm,method,psnr_db,ssim"
check "results.csv has rows for three methods" \
  test "$(tail -n +2 "$tmp/a/results.csv" | cut -d, -f3 | sort -u | tr '\n' ' ')" = "points polygon polygon-edge "

# In every (scene, plane) cell both polygon methods beat the point cloud.
awk -F, 'NR > 1 { v[$1 "," $2 "," $3] = $4; cells[$1 "," $2] = 1 }
  END {
    bad = 0; n = 0
    for (c in cells) {
      n++
      p = v[c ",points"]; q = v[c ",polygon"]; e = v[c ",polygon-edge"]
      if (!(q > p) || !(e > p)) { print "cell " c ": points " p " polygon " q " polygon-edge " e; bad++ }
    }
    if (n == 0) { print "no cells"; exit 1 }
    exit bad > 0
  }' "$tmp/a/results.csv" >"$tmp/cells.txt"
check "polygon and polygon-edge beat points in PSNR in every cell" test $? -eq 0 || cat "$tmp/cells.txt"

"$lenslet" eval --quick --out "$tmp/b" >/dev/null 2>&1
check "the same seed gives the same numbers" cmp -s "$tmp/a/results.csv" "$tmp/b/results.csv"

"$lenslet" eval --quick --seed 7 --out "$tmp/c" >/dev/null 2>&1
check "another seed gives other numbers" sh -c "! cmp -s '$tmp/a/results.csv' '$tmp/c/results.csv'"

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
