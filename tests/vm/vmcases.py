"""The VM tier's cases (tests/vm/vmtest.py runs them).

Each case has a guest script (guest/cases/<name>.sh) and a host function
case_<name> here that answers its requests and checks the results, raising
Fail or Skip; Runner boots the guests (kms, v4l2 and gpio share one). prepare() makes the data every
case needs on the host (configurations, a recording of the simulated
camera, the offline renders) and returns the files to put in the initramfs.
"""

import hashlib
import os
import re
import math
import shutil
import struct
import subprocess
import time
import zlib

from vmtest import (ROOT, Fail, Session, Skip, Vm, compare_region, kept_png, note, read_png,
                    read_ppm, region_bytes, region_matches, run, write)

PANEL_W, PANEL_H = 3840, 2160
HERE_GUEST = os.path.join(os.path.dirname(os.path.abspath(__file__)), "guest")
# The model the cases render with: the point cloud, whose EIA is the same
# bit for bit in the guest and on the host. The polygon model's is not
# (about 1.6 % of the lens-array pixels differ, up to 128 levels: Embree's
# SSE kernels take approximate reciprocals, whose low bits qemu's emulation
# need not share with the host CPU), and under TCG one polygon frame takes
# about 100 s. Embree's kernel family is pinned the same way in both.
METHOD = os.environ.get("LENSLET_VM_METHOD", "points")
EMBREE_ISA = "sse4.2"
# The button script of the kms case: preset 3 ("far", 53 mm) after 1 s.
KMS_BUTTONS = "1000 press preset3\n1100 release preset3\n"
KMS_PRESET_MM = 53
SIM_SIZE = (128, 106)
# The status panel's font (fonts-dejavu-core), as on the host.
FONTS = ["/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"]
# The replay camera of a one-frame recording repeats it once a second.
REPLAY = "[camera.replay]\nstall_timeout_ms = 5000\n"


def edited(text, pattern, replacement):
    """`text` with the first line matching `pattern` (a regex) replaced. The
    shipped file changing under the harness fails loudly: a silent miss let
    the guest render another method than the offline EIA."""
    result, n = re.subn(pattern, replacement, text, count=1, flags=re.M)
    if n != 1:
        raise Fail("config/lenslet.toml has no line matching %r any more" % pattern)
    return result


def unit_config(camera=None, buttons="sim", extra=""):
    """The shipped configuration (config/lenslet.toml) with other backends."""
    with open(os.path.join(ROOT, "config", "lenslet.toml")) as f:
        text = f.read()
    text = edited(text, r'^method = "[a-z-]+"', 'method = "%s"' % METHOD)
    text = edited(text, r'^embree_isa = "auto"', 'embree_isa = "%s"' % EMBREE_ISA)
    # Under TCG the guest runs some 50 times slower than a unit: a frame may
    # take seconds, and so may a flip's event.
    text = edited(text, r"^watchdog_frame_age_ms = 2000", "watchdog_frame_age_ms = 600000")
    text = edited(text, r"^flip_timeout_ms = 1000 ", "flip_timeout_ms = 20000 ")
    # One render thread, so that the event loop keeps a vCPU of its own.
    text = edited(text, r"^threads = 0$", "threads = 1")
    if camera:
        text = edited(text, r'^\[camera\]\nbackend = "kinect2"', '[camera]\nbackend = "%s"' % camera)
    text = edited(text, r'^\[buttons\]\nbackend = "gpiod"', '[buttons]\nbackend = "%s"' % buttons)
    return text + "\n" + extra


def host_run(ctx, cmd, cwd, what):
    """A host command of the build (offline render, record), in cwd."""
    os.makedirs(cwd, exist_ok=True)
    r = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        raise Fail("%s failed (exit %d): %s" % (what, r.returncode, r.stdout[-1500:]))
    return r.stdout


def prepare(ctx, names):
    data = ctx.data
    shutil.rmtree(data, ignore_errors=True)
    os.makedirs(data)
    extra = [(os.path.join(data, "guest"), "/data")]
    guest = os.path.join(data, "guest")
    # One frame of the simulated camera, recorded: the guest plays it
    # through the replay camera, the host renders it offline. A plane at a
    # small resolution: under TCG a full 512 x 424 frame takes a minute.
    record_cfg = os.path.join(data, "record.toml")
    write(record_cfg, unit_config(camera="sim", extra='[camera.sim]\ngenerator = "plane"\n'
                                  '[camera.sim.plane]\nwidth = %d\nheight = %d\nstep_mm = 0.0\n'
                                  % SIM_SIZE))
    for font in FONTS:
        if os.path.exists(font):
            extra.append((font, font))
    host_run(ctx, [ctx.lenslet, "record", "--camera", "sim", "--config", record_cfg, "--frames", "1",
                   "--out", os.path.join(guest, "rec")], data, "lenslet record --camera sim")
    # The kms case's unit: the shipped panel layout, replay camera, simulated buttons.
    write(os.path.join(guest, "kms.toml"),
          unit_config(buttons="sim", extra=REPLAY + '[buttons.sim]\nscript = """\n%s"""\n' % KMS_BUTTONS))
    # The offline EIA of that frame at the preset the buttons choose.
    rec = os.path.join(guest, "rec")
    host_run(ctx, [ctx.lenslet, "render", "--config", os.path.join(guest, "kms.toml"),
                   "--camera", os.path.join(rec, "camera.toml"),
                   "--depth", os.path.join(rec, "depth", "000001.png"),
                   "--color", first_file(os.path.join(rec, "color")),
                   "--method", METHOD, "--preset", str(KMS_PRESET_MM),
                   "--out", os.path.join(data, "kms-offline-eia.png"),
                   "--panel-out", os.path.join(data, "kms-offline-panel.png")],
             data, "lenslet render")
    # The service's own panel for that frame, on the simulated display, for
    # the status panel's text lines.
    if "v4l2" in names:
        prepare_v4l2(ctx)
    if "gpio" in names:
        prepare_gpio(ctx)
    host_run(ctx, [ctx.lensletd, "--sim", "--config", os.path.join(guest, "kms.toml"),
                   "--replay", rec, "--frames", "40", "--dump-every", "40",
                   "--buttons", write_file(os.path.join(data, "kms-buttons.txt"), KMS_BUTTONS),
                   "--dump", os.path.join(data, "kms-sim")], data, "lensletd --sim")
    return extra


def write_file(path, text):
    write(path, text)
    return path


def first_file(folder):
    return os.path.join(folder, sorted(os.listdir(folder))[0])


def text_bands(img, x0, y0, w, h):
    """The rows of text in a region: (first, last) row spans whose pixels are
    not all the region's background colour (its top-left pixel)."""
    sw, _, data = img
    bg = data[(y0 * sw + x0) * 3:(y0 * sw + x0) * 3 + 3]
    blank = bg * w
    bands, start = [], None
    for y in range(h):
        row = data[((y0 + y) * sw + x0) * 3:((y0 + y) * sw + x0 + w) * 3]
        if row != blank and start is None:
            start = y
        elif row == blank and start is not None:
            bands.append((start, y))
            start = None
    if start is not None:
        bands.append((start, h))
    return bands


def guest_log(session, name="lensletd.log"):
    return session.files.get(name, "")


def keep_logs(out, session):
    for name, text in session.files.items():
        write(os.path.join(out, name), text)


def counters(log):
    """The last counters line's display figures: (flips, replaced, commit failures)."""
    found = re.findall(r"display (\d+) flips, (\d+) replaced, (\d+) commit failures", log)
    return tuple(int(v) for v in found[-1]) if found else None


def finish(session, out):
    keep_logs(out, session)
    failed = [what for ok, what in session.checks if not ok]
    for ok, what in session.checks:
        note(("ok - " if ok else "not ok - ") + what)
    if failed:
        raise Fail("%d of %d checks failed: %s" % (len(failed), len(session.checks), "; ".join(failed)))


def screendump_until(vm, name, seconds, x0, y0, ref, tolerance):
    """Screendumps until the region at (x0, y0) shows `ref`: "ok", or
    "timeout" with the last screendump kept."""
    deadline = time.monotonic() + seconds
    while True:
        if region_matches(read_ppm(vm.screendump(name)), x0, y0, ref, tolerance):
            return "ok"
        if time.monotonic() > deadline:
            return "timeout"
        time.sleep(1)


BOCHS_4K = ["-device", "bochs-display,xres=%d,yres=%d,vgamem=64M,romfile=" % (PANEL_W, PANEL_H)]
# The cases of the busybox guest, which share one boot (in this order).
BUSYBOX_CASES = ["kms", "v4l2", "gpio"]
MEMORY_MB = 1536


def run_session(vm, handler, timeout):
    """Runs the guest's current case to its VMTEST_DONE. A guest that stops
    answering (or a request that breaks) leaves the VM unusable for the
    cases after it: vm.broken."""
    session = Session(vm, handler)
    try:
        session.run(timeout=timeout)
    except BaseException:
        vm.broken = True
        raise
    session.check(session.rc == 0, "the guest script exits 0 (got %s)" % session.rc)
    return session


def boot_busybox(ctx, names, out):
    """One busybox guest that runs `names` in turn (guest/init, vmcases=)."""
    devices, append = list(BOCHS_4K), "vmcases=" + ",".join(names)
    ram_file = None
    if "gpio" in names:
        ram_file = "/dev/shm/lenslet-vm-%d-ram" % os.getpid()
        if os.path.exists(ram_file):
            os.unlink(ram_file)
        args, gpio_append = gpio_vm_args(ctx, ram_file, MEMORY_MB)
        devices += args
        append += " " + gpio_append
    devices += ["-drive", "file=%s,format=raw,if=virtio,snapshot=on,cache=unsafe" % ctx.root_image]
    vm = Vm(out, ctx.kernel(), boot_initramfs(ctx), append, devices, MEMORY_MB)
    vm.ram_file = ram_file
    vm.broken = False
    note("booting one busybox guest for %s" % " ".join(names))
    return vm


class Runner:
    """Runs the cases: the busybox ones in one guest (booted at the first of
    them; booted again for the rest if a case leaves it unusable), systemd
    in its own."""

    def __init__(self, ctx, names):
        self.ctx = ctx
        self.pending = [n for n in BUSYBOX_CASES if n in names]
        self.vm = None

    def run(self, name, out):
        if name == "systemd":
            return case_systemd(self.ctx, out)
        if self.vm is None:
            self.vm = boot_busybox(self.ctx, self.pending, out)
        self.pending.remove(name)
        self.vm.use_dir(out)
        try:
            globals()["case_" + name](self.ctx, out, self.vm)
        finally:
            if self.vm.broken or not self.pending:
                self.close()

    def close(self):
        if self.vm is not None:
            self.vm.stop()
            if self.vm.ram_file and os.path.exists(self.vm.ram_file):
                os.unlink(self.vm.ram_file)
            self.vm = None


def case_kms(ctx, out, vm):
    """lensletd with the kms backend on bochs-drm at 3840x2160."""
    eia = read_png(os.path.join(ctx.data, "kms-offline-eia.png"))
    x0, y0 = (PANEL_W - eia[0]) // 2, (PANEL_H - eia[1]) // 2  # offset_x/y_px = -1: centred

    def handler(session, words):
        if words[0] == "screendump-until-eia":
            return screendump_until(session.vm, words[1], float(words[2]), x0, y0, eia,
                                    ctx.args.tolerance)
        return "unknown"

    session = run_session(vm, handler, 600)
    log = guest_log(session)
    shutil.copy(os.path.join(ctx.data, "kms-offline-eia.png"), os.path.join(out, "offline-eia.png"))
    running = os.path.join(out, "kms-running.ppm")
    if not os.path.exists(running):
        finish(session, out)
        raise Fail("no screendump of the running service")
    kept_png(out, "kms-running")
    screen = read_ppm(running)
    session.check(screen[:2] == (PANEL_W, PANEL_H), "the screen is %dx%d (got %dx%d)" %
                  (PANEL_W, PANEL_H, screen[0], screen[1]))
    bad, worst = compare_region(screen, x0, y0, eia, ctx.args.tolerance)
    session.check(bad == 0, "the lens-array region at %d,%d equals the offline EIA (%dx%d, "
                  "tolerance %d): %d pixels differ, largest difference %d" %
                  (x0, y0, eia[0], eia[1], ctx.args.tolerance, bad, worst))
    # The status panel: its text lines as the simulated display drew them
    # (the title, the preset, the method; frame rate and camera state differ).
    sim_dir = os.path.join(ctx.data, "kms-sim")
    sim_panel = read_png(os.path.join(sim_dir, sorted(f for f in os.listdir(sim_dir)
                                                      if f.startswith("panel-"))[-1]))
    # Inside the strip left of the lens array, within the status panel's margin.
    ax, ay, area_w, area_h = 40, 40, x0 - 100, PANEL_H - 80
    sim_bands = text_bands(sim_panel, ax, ay, area_w, area_h)
    vm_bands = text_bands(screen, ax, ay, area_w, area_h)
    session.check(len(vm_bands) >= 3 and vm_bands[:3] == sim_bands[:3],
                  "the status panel's first three text lines sit where the simulated display's do "
                  "(%s vs %s)" % (vm_bands[:3], sim_bands[:3]))
    if len(vm_bands) >= 3 and len(sim_bands) >= 3:
        top, bottom = ay + sim_bands[0][0], ay + sim_bands[2][1]
        same = region_bytes(screen, ax, top, area_w, bottom - top) == \
            region_bytes(sim_panel, ax, top, area_w, bottom - top)
        session.check(same, "the status panel shows the title, 'Preset 3/3: far - 53 mm' and the "
                      "method exactly as the simulated display does")
    session.check(re.search(r"kms: /dev/dri/card0 \S+: atomic modesetting", log),
                  "the log says atomic modesetting")
    session.check(re.search(r"mode 3840x2160@\S+ set \(atomic\)", log), "the log says 3840x2160 was set")
    session.check(re.search(r"button preset3 press: preset far \(53 mm\)", log), "the log shows the press of preset3 choosing far (53 mm)")
    c = counters(log)
    # A second non-blocking commit while one is in flight is refused by the
    # kernel (EBUSY) and logged; the commit failures that the exit counters
    # count are the presents refused while the connector was off (not logged:
    # the service already says it is unplugged).
    session.check(c is not None and c[0] >= 4, "at least 4 flips in the exit counters (flips, "
                  "replaced, failures: %s)" % (c,))
    session.check(not re.search(r"flip to frame \d+ failed", log),
                  "no flip refused by the kernel (one flip in flight)")
    # Losing the mode (the connector forced off through sysfs, then detected again).
    session.check(re.search(r"panel disconnected", log) and
                  "display: unplugged; waiting for it to return" in log,
                  "with the connector off, the log says the panel is disconnected")
    session.check(re.search(r"panel back, mode 3840x2160@\S+ set again", log) and
                  "display: back; mode set again" in log,
                  "with the connector detected again, the log says 3840x2160 was set again")
    back = os.path.join(out, "kms-back.ppm")
    if os.path.exists(back):
        kept_png(out, "kms-back")
        bad, worst = compare_region(read_ppm(back), x0, y0, eia, ctx.args.tolerance)
        session.check(bad == 0, "after the mode is set again, the lens-array region equals the "
                      "offline EIA (tolerance %d): %d pixels differ, largest difference %d" %
                      (ctx.args.tolerance, bad, worst))
    else:
        session.check(False, "a screendump after the mode is set again")
    # After the stop, the console is back: the screen is what it was before
    # lensletd started (fbcon), not its last frame.
    before = os.path.join(out, "kms-before.ppm")
    after = os.path.join(out, "kms-after.ppm")
    if os.path.exists(before) and os.path.exists(after):
        kept_png(out, "kms-before")
        kept_png(out, "kms-after")
        b, a = read_ppm(before), read_ppm(after)
        session.check(b[2] == a[2], "after lensletd stops, the screen is the console's again "
                      "(equal to the screendump before it started)")
        session.check(a[2] != screen[2], "after lensletd stops, its last frame is gone")
    else:
        session.check(False, "screendumps before and after the service")
    finish(session, out)


# --- systemd -------------------------------------------------------------------

# procps: /bin/kill, which the unit's ExecReload runs.
ROOTFS_PACKAGES = "systemd,systemd-sysv,udev,dbus,kmod,procps"
# Modules of the systemd guest: its disk, its file system, the panel.
BOOT_MODULES = ["virtio_pci", "virtio_blk", "ext4", "crc32c_generic"]
ROOT_MODULES = ["bochs", "virtio_pci", "virtio_blk", "ext4", "crc32c_generic"]

VMTEST_UNIT = """[Unit]
Description=Lenslet VM tier: the case script, talking to the host on ttyS0
After=basic.target systemd-udev-trigger.service systemd-sysusers.service
[Service]
Type=oneshot
ExecStart=/cases/systemd.sh
ExecStopPost=/bin/sh -c 'echo "VMTEST_DONE rc=$EXIT_STATUS" >/dev/ttyS0; systemctl poweroff --force --force'
StandardInput=tty
StandardOutput=tty
StandardError=tty
TTYPath=/dev/ttyS0
TTYReset=no
[Install]
WantedBy=multi-user.target
"""

BOOT_INIT = """#!/bin/sh
# Mounts the root file system on /dev/vda and hands over to its init.
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
modprobe virtio_pci
modprobe virtio_blk
modprobe crc32c_generic
modprobe ext4
n=0; while [ ! -e /dev/vda ] && [ $n -lt 100 ]; do sleep 0.1; n=$((n + 1)); done
mkdir -p /newroot
mount -t ext4 -o rw /dev/vda /newroot || { echo "VMTEST_SAY cannot mount /dev/vda"; poweroff -f; }
umount /proc /sys
mount --move /dev /newroot/dev
# The busybox guest's own /init, or systemd.
if [ -x /newroot/init ]; then exec switch_root /newroot /init; fi
exec switch_root /newroot /sbin/init
"""


def copy_modules(kdir, version, root, modules):
    from vmtest import copy_into  # noqa: E402
    for mod in modules:
        out = run(["modprobe", "-d", kdir, "-S", version, "--show-depends", mod]).stdout
        for line in out.splitlines():
            parts = line.split()
            if parts and parts[0] == "insmod":
                copy_into(root, parts[1], parts[1][len(kdir):])
    for f in ["modules.order", "modules.builtin", "modules.builtin.modinfo"]:
        src = os.path.join(kdir, "lib/modules", version, f)
        if os.path.exists(src):
            copy_into(root, src, src[len(kdir):])
    run(["depmod", "-b", root, version])


def prepare_systemd(ctx):
    """The Debian root file system (mmdebstrap, cached), Lenslet installed
    into it with cmake --install, as an ext4 image; and a busybox initramfs
    that mounts it."""
    from vmtest import copy_into, ensure_tools, ldd_closure  # noqa: E402
    ensure_tools(["mmdebstrap", "mkfs.ext4"])
    cache = ctx.cache
    base = os.path.join(cache, "rootfs-base-%s.tar" %
                        hashlib.sha1(ROOTFS_PACKAGES.encode()).hexdigest()[:8])
    if not os.path.exists(base):
        note("mmdebstrap: a Debian root file system with %s (once; cached)" % ROOTFS_PACKAGES)
        codename = run(["sh", "-c", ". /etc/os-release && echo $VERSION_CODENAME"]).stdout.strip()
        r = subprocess.run(["mmdebstrap", "--variant=apt", "--include=" + ROOTFS_PACKAGES,
                            "--format=tar", codename, base + ".part"],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if r.returncode != 0:
            raise Skip("mmdebstrap failed (no Debian mirror?): " + r.stdout[-800:])
        os.rename(base + ".part", base)
    root = os.path.join(cache, "systemd-root")
    shutil.rmtree(root, ignore_errors=True)
    os.makedirs(root)
    run(["tar", "-xpf", base, "--numeric-owner", "-C", root])
    run(["cmake", "--install", ctx.build], env=dict(os.environ, DESTDIR=root))
    for lib in ldd_closure([ctx.lensletd, ctx.lenslet]):
        if not os.path.exists(os.path.join(root, lib.lstrip("/"))):
            copy_into(root, lib)
    for font in FONTS:
        if os.path.exists(font):
            copy_into(root, font)
    copy_modules(ctx.kdir, ctx.version, root, ROOT_MODULES)
    # The case: its script, the recording, the configurations.
    gdir = os.path.join(os.path.dirname(os.path.abspath(__file__)), "guest", "cases")
    for f in ["lib.sh", "systemd.sh"]:
        copy_into(root, os.path.join(gdir, f), "/cases/" + f)
        os.chmod(os.path.join(root, "cases", f), 0o755)
    share = "/usr/local/share/lenslet-vm"
    shutil.copytree(os.path.join(ctx.data, "guest", "rec"), os.path.join(root, share.lstrip("/"), "rec"))
    # As in the kms case: the replay camera on the recorded frame, preset3 pressed.
    config = unit_config(camera="replay", buttons="sim", extra=REPLAY.replace(
        "[camera.replay]\n", '[camera.replay]\nfolder = "%s/rec"\n' % share) +
        '[buttons.sim]\nscript = """\n%s"""\n' % KMS_BUTTONS)
    unit_cfg = systemd_config_path(ctx)
    write(os.path.join(root, unit_cfg.lstrip("/")), config)
    write(os.path.join(root, "cases", "stall.toml"), unit_config(
        camera="sim", buttons="sim",
        extra='[camera.sim]\ngenerator = "plane"\nfps = 5.0\n'
              '[camera.sim.plane]\nwidth = %d\nheight = %d\n'
              '[[camera.sim.faults]]\nkind = "stall"\nat_ms = 3000\nduration_ms = 600000\n' % SIM_SIZE))
    # The driver unit; nothing else on the consoles.
    write(os.path.join(root, "etc/systemd/system/vmtest.service"), VMTEST_UNIT)
    wants = os.path.join(root, "etc/systemd/system/multi-user.target.wants")
    os.makedirs(wants, exist_ok=True)
    os.symlink("/etc/systemd/system/vmtest.service", os.path.join(wants, "vmtest.service"))
    for unit in ["serial-getty@ttyS0.service", "getty@tty1.service", "systemd-timesyncd.service",
                 "apt-daily.timer", "apt-daily-upgrade.timer", "e2scrub_all.timer",
                 "fstrim.timer", "systemd-networkd.service", "dpkg-db-backup.timer"]:
        link = os.path.join(root, "etc/systemd/system", unit)
        if not os.path.lexists(link):
            os.symlink("/dev/null", link)
    # The unit's 10 s watchdog assumes a unit's speed; under TCG the event
    # loop can be starved that long (docs/vm-tier.md).
    write(os.path.join(root, "etc/systemd/system/lenslet.service.d/vm-tier.conf"),
          "[Service]\nWatchdogSec=30s\n")
    write(os.path.join(root, "etc/hostname"), "lenslet-vm\n")
    write(os.path.join(root, "etc/fstab"), "/dev/vda / ext4 rw 0 1\n")
    image = os.path.join(cache, "systemd-root.ext4")
    if os.path.exists(image):
        os.unlink(image)
    run(["mkfs.ext4", "-q", "-F", "-L", "lenslet", "-d", root, image, "1500M"])
    note("systemd root image %s" % image)
    return image, boot_initramfs(ctx)


def boot_initramfs(ctx):
    """The small initramfs that mounts the root image (/dev/vda) and hands
    over to its /init (the busybox guest) or /sbin/init (systemd). Built once
    a run."""
    from vmtest import copy_into  # noqa: E402
    cpio = os.path.join(ctx.cache, "boot-initramfs.cpio")
    if getattr(ctx, "boot_cpio", None):
        return ctx.boot_cpio
    boot = os.path.join(ctx.cache, "boot-initramfs")
    shutil.rmtree(boot, ignore_errors=True)
    for d in ["bin", "proc", "sys", "dev"]:
        os.makedirs(os.path.join(boot, d))
    copy_into(boot, shutil.which("busybox"), "/bin/busybox")
    for applet in run([shutil.which("busybox"), "--list"]).stdout.split():
        if applet != "busybox":
            os.symlink("busybox", os.path.join(boot, "bin", applet))
    copy_modules(ctx.kdir, ctx.version, boot, BOOT_MODULES)
    write(os.path.join(boot, "init"), BOOT_INIT)
    os.chmod(os.path.join(boot, "init"), 0o755)
    files = run(["sh", "-c", "cd '%s' && find . | LC_ALL=C sort" % boot]).stdout
    with open(cpio, "wb") as out:
        subprocess.run(["cpio", "-o", "-H", "newc", "--quiet"], cwd=boot, input=files.encode(),
                       stdout=out, check=True)
    ctx.boot_cpio = cpio
    return cpio


def systemd_config_path(ctx):
    """The --config= of the configured unit (build/systemd/lenslet.service)."""
    with open(os.path.join(ctx.build, "systemd", "lenslet.service")) as f:
        m = re.search(r"^ExecStart=\S+ --config=(\S+)", f.read(), re.M)
    if not m:
        raise Fail("the configured lenslet.service has no --config= in ExecStart")
    return m.group(1)


def case_systemd(ctx, out):
    """The installed unit under real systemd and udev, on bochs-drm."""
    image, cpio = prepare_systemd(ctx)
    eia = read_png(os.path.join(ctx.data, "kms-offline-eia.png"))
    x0, y0 = (PANEL_W - eia[0]) // 2, (PANEL_H - eia[1]) // 2

    def handler(session, words):
        if words[0] == "screendump-until-eia":
            return screendump_until(session.vm, words[1], float(words[2]), x0, y0, eia,
                                    ctx.args.tolerance)
        return "unknown"

    devices = BOCHS_4K + ["-drive", "file=%s,format=raw,if=virtio,snapshot=on,cache=unsafe" % image]
    vm = Vm(out, ctx.kernel(), cpio, "vmcase=systemd systemd.show_status=0", devices)
    session = Session(vm, handler)
    try:
        session.run(timeout=900)
    finally:
        vm.stop()
    session.check(session.rc == 0, "the guest script exits 0 (got %s)" % session.rc)
    for name in ["systemd-before", "systemd-running", "systemd-after"]:
        if os.path.exists(os.path.join(out, name + ".ppm")):
            kept_png(out, name)
    shutil.copy(os.path.join(ctx.data, "kms-offline-eia.png"), os.path.join(out, "offline-eia.png"))
    before, after = os.path.join(out, "systemd-before.ppm"), os.path.join(out, "systemd-after.ppm")
    if os.path.exists(before) and os.path.exists(after):
        session.check(read_ppm(before)[2] == read_ppm(after)[2],
                      "after systemctl stop, the screen is the console's again (equal to the "
                      "screendump before the start)")
    else:
        session.check(False, "screendumps before the start and after the stop")
    security = session.files.get("security.txt", "")
    m = re.search(r"Overall exposure level for lenslet.service: ([0-9.]+) (\w+)", security)
    session.check(m and float(m.group(1)) <= 2.0,
                  "systemd-analyze security lenslet.service: exposure %s (2.0 or below, OK)" %
                  (m.group(1) + " " + m.group(2) if m else "not found"))
    if m:
        note("systemd-analyze security lenslet.service: %s %s" % (m.group(1), m.group(2)))
    finish(session, out)


# --- v4l2 ----------------------------------------------------------------


V4L2_SIZE = (640, 480)  # vivid's HDMI timing (tests/vm/guest/v4l2feed.c, guest/cases/v4l2.sh)


def write_png(path, width, height, rows, depth16=False):
    """A PNG from rows of bytes: 16-bit grey (big-endian samples) or 8-bit RGB."""
    raw = b"".join(b"\x00" + r for r in rows)

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    ihdr = struct.pack(">IIBBBBB", width, height, 16 if depth16 else 8, 0 if depth16 else 2, 0, 0, 0)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) +
                chunk(b"IEND", b""))


def yuv_grey(y):
    """lensletd's YUYV conversion (hal/v4l2/v4l2_pixels.cpp) of (y, 128, 128)."""
    v = 1.164 * (y - 16)
    return max(0, min(255, int(math.floor(v + 0.5))))


def prepare_v4l2(ctx):
    """The frames vivid loops back (Y16 depth in mm, YUYV colour), the same
    frames as PNGs with the camera file, and their offline EIA."""
    w, h = V4L2_SIZE
    data = os.path.join(ctx.data, "v4l2")
    guest = os.path.join(ctx.data, "guest")
    os.makedirs(data, exist_ok=True)
    depth_rows, depth_raw, color_rows, color_raw = [], [], [], []
    for y in range(h):
        drow, crow, yuyv = [], bytearray(), bytearray()
        for x in range(w):
            # Depth only in the middle (160 x 120 px): few points, as under
            # TCG every point costs; a nearer box in its centre.
            inner = abs(x - w // 2) < w // 8 and abs(y - h // 2) < h // 8
            box = abs(x - w // 2) < w // 16 and abs(y - h // 2) < h // 16
            drow.append(0 if not inner else 1300 if box else 1500)  # mm; 0 = no depth
            luma = 16 + (x * 7 + y * 3) % 200
            g = yuv_grey(luma)
            crow += bytes([g, g, g])
            yuyv += bytes([luma, 128])  # Y, then U on even and V on odd pixels: both 128
        depth_rows.append(b"".join(struct.pack(">H", v) for v in drow))
        depth_raw.append(b"".join(struct.pack("<H", v) for v in drow))
        color_rows.append(bytes(crow))
        color_raw.append(bytes(yuyv))
    write_png(os.path.join(data, "depth.png"), w, h, depth_rows, depth16=True)
    write_png(os.path.join(data, "color.png"), w, h, color_rows)
    with open(os.path.join(guest, "depth.raw"), "wb") as f:
        f.write(b"".join(depth_raw))
    with open(os.path.join(guest, "color.raw"), "wb") as f:
        f.write(b"".join(color_raw))
    f_px = round(0.714 * w, 3)
    model = "".join("[%s]\nwidth = %d\nheight = %d\nfx = %s\nfy = %s\ncx = %s\ncy = %s\n"
                    "distortion = [0, 0, 0, 0, 0]\n\n" % (part, w, h, f_px, f_px, (w - 1) / 2,
                                                         (h - 1) / 2) for part in ("depth", "color"))
    model = "description = 'vivid as an RGB-D camera (the VM tier)'\n\n" + model + \
        "[depth_to_color]\nrotation = [1, 0, 0, 0, 1, 0, 0, 0, 1]\ntranslation_mm = [0, 0, 0]\n"
    write(os.path.join(guest, "v4l2cam.toml"), model)
    feeder = os.path.join(guest, "v4l2feed")
    run(["gcc", "-static", "-O2", "-o", feeder, os.path.join(HERE_GUEST, "v4l2feed.c")])
    run(["gcc", "-static", "-O2", "-o", os.path.join(guest, "v4l2grab"),
         os.path.join(HERE_GUEST, "v4l2grab.c")])
    write(os.path.join(guest, "v4l2.toml"), unit_config(camera="v4l2", buttons="sim", extra=(
        '[camera.v4l2]\ndepth_device = "/dev/video0"\ncolor_device = "/dev/video2"\n'
        'depth_format = "Y16"\ncolor_format = "YUYV"\ndepth_width = %d\ndepth_height = %d\n'
        'color_width = %d\ncolor_height = %d\nfps = 30.0\nstall_timeout_ms = 5000\n'
        'pairing_tolerance_ms = 100\ncamera_file = "/data/v4l2cam.toml"\n'
        '[buttons.sim]\nscript = """\n%s"""\n') % (w, h, w, h, KMS_BUTTONS)))
    host_run(ctx, [ctx.lenslet, "render", "--config", os.path.join(guest, "v4l2.toml"),
                   "--camera", os.path.join(guest, "v4l2cam.toml"),
                   "--depth", os.path.join(data, "depth.png"),
                   "--color", os.path.join(data, "color.png"),
                   "--method", METHOD, "--preset", str(KMS_PRESET_MM),
                   "--out", os.path.join(data, "offline-eia.png")], data, "lenslet render (v4l2)")


def case_v4l2(ctx, out, vm):
    """lensletd with the v4l2 camera on two vivid instances looping our frames."""
    eia = read_png(os.path.join(ctx.data, "v4l2", "offline-eia.png"))
    x0, y0 = (PANEL_W - eia[0]) // 2, (PANEL_H - eia[1]) // 2

    def handler(session, words):
        if words[0] == "screendump-until-eia":
            return screendump_until(session.vm, words[1], float(words[2]), x0, y0, eia,
                                    ctx.args.tolerance)
        return "unknown"

    session = run_session(vm, handler, 600)
    shutil.copy(os.path.join(ctx.data, "v4l2", "offline-eia.png"), os.path.join(out, "offline-eia.png"))
    running = os.path.join(out, "v4l2-running.ppm")
    if os.path.exists(running):
        kept_png(out, "v4l2-running")
        bad, worst = compare_region(read_ppm(running), x0, y0, eia, ctx.args.tolerance)
        session.check(bad == 0, "the lens-array region equals the EIA rendered offline from the "
                      "same frames: %d pixels differ (largest %d)" % (bad, worst))
    log = guest_log(session)
    session.check("camera v4l2, display kms" in log, "lensletd runs the v4l2 camera on kms")
    session.check("ready: preset" in log, "lensletd became ready on the vivid nodes")
    finish(session, out)


# --- gpio ----------------------------------------------------------------------

# pinctrl-amd's registers (drivers/pinctrl/pinctrl-amd.h): one word a pin
# at base + 4 * pin, the interrupt status of four pins a bit at 0x2f8, and
# the EOI bit the handler sets in the master word at 0xfc when it is done.
GPIO_BASE = 0x20000000  # guest physical = offset in the RAM file (q35, RAM below 2 GB)
PIN_LEVEL_TRIG, PIN_ACTIVE_LEVEL = 8, 9  # 0: edge; 2 (two bits): both edges
PIN_IRQ_ENABLE, PIN_IRQ_MASK = 11, 12    # both set: the pin interrupts
PIN_STS = 16                             # the input level
PIN_PULL_UP, PIN_PULL_DOWN = 20, 21
PIN_OUTPUT_VALUE, PIN_OUTPUT_ENABLE = 22, 23
PIN_IRQ_PENDING = (1 << 28) | (1 << 29)  # interrupt and wake status
WAKE_INT_MASTER, WAKE_INT_STATUS0, EOI = 0xFC, 0x2F8, 1 << 29
# The VM's debounce: under TCG a guest may stall for tens of ms, which the
# shipped 20 ms would take for a stable contact; the line keys (names,
# active-low, pull-up) are the shipped ones.
GPIO_SETTLE_MS, GPIO_LONG_PRESS_MS = 150, 5000
GPIO_LONG_PRESS_BUTTONS = ("next", "mode")  # the shipped [actions] long_press keys
GPIO_PRESETS = {1: ("near", 32), 2: ("middle", 43), 3: ("far", 53)}  # the shipped planes
# LEDs for the presets; preset 3's is wired to sink current (active-low).
GPIO_LEDS = [(1, "GPIO5", False), (2, "GPIO6", False), (3, "GPIO13", True)]


def shipped_buttons():
    """(button, line name) of the shipped [[buttons.gpiod.line]] tables."""
    with open(os.path.join(ROOT, "config", "lenslet.toml")) as f:
        text = f.read()
    return re.findall(r'\[\[buttons\.gpiod\.line\]\]\s*button = "(\w+)"\s*line = "(\w+)"', text)


def prepare_gpio(ctx):
    from vmtest import Skip  # noqa: E402
    guest = os.path.join(ctx.data, "guest")
    aml_dir = os.path.join(ctx.data, "acpi")
    os.makedirs(aml_dir, exist_ok=True)
    r = subprocess.run(["iasl", "-p", os.path.join(aml_dir, "vmgpio"),
                        os.path.join(HERE_GUEST, "vmgpio.asl")],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        raise Fail("iasl vmgpio.asl: " + r.stdout[-1500:])
    if len(shipped_buttons()) < 3:
        raise Fail("config/lenslet.toml: the [[buttons.gpiod.line]] tables were not found")
    leds = "".join('[[buttons.gpiod.led]]\npreset = %d\nline = "%s"\nactive_low = %s\n' %
                   (p, line, "true" if low else "false") for p, line, low in GPIO_LEDS)
    text = unit_config(buttons="gpiod", extra=REPLAY)
    text = text.replace("settle_ms = 20 ", "settle_ms = %d " % GPIO_SETTLE_MS, 1)
    text = text.replace("long_press_ms = 1000 ", "long_press_ms = %d " % GPIO_LONG_PRESS_MS, 1)
    # The LED tables go into [buttons.gpiod], before the next table.
    text = text.replace("\n[actions]\n", "\n" + leds + "\n[actions]\n", 1)
    if "[[buttons.gpiod.led]]" not in text or "settle_ms = %d" % GPIO_SETTLE_MS not in text:
        raise Fail("config/lenslet.toml changed: the gpio case cannot place its keys")
    write(os.path.join(guest, "gpio.toml"), text)
    rec = os.path.join(guest, "rec")
    for index, (_, mm) in GPIO_PRESETS.items():
        host_run(ctx, [ctx.lenslet, "render", "--config", os.path.join(guest, "gpio.toml"),
                       "--camera", os.path.join(rec, "camera.toml"),
                       "--depth", os.path.join(rec, "depth", "000001.png"),
                       "--color", first_file(os.path.join(rec, "color")),
                       "--method", METHOD, "--preset", str(mm),
                       "--out", os.path.join(ctx.data, "gpio-preset%d-eia.png" % index)],
                 ctx.data, "lenslet render (gpio preset %d)" % index)
    if not os.path.isdir("/dev/shm"):
        raise Skip("no /dev/shm for the guest RAM the host shares")


def gpio_vm_args(ctx, ram_file, memory_mb):
    """qemu arguments and kernel parameters of the fake GPIO block."""
    args = ["-object", "memory-backend-file,id=ram0,size=%dM,mem-path=%s,share=on" %
            (memory_mb, ram_file), "-machine", "memory-backend=ram0",
            "-acpitable", "file=" + os.path.join(ctx.data, "acpi", "vmgpio.aml")]
    return args, "nokaslr memmap=4K$0x%x" % GPIO_BASE


class GpioBlock:
    """The host's side of the fake GPIO block: the pin words in the shared
    RAM file, and edges raised through the SCI (QMP system_powerdown)."""

    def __init__(self, vm, ram_file):
        import mmap  # noqa: E402
        self.vm = vm
        deadline = time.monotonic() + 30
        while not os.path.exists(ram_file) or os.path.getsize(ram_file) < GPIO_BASE + 4096:
            if time.monotonic() > deadline:
                raise Fail("qemu made no RAM file " + ram_file)
            time.sleep(0.05)
        self.fd = os.open(ram_file, os.O_RDWR)
        self.mem = mmap.mmap(self.fd, 4096, offset=GPIO_BASE)
        self.lines = {}  # name -> pin

    def close(self):
        self.mem.close()
        os.close(self.fd)

    def word(self, offset):
        return struct.unpack_from("<I", self.mem, offset)[0]

    def set_word(self, offset, value):
        struct.pack_into("<I", self.mem, offset, value)

    def pin(self, name):
        return int(name[len("GPIO"):])  # vmgpio.asl names pin n "GPIOn"

    def bit(self, name, bit):
        return (self.word(4 * self.pin(name)) >> bit) & 1

    def set_level(self, name, level, pending):
        """The pin's input level, and its interrupt status if pending."""
        p = self.pin(name)
        w = self.word(4 * p) & ~(1 << PIN_STS) & ~PIN_IRQ_PENDING
        w |= (level << PIN_STS) | ((1 << 28) if pending else 0)
        self.set_word(4 * p, w)
        status = self.word(WAKE_INT_STATUS0)
        self.set_word(WAKE_INT_STATUS0, (status | (1 << (p // 4))) if pending else
                      status & ~(1 << (p // 4)))

    def interrupt(self, wait):
        """Raises the SCI; with wait, until the handler has set EOI (bool)."""
        self.set_word(WAKE_INT_MASTER, self.word(WAKE_INT_MASTER) & ~EOI)
        self.vm.qmp_cmd("system_powerdown")
        deadline = time.monotonic() + 10
        while wait and not self.word(WAKE_INT_MASTER) & EOI:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.002)
        return True

    def edge(self, name, levels, gap_s):
        """The input goes through `levels` (contact bounce: a few ms apart,
        with an interrupt each), then settles on the last one, which a final
        interrupt with the EOI handshake makes sure the kernel read."""
        for level in levels:
            self.set_level(name, level, True)
            self.interrupt(wait=False)
            time.sleep(gap_s)
        time.sleep(0.1)  # the burst's handlers are done
        self.set_level(name, levels[-1], True)
        ok = self.interrupt(wait=True)
        self.set_level(name, levels[-1], False)
        return ok


def case_gpio(ctx, out, vm):
    """lensletd with the gpiod buttons on pinctrl-amd (a fake ACPI GPIO block
    in host-shared guest RAM), the host pressing the preset buttons."""
    buttons = dict(shipped_buttons())
    eias = {i: read_png(os.path.join(ctx.data, "gpio-preset%d-eia.png" % i)) for i in GPIO_PRESETS}
    some = next(iter(eias.values()))
    x0, y0 = (PANEL_W - some[0]) // 2, (PANEL_H - some[1]) // 2
    ram_file = vm.ram_file
    if ram_file is None:
        raise Fail("the guest was booted without the fake GPIO block")
    block = None
    presses, shown = [], []  # the buttons pressed, the preset expected after each

    def expected_leds(preset):
        return {line: int((p == preset) != low) for p, line, low in GPIO_LEDS}

    def leds_now():
        return {line: (block.bit(line, PIN_OUTPUT_VALUE), block.bit(line, PIN_OUTPUT_ENABLE))
                for _, line, _ in GPIO_LEDS}

    def handler(session, words):
        nonlocal block
        if block is None:
            block = GpioBlock(session.vm, ram_file)
        if words[0] == "gpio-idle":
            for line in buttons.values():  # released: high through the pull-up
                block.set_level(line, 1, False)
            return "ok"
        if words[0] == "gpio-check-lines":
            bad = []
            for button, line in buttons.items():
                w = block.word(4 * block.pin(line))
                if not (w >> PIN_PULL_UP) & 1 or (w >> PIN_PULL_DOWN) & 1:
                    bad.append("%s %s: no pull-up (word %08x)" % (button, line, w))
                if not (w >> PIN_IRQ_ENABLE) & 1 or not (w >> PIN_IRQ_MASK) & 1 or \
                        (w >> PIN_LEVEL_TRIG) & 1 or (w >> PIN_ACTIVE_LEVEL) & 3 != 2:
                    bad.append("%s %s: not both edges (word %08x)" % (button, line, w))
                if (w >> PIN_OUTPUT_ENABLE) & 1:
                    bad.append("%s %s: an output" % (button, line))
            for _, line, _ in GPIO_LEDS:
                if not block.bit(line, PIN_OUTPUT_ENABLE):
                    bad.append("LED %s: not an output" % line)
            session.check(not bad, "on the host: the %d button lines have the pull-up enabled and "
                          "both-edge interrupts, the LED lines are outputs%s" %
                          (len(buttons), (": " + "; ".join(bad)) if bad else ""))
            start = expected_leds(2)
            got = {line: v for line, (v, _) in leds_now().items()}
            session.check(got == start, "on the host: the LEDs show the start preset 2 (%s, "
                          "expected %s)" % (got, start))
            return "ok" if not bad else "bad"
        if words[0] == "gpio-press":
            button = words[1]
            line = buttons[button]
            presses.append(button)
            shown.append(None)
            # Active-low: pressed pulls the line to 0; bounce on both edges.
            ok = block.edge(line, [0, 1, 0, 1, 0], 0.002)
            time.sleep(0.4)  # held
            ok = block.edge(line, [1, 0, 1, 0, 1], 0.002) and ok
            return "ok" if ok else "no-eoi"
        if words[0] == "gpio-screen":
            shown[-1] = int(words[1])
            return screendump_until(session.vm, "gpio-%d-preset%s" % (len(presses), words[1]),
                                    float(words[2]), x0, y0, eias[int(words[1])],
                                    ctx.args.tolerance)
        if words[0] == "gpio-leds":
            want = expected_leds(int(words[1]))
            deadline = time.monotonic() + float(words[2])
            while True:
                got = {line: v for line, (v, _) in leds_now().items()}
                if got == want:
                    return "ok"
                if time.monotonic() > deadline:
                    return "got-%s" % ",".join("%s=%d" % kv for kv in sorted(got.items()))
                time.sleep(0.2)
        return "unknown"

    try:
        session = run_session(vm, handler, 600)
    finally:
        if block is not None:
            block.close()
    for f in sorted(os.listdir(out)):
        if f.startswith("gpio-") and f.endswith(".ppm"):
            kept_png(out, f[:-4])
    for i in GPIO_PRESETS:
        shutil.copy(os.path.join(ctx.data, "gpio-preset%d-eia.png" % i),
                    os.path.join(out, "offline-eia-preset%d.png" % i))
    log = guest_log(session)
    # A logged line is a press that changed the preset; every press here
    # does (and "next" twice: a bounce seen as two presses would skip one).
    # A button with a long-press action too (the shipped "next") acts when
    # released, short of the long press.
    seen = re.findall(r"button (\S+) (press|release|long-press): preset (\w+) \((\d+) mm\)",
                      log)
    want = [(b, "release" if b in GPIO_LONG_PRESS_BUTTONS else "press", GPIO_PRESETS[p][0],
             str(GPIO_PRESETS[p][1])) for b, p in zip(presses, shown) if p is not None]
    session.check(seen == want and len(want) == 4,
                  "each bounced press is one press in the log, choosing the preset expected "
                  "(log %s, expected %s)" % (seen, want))
    session.check("buttons: " in log and "refuses bias" not in log and "reads pressed" not in log,
                  "no bias warning (the chip applied the pull-up)")
    finish(session, out)
