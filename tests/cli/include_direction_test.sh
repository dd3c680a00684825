#!/bin/sh
# The include direction of docs/ARCHITECTURE.md holds over the source tree
# (scripts/check-include-direction.sh), and the check does fail on an
# upward include, a sibling include and an unrooted one.
#
#   sh include_direction_test.sh <source root>
set -u
ROOT=$1
CHECK="$ROOT/scripts/check-include-direction.sh"
TMP=$(mktemp -d "${TMPDIR:-/tmp}/lenslet_includes.XXXXXX") || exit 1
trap 'rm -rf "$TMP"' EXIT
passed=0
failed=0
ok() { passed=$((passed + 1)); echo "ok - $1"; }
not_ok() { failed=$((failed + 1)); echo "not ok - $1"; }

if out=$(sh "$CHECK" "$ROOT" 2>&1); then
  ok "the source tree includes only downward"
else
  not_ok "the source tree has includes against the architecture:"; echo "$out" | sed 's/^/#   /'
fi

# A tree of one file per case: each must be reported, naming file and line.
refuses() {  # <description> <file> <include line> <expected text>
  rm -rf "$TMP/tree" && mkdir -p "$TMP/tree/$(dirname "$2")"
  printf '#pragma once\n%s\n' "$3" > "$TMP/tree/$2"
  if out=$(sh "$CHECK" "$TMP/tree" 2>&1); then
    not_ok "$1: not reported"
  elif echo "$out" | grep -qF "$2:2: $4"; then
    ok "$1"
  else
    not_ok "$1: reported as"; echo "$out" | sed 's/^/#   /'
  fi
}
refuses "pipeline including hal" pipeline/core/a.h '#include "hal/clock.h"' 'pipeline includes "hal/clock.h"'
refuses "hal including firmware" hal/kms/a.h '#include "firmware/service.h"' 'hal includes "firmware/service.h"'
refuses "hal including config (a sibling)" hal/src/a.cpp '#include "config/unit_config.h"' 'hal includes "config/unit_config.h"'
refuses "sim including tools" sim/world/a.h '#include "tools/lenslet/commands.h"' 'sim includes'
refuses "firmware including tools (a sibling)" firmware/a.h '#include "tools/lenslet/commands.h"' 'firmware includes'
refuses "an unrooted include" sim/hal/a.h '#include "sim_camera.h"' '"sim_camera.h" is not a project-rooted include'
refuses "a test header from the product" firmware/a.cpp '#include "tests/support/x.h"' '"tests/support/x.h" is not a project-rooted include'

rm -rf "$TMP/tree" && mkdir -p "$TMP/tree/firmware" "$TMP/tree/pipeline/core"
printf '#include "pipeline/core/result.h"\n#include "sim/hal/sim_backends.h"\n#include "firmware/service.h"\n' > "$TMP/tree/firmware/main.cpp"
printf '#include <vector>\n#include "pipeline/core/vec3.h"\n' > "$TMP/tree/pipeline/core/a.h"
if out=$(sh "$CHECK" "$TMP/tree" 2>&1); then
  ok "downward and same-layer includes pass"
else
  not_ok "downward includes reported:"; echo "$out" | sed 's/^/#   /'
fi

echo "# $passed passed, $failed failed"
[ "$failed" -eq 0 ]
