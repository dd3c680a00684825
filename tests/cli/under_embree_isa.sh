#!/bin/sh
# Runs a command with every Embree scene of the process pinned to one kernel
# family (LENSLET_EMBREE_ISA), so that CI exercises each family this CPU
# offers, not only the best. Exits 77 (CTest: skipped) where the CPU lacks
# the family.
#
#   sh under_embree_isa.sh <sse4.2|avx|avx2|avx512> <command> [args...]
set -u
if [ $# -lt 2 ]; then
  echo "usage: $0 <sse4.2|avx|avx2|avx512> <command> [args...]" >&2
  exit 2
fi
isa=$1
shift
flags=$(grep -m1 '^flags' /proc/cpuinfo)
has() {
  for f in "$@"; do
    case " $flags " in
      *" $f "*) ;;
      *) return 1 ;;
    esac
  done
}
case $isa in
  sse4.2) needs="sse4_2" ;;
  avx) needs="avx" ;;
  avx2) needs="avx2 fma bmi2" ;;
  avx512) needs="avx512f avx512cd avx512dq avx512bw avx512vl" ;;
  *) echo "$0: unknown Embree ISA '$isa'" >&2; exit 2 ;;
esac
# shellcheck disable=SC2086
if ! has $needs; then
  echo "skipped: this CPU lacks $needs, which Embree's $isa kernels need"
  exit 77
fi
echo "# Embree kernels pinned to $isa"
LENSLET_EMBREE_ISA=$isa exec "$@"
