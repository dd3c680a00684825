#!/bin/sh
# gpio: lensletd with the gpiod buttons on the kernel's pinctrl-amd, bound to
# the SSDT's fake AMD GPIO block (tests/vm/guest/vmgpio.asl) whose registers
# the host writes; the host presses the preset buttons, with contact bounce,
# and reads the preset LEDs back.
. /cases/lib.sh
# The power button event enables the SCI that carries the GPIO interrupts.
modprobe button
modprobe bochs
n=0; while { [ ! -e /dev/gpiochip0 ] || [ ! -e /dev/dri/card0 ]; } && [ $n -lt 100 ]; do sleep 0.1; n=$((n + 1)); done
check "pinctrl-amd gave /dev/gpiochip0" [ -e /dev/gpiochip0 ]
chip=$(readlink -f /sys/bus/gpio/devices/gpiochip0)
echo "VMTEST_SAY gpiochip0: $chip, $(cat /sys/class/gpio/gpiochip*/ngpio 2>/dev/null | head -1) lines"
check "gpiochip0 is the SSDT's AMDI0030 device" sh -c "echo '$chip' | grep -q AMDI0030"
check "pinctrl-amd shares the SCI (irq 9)" grep -q "9:.*pinctrl_amd" /proc/interrupts
# Released buttons, pulled up (the host models the pull-up it will check).
host gpio-idle
lensletd --config /data/gpio.toml --replay /data/rec >/tmp/lensletd.log 2>&1 &
pid=$!
check "lensletd says ready" wait_for /tmp/lensletd.log 'ready:' 120
host gpio-check-lines
check "the button and LED lines are configured as on a unit ($reply)" [ "$reply" = ok ]
# Each press with bounce; "next" twice: a press seen twice would skip a preset.
for step in preset3:3 preset1:1 next:2 next:3; do
  b=${step%:*}
  p=${step#*:}
  host gpio-press "$b"
  check "the host pressed $b ($reply)" [ "$reply" = ok ]
  host gpio-screen "$p" 120
  check "after $b, the host saw preset $p's EIA on the screen ($reply)" [ "$reply" = ok ]
  host gpio-leds "$p" 30
  check "after $b, the LEDs show preset $p ($reply)" [ "$reply" = ok ]
done
kill -TERM $pid
wait $pid
rc=$?
check "lensletd exits 0 after SIGTERM (got $rc)" [ "$rc" -eq 0 ]
send_file lensletd.log /tmp/lensletd.log
