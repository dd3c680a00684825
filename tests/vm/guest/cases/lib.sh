# Helpers of the guest case scripts (sourced; busybox sh).

# host REQUEST...: asks the host harness (one line on the serial console);
# its one-line answer is left in $reply.
host() {
  echo "@@ $*" >/dev/console
  read -r reply </dev/console
}

# check WHAT COMMAND...: a check made in the guest, reported to the host.
check() {
  what=$1
  shift
  if "$@"; then
    echo "VMTEST_CHECK ok $what"
  else
    echo "VMTEST_CHECK fail $what"
  fi
}

# wait_for FILE PATTERN SECONDS: until FILE has a line matching PATTERN,
# for at most SECONDS of the guest's uptime.
wait_for() {
  end=$(($(cut -d. -f1 /proc/uptime) + $3))
  while [ "$(cut -d. -f1 /proc/uptime)" -lt "$end" ]; do
    grep -q "$2" "$1" 2>/dev/null && return 0
    sleep 0.2
  done
  grep -q "$2" "$1" 2>/dev/null && return 0
  echo "VMTEST_SAY '$2' not in $1 after $3 s"
  return 1
}

# send_file NAME FILE: the file's text back to the host as NAME.
send_file() {
  echo "VMTEST_LOG_BEGIN $1"
  cat "$2"
  echo "VMTEST_LOG_END"
}
