#!/bin/sh
# systemd: the installed unit under the real systemd and udev of a Debian
# root file system (mmdebstrap), on bochs-drm. Run by vmtest.service as root.
. /cases/lib.sh
# The configuration file the installed unit names (--config=).
CONFIG=$(systemctl show -p ExecStart --value lenslet | sed -n 's/.*--config=\([^ ;]*\).*/\1/p')
stty -echo 2>/dev/null
echo "VMTEST_BOOTED case=systemd uptime=$(cut -d' ' -f1 /proc/uptime)"
show() { systemctl show -p "$1" --value lenslet; }
udevadm settle -t 60
check "udev loaded bochs: /dev/dri/card0 exists" test -e /dev/dri/card0
check "the udev rules give /dev/dri/card0 to group video" [ "$(stat -c %G /dev/dri/card0)" = video ]
check "systemd-sysusers made the lenslet user" getent passwd lenslet
printf '\n  Lenslet VM tier: the console before lensletd\n' >/dev/tty1
sleep 1
host screendump systemd-before

# --- start: READY as lenslet, with its devices
cp "$CONFIG" /tmp/good.toml
systemctl start lenslet
check "systemctl start lenslet returns 0 (READY=1 came)" [ $? -eq 0 ]
check "the unit is active (running)" [ "$(show ActiveState)/$(show SubState)" = active/running ]
pid=$(show MainPID)
check "lensletd runs as user lenslet" [ "$(stat -c %U /proc/$pid)" = lenslet ]
video=$(getent group video | cut -d: -f3)
check "lensletd has the video group (gid $video)" grep -q "^Groups:.*\b$video\b" /proc/$pid/status
host screendump-until-eia systemd-running 180
check "the host saw the offline EIA on the screen ($reply)" [ "$reply" = ok ]

# --- reload with a broken file keeps the running configuration
echo 'this is not = [ toml' >>"$CONFIG"
systemctl reload lenslet
check "systemctl reload returns 0" [ $? -eq 0 ]
wait_for_journal() {
  n=0
  while [ $n -lt "$2" ]; do
    journalctl -u lenslet --no-pager -o cat | grep -q "$1" && return 0
    sleep 1
    n=$((n + 1))
  done
  echo "VMTEST_SAY '$1' not in the journal after $2 s"
  return 1
}
check "the broken file is refused, the running one kept (journal)" \
  wait_for_journal 'SIGHUP: new configuration refused, the running one is kept' 60
check "the same process still runs" [ "$(show MainPID)" = "$pid" ]
check "the unit is still active" [ "$(show ActiveState)" = active ]
cp /tmp/good.toml "$CONFIG"

# --- a bad configuration exits 78 and is not restarted
systemctl stop lenslet
systemctl reset-failed lenslet 2>/dev/null
printf '[no_such_table]\nkey = 1\n' >>"$CONFIG"
systemctl start lenslet
check "systemctl start fails with the bad file" [ $? -ne 0 ]
sleep 4  # longer than RestartSec=2s: a restart would have begun
check "the service exited 78 (got $(show ExecMainStatus))" [ "$(show ExecMainStatus)" = 78 ]
check "it was not restarted (NRestarts $(show NRestarts))" [ "$(show NRestarts)" = 0 ]
check "the unit is failed" [ "$(show ActiveState)" = failed ]
systemctl reset-failed lenslet

# --- a stalled camera stops the watchdog pings; systemd restarts the unit
# A short watchdog for this part only (the image's 30 s keeps a healthy,
# slow guest from being restarted elsewhere); after vm-tier.conf in order.
mkdir -p /run/systemd/system/lenslet.service.d
printf '[Service]\nWatchdogSec=8s\n' >/run/systemd/system/lenslet.service.d/zz-stall.conf
systemctl daemon-reload
check "the stall part's 8 s watchdog is in force (drop-ins: $(show DropInPaths))" \
  sh -c "systemctl show -p DropInPaths --value lenslet | grep -q zz-stall.conf"
cp /cases/stall.toml "$CONFIG"
systemctl start lenslet
check "the stalling unit starts" [ $? -eq 0 ]
n=0
while [ "$(show NRestarts)" = 0 ] && [ $n -lt 120 ]; do sleep 1; n=$((n + 1)); done
check "systemd restarted the unit (NRestarts $(show NRestarts))" [ "$(show NRestarts)" -ge 1 ]
check "because of the watchdog (journal)" sh -c \
  "journalctl -u lenslet --no-pager | grep -q 'Watchdog timeout'"
systemctl stop lenslet
systemctl reset-failed lenslet 2>/dev/null
rm /run/systemd/system/lenslet.service.d/zz-stall.conf
systemctl daemon-reload
cp /tmp/good.toml "$CONFIG"

# --- stop returns the console
systemctl start lenslet
check "starts again with the good file" [ $? -eq 0 ]
host screendump-until-eia systemd-running2 180
check "the offline EIA is on the screen again ($reply)" [ "$reply" = ok ]
systemctl stop lenslet
check "systemctl stop returns 0" [ $? -eq 0 ]
check "the service stopped cleanly (ExecMainStatus $(show ExecMainStatus))" [ "$(show ExecMainStatus)" = 0 ]
sleep 1
host screendump systemd-after

systemd-analyze security lenslet.service >/tmp/security.txt 2>&1
send_file security.txt /tmp/security.txt
journalctl -u lenslet --no-pager -o short-monotonic >/tmp/journal.txt 2>&1
send_file journal.txt /tmp/journal.txt
exit 0
