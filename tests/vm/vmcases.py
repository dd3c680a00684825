"""The VM tier's cases (tests/vm/vmtest.py runs them).

Each case has a guest script (guest/cases/<name>.sh) and a host function
case_<name>(ctx, out) here that boots the guest, answers its requests and
checks the results, raising Fail or Skip. prepare() makes the data every
case needs on the host (configurations, a recording of the simulated
camera, the offline renders) and returns the files to put in the initramfs.
"""

import os
import re
import shutil
import subprocess
import time

from vmtest import (ROOT, Fail, Session, Skip, Vm, compare_region, kept_png, note, read_png,
                    read_ppm, region_bytes, run, write)

PANEL_W, PANEL_H = 3840, 2160
# The model the cases render with. "points" until the polygon renderer's
# Embree abort on AVX2 CPUs is fixed (then "polygon"); the same in the guest
# and on the host either way.
METHOD = os.environ.get("LENSLET_VM_METHOD", "points")
EMBREE_CONFIG = "isa=sse4.2\n"
# The button script of the kms case: preset 3 ("far", 53 mm) after 1 s.
KMS_BUTTONS = "1000 press preset3\n1100 release preset3\n"
KMS_PRESET_MM = 53
SIM_SIZE = (128, 106)
# The status panel's font (fonts-dejavu-core), as on the host.
FONTS = ["/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"]
# The replay camera of a one-frame recording repeats it once a second.
REPLAY = "[camera.replay]\nstall_timeout_ms = 5000\n"


def unit_config(camera=None, buttons="sim", extra=""):
    """The shipped configuration (config/lenslet.toml) with other backends."""
    with open(os.path.join(ROOT, "config", "lenslet.toml")) as f:
        text = f.read()
    text = text.replace('method = "polygon"', 'method = "%s"' % METHOD, 1)
    if camera:
        text = text.replace('[camera]\nbackend = "kinect2"', '[camera]\nbackend = "%s"' % camera, 1)
    text = text.replace('[buttons]\nbackend = "gpiod"', '[buttons]\nbackend = "%s"' % buttons, 1)
    return text + "\n" + extra


def host_run(ctx, cmd, cwd, what):
    """A host command of the build (offline render, record), in cwd with the Embree pin."""
    os.makedirs(cwd, exist_ok=True)
    write(os.path.join(cwd, ".embree3"), EMBREE_CONFIG)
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
    write(os.path.join(guest, ".embree3"), EMBREE_CONFIG)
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
        screen = read_ppm(vm.screendump(name))
        bad, _ = compare_region(screen, x0, y0, ref, tolerance)
        if bad == 0:
            return "ok"
        if time.monotonic() > deadline:
            return "timeout"
        time.sleep(1)


BOCHS_4K = ["-device", "bochs-display,xres=%d,yres=%d,vgamem=64M,romfile=" % (PANEL_W, PANEL_H)]


def case_kms(ctx, out):
    """lensletd with the kms backend on bochs-drm at 3840x2160."""
    vm = Vm(out, ctx.kernel(), ctx.initrd, "vmcase=kms", BOCHS_4K)
    eia = read_png(os.path.join(ctx.data, "kms-offline-eia.png"))
    x0, y0 = (PANEL_W - eia[0]) // 2, (PANEL_H - eia[1]) // 2  # offset_x/y_px = -1: centred

    def handler(session, words):
        if words[0] == "screendump-until-eia":
            return screendump_until(session.vm, words[1], float(words[2]), x0, y0, eia,
                                    ctx.args.tolerance)
        return "unknown"

    session = Session(vm, handler)
    try:
        session.run(timeout=240)
    finally:
        vm.stop()
    session.check(session.rc == 0, "the guest script exits 0 (got %s)" % session.rc)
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
    # kernel (EBUSY), so no commit failure also says one flip at a time.
    session.check(c is not None and c[0] >= 4 and c[2] == 0,
                  "at least 4 flips, no commit failure (one flip in flight) in the exit counters "
                  "(flips, replaced, failures: %s)" % (c,))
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
