#!/bin/sh
# Checks that every project #include points down the architecture's layers
# (docs/ARCHITECTURE.md, "Modules"):
#
#   pipeline  <-  config, hal  <-  sim  <-  firmware, tools
#
# A file may include its own layer and the layers below it, never a layer
# above nor a sibling (config and hal, firmware and tools), and only with a
# project-rooted spelling ("pipeline/core/result.h"). The build enforces the
# same for every file it compiles (cmake/LensletIncludeRoots.cmake); this
# check covers headers no source includes as well. Prints each violation as
# file:line and exits 1 if there is one.
#
#   sh scripts/check-include-direction.sh [source root]
set -u
root=${1:-$(cd "$(dirname "$0")/.." && pwd)}
cd "$root" || exit 2
files=$(find pipeline config hal sim firmware tools -type f \( -name '*.h' -o -name '*.cpp' \) 2>/dev/null | sort)
[ -n "$files" ] || { echo "no sources under $root"; exit 2; }
# shellcheck disable=SC2086
awk '
  function layer(room) {
    if (room == "pipeline") return 0
    if (room == "config" || room == "hal") return 1
    if (room == "sim") return 2
    if (room == "firmware" || room == "tools") return 3
    return -1
  }
  FNR == 1 { split(FILENAME, parts, "/"); from = parts[1] }
  /^[ \t]*#[ \t]*include[ \t]*"/ {
    target = $0
    sub(/^[^"]*"/, "", target); sub(/".*$/, "", target)
    split(target, t, "/"); to = t[1]
    if (index(target, "/") == 0 || layer(to) < 0) {
      printf "%s:%d: \"%s\" is not a project-rooted include (pipeline/, config/, hal/, sim/, firmware/, tools/)\n", FILENAME, FNR, target
      bad = 1
    } else if (to != from && layer(to) >= layer(from)) {
      printf "%s:%d: %s includes \"%s\": %s may include only the layers below it\n", FILENAME, FNR, from, target, from
      bad = 1
    }
  }
  /^[ \t]*#[ \t]*include[ \t]*<(pipeline|config|hal|sim|firmware|tools)\// {
    printf "%s:%d: project header in <>: use quotes\n", FILENAME, FNR
    bad = 1
  }
  END { exit bad }
' $files
