#!/bin/sh
# Keeps lensletd's runtime closure small: the shared libraries that `ldd`
# resolves for it (what an appliance image must carry) stay within a bound,
# and OpenCV's imgcodecs (with GDAL, x265, ICU and the rest behind it) is
# not among them. The sanitizer runtimes (libasan, libubsan, libtsan) are
# not counted. docs/runtime-closure.md has the figures and what is in them.
#
#   sh runtime_closure_test.sh <binary> <max libraries>
#   sh runtime_closure_test.sh --report <binary>...   # prints the figures
set -u
closure() {
  # One resolved file per line, sanitizer runtimes left out.
  ldd "$1" | awk '$2 == "=>" && $3 ~ /^\// { print $3 } $1 ~ /^\// { print $1 }' |
    grep -Ev '/lib(a|ub|t)san\.so' | xargs -r readlink -f | sort -u
}
mebibytes() {
  # shellcheck disable=SC2046
  du -bc $(cat) | awk 'END { printf "%.1f", $1 / 1048576 }'
}
if [ "${1:-}" = "--report" ]; then
  shift
  for binary in "$@"; do
    files=$(closure "$binary")
    echo "$(basename "$binary"): $(echo "$files" | wc -l) libraries, $(echo "$files" | mebibytes) MiB"
  done
  exit 0
fi
BINARY=$1
MAX=$2
ldd "$BINARY" > /dev/null 2>&1 || { echo "not ok - ldd cannot read '$BINARY'"; echo "0 passed, 1 failed"; exit 1; }
files=$(closure "$BINARY")
count=$(echo "$files" | wc -l)
passed=0
failed=0
if [ "$count" -le "$MAX" ]; then
  passed=$((passed + 1)); echo "ok - $(basename "$BINARY") resolves $count shared libraries (at most $MAX), $(echo "$files" | mebibytes) MiB"
else
  failed=$((failed + 1)); echo "not ok - $(basename "$BINARY") resolves $count shared libraries, more than $MAX:"
  echo "$files" | sed 's/^/#   /'
fi
if echo "$files" | grep -q 'libopencv_imgcodecs'; then
  failed=$((failed + 1)); echo "not ok - $(basename "$BINARY") links libopencv_imgcodecs"
else
  passed=$((passed + 1)); echo "ok - $(basename "$BINARY") does not link libopencv_imgcodecs"
fi
for missing in $(ldd "$BINARY" | awk '/not found/ { print $1 }'); do
  failed=$((failed + 1)); echo "not ok - $missing is not found"
done
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
