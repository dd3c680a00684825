#!/bin/sh
# Builds the libFuzzer targets of tests/fuzz with clang (ASan + UBSan, in
# build-fuzz/ or $LENSLET_FUZZ_BUILD_DIR) and runs each for SECONDS (default
# 60), two at a time, from its seed corpus in tests/fuzz/corpus/<target>/.
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]
#
# Prints per target the executions, the inputs it added to its corpus and its
# findings; exits non-zero if any target crashed, leaked, timed out or ran out
# of memory. Each target's log, grown corpus and crash inputs stay in
# out/fuzz/<target>/ (or $LENSLET_FUZZ_OUT/<target>/); a crash input is
# replayed with `build-fuzz/tests/fuzz/fuzz_<target> <file>`.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-60}
[ $# -gt 0 ] && shift
build=${LENSLET_FUZZ_BUILD_DIR:-"$root/build-fuzz"}
out=${LENSLET_FUZZ_OUT:-"$root/out/fuzz"}

"$root/scripts/setup-debian.sh" clang libclang-rt-14-dev

export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$root}"
export CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-true}"
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DLENSLET_FUZZ=ON -DLENSLET_BUILD_TESTS=OFF -DLENSLET_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$build" -j"$(nproc)" --target lenslet_fuzz

if [ $# -gt 0 ]; then
  targets="$*"
else
  targets=$(cd "$root/tests/fuzz/corpus" && ls)
fi

# One target: its log, grown corpus and crash inputs under $out/<target>/.
run_one() {
  t=$1
  dir="$out/$t"
  rm -rf "$dir/crashes" "$dir/log"
  mkdir -p "$dir/corpus" "$dir/crashes"
  # New inputs go to the first corpus folder; the repository's seeds stay as
  # they are. -rss_limit_mb and -timeout make a blow-up a finding.
  if "$build/tests/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -max_len=65536 -print_final_stats=1 -artifact_prefix="$dir/crashes/" \
    "$dir/corpus" "$root/tests/fuzz/corpus/$t" >"$dir/log" 2>&1; then
    echo ok >"$dir/result"
  else
    echo failed >"$dir/result"
  fi
}

# Two at a time: the machine has two cores.
running=""
for t in $targets; do
  if [ ! -x "$build/tests/fuzz/fuzz_$t" ]; then
    echo "fuzz: no target fuzz_$t" >&2
    exit 2
  fi
  run_one "$t" &
  running="$running $!"
  if [ "$(echo "$running" | wc -w)" -ge 2 ]; then
    wait $running
    running=""
  fi
done
[ -n "$running" ] && wait $running

status=0
passed=0
failed=0
printf '%-22s %12s %8s  %s\n' target executions added findings
for t in $targets; do
  dir="$out/$t"
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$dir/log" | tail -n 1)
  added=$(sed -n 's/^stat::new_units_added: *//p' "$dir/log" | tail -n 1)
  findings=$(ls "$dir/crashes" | wc -l)
  if [ "$(cat "$dir/result")" = ok ] && [ "$findings" -eq 0 ]; then
    verdict=none
    passed=$((passed + 1))
  else
    status=1
    failed=$((failed + 1))
    verdict="$(grep -m 1 -E '^==[0-9]+==ERROR|^SUMMARY|runtime error|ALARM|out-of-memory|deadly signal' "$dir/log" || echo 'failed, see log') [$dir/crashes]"
  fi
  printf '%-22s %12s %8s  %s\n' "$t" "${execs:-?}" "${added:-?}" "$verdict"
done
echo "fuzz: $passed passed, $failed failed"
exit $status
