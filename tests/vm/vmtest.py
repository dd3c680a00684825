#!/usr/bin/env python3
"""The VM tier: the real lensletd against the Linux kernel's own drivers.

Boots Debian's own kernel package in qemu (TCG, no KVM needed) with a
busybox root file system (an ext4 image) that holds our real `lensletd` and
`lenslet` and their shared libraries, runs one guest script per case
(tests/vm/guest/cases/; kms, v4l2 and gpio in one boot), and checks the
results on the host: QMP screendumps against the EIA that the
same build renders offline, the guest's log, exit codes.

    vmtest.py --build BUILD [--keep DIR] [--tolerance N] [CASE...]

Prints one line per case, `case=<name> result=pass|fail|skip seconds=<n>`,
with `# ` lines before it saying what was checked. Exits 0 when no case
failed and at least one passed, 77 when every case skipped (prerequisites
missing and not installable), 1 otherwise.

The guest talks to the host over the serial console: it prints `@@ <request>`
lines (e.g. `@@ screendump kms-1`) and reads the host's one-line answer;
`VMTEST_CHECK ok|fail <what>` lines are checks made in the guest;
`VMTEST_LOG_BEGIN <name>` ... `VMTEST_LOG_END` carry a guest file back;
`VMTEST_DONE rc=N` ends the case. Everything it prints is kept as the serial
log. Downloads and builds are cached under BUILD/vm/.
"""

import argparse
import hashlib
import json
import os
import select
import shutil
import socket
import struct
import subprocess
import sys
import time
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
CASES = ["kms", "v4l2", "gpio", "systemd"]
# Host tools, by the Debian package that installs them.
PACKAGES = {
    "qemu-system-x86_64": "qemu-system-x86",
    "busybox": "busybox-static",
    "cpio": "cpio",
    "depmod": "kmod",
    "iasl": "acpica-tools",
    "mmdebstrap": "mmdebstrap",
    "mkfs.ext4": "e2fsprogs",
}


class Skip(Exception):
    """A prerequisite is missing and cannot be installed here."""


class Fail(Exception):
    """A check failed."""


def note(text):
    print("# " + text, flush=True)


def run(cmd, **kw):
    kw.setdefault("check", True)
    kw.setdefault("stdout", subprocess.PIPE)
    kw.setdefault("stderr", subprocess.STDOUT)
    kw.setdefault("text", True)
    return subprocess.run(cmd, **kw)


# --- set-up -------------------------------------------------------------------


def ensure_tools(names):
    """Installs the Debian packages of missing tools (as root), else Skip."""
    missing = [n for n in names if shutil.which(n) is None and not os.path.exists("/sbin/" + n)]
    if not missing:
        return
    pkgs = sorted({PACKAGES[n] for n in missing})
    if os.geteuid() != 0:
        raise Skip("missing %s (packages %s) and not root to install them" %
                   (" ".join(missing), " ".join(pkgs)))
    note("installing " + " ".join(pkgs))
    cmd = ["apt-get", "install", "-y", "--no-install-recommends"] + pkgs
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    if subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL).returncode != 0:
        if subprocess.run(["apt-get", "update"], stdout=subprocess.DEVNULL).returncode != 0 or \
           subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL).returncode != 0:
            raise Skip("cannot install " + " ".join(pkgs) + " with apt-get")


def kernel_package():
    """The package linux-image-amd64 depends on, e.g. linux-image-6.1.0-58-amd64."""
    out = run(["apt-cache", "depends", "linux-image-amd64"], check=False).stdout
    for line in out.splitlines():
        line = line.strip()
        if line.startswith("Depends: linux-image-"):
            return line.split()[1]
    raise Skip("apt knows no linux-image-amd64 (no Debian apt sources?)")


def fetch_kernel(cache):
    """Downloads and unpacks Debian's kernel package once; returns (dir, version)."""
    pkg = kernel_package()
    version = pkg[len("linux-image-"):]
    kdir = os.path.join(cache, "kernel", pkg)
    if not os.path.exists(os.path.join(kdir, ".ok")):
        dl = os.path.join(cache, "download")
        os.makedirs(dl, exist_ok=True)
        os.chmod(dl, 0o777)  # apt's sandbox user writes here
        note("downloading " + pkg)
        if subprocess.run(["apt-get", "download", pkg], cwd=dl, stdout=subprocess.DEVNULL,
                          stderr=subprocess.DEVNULL).returncode != 0:
            raise Skip("apt-get download %s failed (no network to the Debian mirror?)" % pkg)
        deb = [f for f in os.listdir(dl) if f.startswith(pkg + "_") and f.endswith(".deb")]
        shutil.rmtree(kdir, ignore_errors=True)
        os.makedirs(kdir)
        run(["dpkg-deb", "-x", os.path.join(dl, sorted(deb)[-1]), kdir])
        run(["depmod", "-b", kdir, version])
        open(os.path.join(kdir, ".ok"), "w").close()
    vmlinux = os.path.join(kdir, "boot", "vmlinux-" + version)
    if not os.path.exists(vmlinux):
        extract_vmlinux(os.path.join(kdir, "boot", "vmlinuz-" + version), vmlinux)
    return kdir, version


def extract_vmlinux(bzimage, dest):
    """The uncompressed ELF kernel inside a bzImage (Debian's is xz). qemu
    boots it directly through its PVH entry (CONFIG_PVH): under TCG the
    bzImage's own decompressor took 35-40 s of every boot on a loaded
    machine, the host's lzma under a second."""
    import lzma  # noqa: E402
    with open(bzimage, "rb") as f:
        data = f.read()
    start = data.find(b"\xfd7zXZ\x00")
    if start < 0:
        raise Fail("%s: no xz payload (not Debian's amd64 kernel?)" % bzimage)
    elf = lzma.LZMADecompressor(format=lzma.FORMAT_XZ).decompress(data[start:])
    if elf[:4] != b"\x7fELF":
        raise Fail("%s: the xz payload is not an ELF kernel" % bzimage)
    with open(dest + ".part", "wb") as f:
        f.write(elf)
    os.rename(dest + ".part", dest)


def ldd_closure(binaries):
    libs = set()
    for b in binaries:
        for line in run(["ldd", b]).stdout.splitlines():
            parts = line.split()
            if "=>" in parts and len(parts) >= 3 and parts[2].startswith("/"):
                libs.add(parts[2])
            elif parts and parts[0].startswith("/"):
                libs.add(parts[0])  # the loader
    return sorted(libs)


def copy_into(root, path, dest=None):
    target = os.path.join(root, (dest or path).lstrip("/"))
    os.makedirs(os.path.dirname(target), exist_ok=True)
    shutil.copy2(os.path.realpath(path), target)


MODULES = ["bochs", "virtio-gpu", "vivid", "button", "virtio_console"]


def build_root(cache, kdir, version, build, extra):
    """The busybox guest's root file system, as an ext4 image: busybox, the
    modules, lensletd, lenslet and their libraries, and the cases."""
    root = os.path.join(cache, "busybox-root")
    shutil.rmtree(root, ignore_errors=True)
    for d in ["bin", "sbin", "usr/bin", "usr/sbin", "proc", "sys", "dev", "tmp", "etc", "cases"]:
        os.makedirs(os.path.join(root, d), exist_ok=True)
    busybox = shutil.which("busybox")
    copy_into(root, busybox, "/bin/busybox")
    for applet in run([busybox, "--list"]).stdout.split():
        if applet != "busybox":  # a busybox -> busybox link loops (ELOOP at init)
            link = os.path.join(root, "bin", applet)
            if not os.path.exists(link):
                os.symlink("busybox", link)
    # Modules with their dependencies, at their tree paths, then depmod.
    for mod in MODULES:
        out = run(["modprobe", "-d", kdir, "-S", version, "--show-depends", mod]).stdout
        for line in out.splitlines():
            parts = line.split()
            if parts and parts[0] == "insmod":
                ko = parts[1]
                copy_into(root, ko, ko[len(kdir):])
    for f in ["modules.order", "modules.builtin", "modules.builtin.modinfo"]:
        src = os.path.join(kdir, "lib/modules", version, f)
        if os.path.exists(src):
            copy_into(root, src, src[len(kdir):])
    run(["depmod", "-b", root, version])
    # Our binaries and their libraries.
    bins = [find_binary(build, "lensletd"), find_binary(build, "lenslet")]
    for b in bins:
        copy_into(root, b, "/usr/sbin/" + os.path.basename(b))
    # Host tools to debug with in the guest, e.g. LENSLET_VM_TOOLS=strace.
    tools = [shutil.which(t) for t in os.environ.get("LENSLET_VM_TOOLS", "").split()]
    for t in tools:
        if t is None:
            raise Fail("LENSLET_VM_TOOLS names a tool not on PATH")
        copy_into(root, t, "/usr/bin/" + os.path.basename(t))
    for lib in ldd_closure(bins + tools):
        copy_into(root, lib)
    # The guest side of the harness.
    copy_into(root, os.path.join(HERE, "guest", "init"), "/init")
    os.chmod(os.path.join(root, "init"), 0o755)
    gdir = os.path.join(HERE, "guest")
    for f in os.listdir(os.path.join(gdir, "cases")):
        copy_into(root, os.path.join(gdir, "cases", f), "/cases/" + f)
        os.chmod(os.path.join(root, "cases", f), 0o755)
    for src, dest in extra:
        if os.path.isdir(src):
            shutil.copytree(src, os.path.join(root, dest.lstrip("/")), dirs_exist_ok=True)
        else:
            copy_into(root, src, dest)
    with open(os.path.join(root, "etc", "passwd"), "w") as f:
        f.write("root:x:0:0:root:/root:/bin/sh\n")
    with open(os.path.join(root, "etc", "group"), "w") as f:
        f.write("root:x:0:\nvideo:x:44:\n")
    # An ext4 image, which the guest reads on demand from a virtio disk: a
    # 250 MB initramfs cost some 15 s of every boot to load and unpack.
    image = os.path.join(cache, "busybox-root.ext4")
    if os.path.exists(image):
        os.unlink(image)
    size_mb = int(int(run(["du", "-sm", root]).stdout.split()[0]) * 1.3) + 64
    run(["mkfs.ext4", "-q", "-F", "-L", "lenslet-vm", "-d", root, image, "%dM" % size_mb])
    note("root image %s: %d MB" % (image, size_mb))
    return image


BINARIES = {"lensletd": "firmware/lensletd", "lenslet": "tools/lenslet/lenslet"}


def find_binary(build, name):
    known = os.path.join(build, BINARIES.get(name, name))
    if os.access(known, os.X_OK):
        return known
    for dirpath, dirs, files in os.walk(build):
        if "vm" in dirs:
            dirs.remove("vm")  # our own copies in the images
        if name in files and os.access(os.path.join(dirpath, name), os.X_OK):
            return os.path.join(dirpath, name)
    raise Skip("no %s in %s (build first: scripts/build.sh)" % (name, build))


# --- images -------------------------------------------------------------------


def read_ppm(path):
    with open(path, "rb") as f:
        data = f.read()
    fields = []
    pos = 0
    while len(fields) < 4:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos)
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    if fields[0] != b"P6" or fields[3] != b"255":
        raise Fail("%s: not an 8-bit P6 PPM" % path)
    return int(fields[1]), int(fields[2]), data[pos + 1:]


def read_png(path):
    """An 8-bit grey, RGB or RGBA PNG as (width, height, RGB bytes)."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise Fail("%s: not a PNG" % path)
    pos, idat, ihdr = 8, [], None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        pos += 12 + length
    width, height, depth, ctype, _, _, interlace = ihdr
    channels = {0: 1, 2: 3, 6: 4}.get(ctype)
    if depth != 8 or channels is None or interlace:
        raise Fail("%s: PNG kind (depth %d, type %d) not read here" % (path, depth, ctype))
    raw = zlib.decompress(b"".join(idat))
    stride = width * channels
    out = bytearray(height * stride)
    prev = bytearray(stride)
    pos = 0
    for y in range(height):
        ftype = raw[pos]
        row = bytearray(raw[pos + 1:pos + 1 + stride])
        pos += 1 + stride
        if ftype == 1:
            for i in range(channels, stride):
                row[i] = (row[i] + row[i - channels]) & 255
        elif ftype == 2:
            row = bytearray((a + b) & 255 for a, b in zip(row, prev))
        elif ftype == 3:
            for i in range(stride):
                left = row[i - channels] if i >= channels else 0
                row[i] = (row[i] + ((left + prev[i]) >> 1)) & 255
        elif ftype == 4:
            for i in range(stride):
                a = row[i - channels] if i >= channels else 0
                b = prev[i]
                c = prev[i - channels] if i >= channels else 0
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                row[i] = (row[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        out[y * stride:(y + 1) * stride] = row
        prev = row
    if channels == 3:
        return width, height, bytes(out)
    rgb = bytearray(width * height * 3)
    for i in range(width * height):
        if channels == 1:
            rgb[3 * i:3 * i + 3] = bytes([out[i]]) * 3
        else:
            rgb[3 * i:3 * i + 3] = out[4 * i:4 * i + 3]
    return width, height, bytes(rgb)


def compare_region(screen, x0, y0, ref, tolerance):
    """Pixels of `ref` (w, h, rgb) that differ by more than `tolerance` in any
    channel from the screen (w, h, rgb) region at (x0, y0): (count, max diff)."""
    sw, sh, sdata = screen
    rw, rh, rdata = ref
    if x0 < 0 or y0 < 0 or x0 + rw > sw or y0 + rh > sh:
        raise Fail("the %dx%d region at %d,%d is outside the %dx%d screen" % (rw, rh, x0, y0, sw, sh))
    bad, worst = 0, 0
    for y in range(rh):
        srow = sdata[((y0 + y) * sw + x0) * 3:((y0 + y) * sw + x0 + rw) * 3]
        rrow = rdata[y * rw * 3:(y + 1) * rw * 3]
        if srow == rrow:
            continue
        for i in range(rw):
            d = max(abs(srow[3 * i + c] - rrow[3 * i + c]) for c in range(3))
            if d > tolerance:
                bad += 1
            worst = max(worst, d)
    return bad, worst


def region_matches(screen, x0, y0, ref, tolerance):
    """compare_region() == 0, quickly when exact: rows compared as bytes,
    stopping at the first that differs (a screendump loop runs this often)."""
    sw, sh, sdata = screen
    rw, rh, rdata = ref
    if tolerance > 0 or x0 < 0 or y0 < 0 or x0 + rw > sw or y0 + rh > sh:
        return compare_region(screen, x0, y0, ref, tolerance)[0] == 0
    for y in range(rh):
        start = ((y0 + y) * sw + x0) * 3
        if sdata[start:start + rw * 3] != rdata[y * rw * 3:(y + 1) * rw * 3]:
            return False
    return True


def region_bytes(screen, x0, y0, w, h):
    sw, _, sdata = screen
    return b"".join(sdata[((y0 + y) * sw + x0) * 3:((y0 + y) * sw + x0 + w) * 3] for y in range(h))


# --- the machine ----------------------------------------------------------------


class Vm:
    """One qemu run: serial console on a pipe, QMP on a unix socket."""

    def __init__(self, out, kernel, initrd, append, devices, memory=1536):
        self.out = out
        self.qmp_path = "/tmp/lenslet-vm-%d.qmp" % os.getpid()  # short: a socket path is 107 bytes at most
        if os.path.exists(self.qmp_path):
            os.unlink(self.qmp_path)
        self.cmd = [
            "qemu-system-x86_64", "-M", "q35", "-accel", "tcg,thread=multi", "-cpu", "max",
            "-smp", "2", "-m", str(memory), "-kernel", kernel, "-initrd", initrd,
            "-append", "console=ttyS0 quiet loglevel=4 panic=-1 vt.global_cursor_default=0 " + append,
            "-display", "none", "-vga", "none", "-serial", "stdio", "-monitor", "none",
            "-qmp", "unix:%s,server=on,wait=off" % self.qmp_path, "-no-reboot",
        ] + devices
        self.serial = open(os.path.join(out, "serial.log"), "w")
        self.start = time.monotonic()
        self.proc = subprocess.Popen(self.cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT)
        self.buf = b""
        self.qmp = None
        self.qmp_file = None

    def use_dir(self, out):
        """Screendumps and the serial log go to `out` from now on."""
        if out != self.out:
            self.out = out
            self.serial.close()
            self.serial = open(os.path.join(out, "serial.log"), "w")

    def elapsed(self):
        return time.monotonic() - self.start

    def readline(self, deadline):
        """The next serial line, or None at the deadline or when qemu exits."""
        while b"\n" not in self.buf:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            r, _, _ = select.select([self.proc.stdout], [], [], left)
            if not r:
                return None
            chunk = os.read(self.proc.stdout.fileno(), 65536)
            if not chunk:
                if self.buf:
                    break
                return None
            self.buf += chunk
        line, _, self.buf = self.buf.partition(b"\n")
        text = line.decode("utf-8", "replace").rstrip("\r")
        self.serial.write("%7.2f %s\n" % (self.elapsed(), text))
        self.serial.flush()
        return text

    def answer(self, text):
        self.proc.stdin.write((text + "\n").encode())
        self.proc.stdin.flush()

    def qmp_cmd(self, execute, **arguments):
        if self.qmp is None:
            for _ in range(100):
                try:
                    self.qmp = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
                    self.qmp.connect(self.qmp_path)
                    break
                except OSError:
                    self.qmp = None
                    time.sleep(0.05)
            if self.qmp is None:
                raise Fail("cannot connect to QMP at " + self.qmp_path)
            self.qmp_file = self.qmp.makefile("rwb")
            json.loads(self.qmp_file.readline())  # the greeting
            self.qmp_cmd("qmp_capabilities")
        msg = {"execute": execute}
        if arguments:
            msg["arguments"] = arguments
        self.qmp_file.write(json.dumps(msg).encode() + b"\n")
        self.qmp_file.flush()
        while True:
            reply = json.loads(self.qmp_file.readline())
            if "return" in reply:
                return reply["return"]
            if "error" in reply:
                raise Fail("QMP %s: %s" % (execute, reply["error"].get("desc")))

    def screendump(self, name):
        ppm = os.path.join(self.out, name + ".ppm")
        self.qmp_cmd("screendump", filename=ppm, format="ppm")
        return ppm

    def stop(self):
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            try:
                self.qmp_cmd("quit")
            except (Fail, OSError, ValueError):
                pass
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.qmp is not None:
            self.qmp.close()
        self.serial.close()


class Session:
    """Runs one case's guest script, answering its requests."""

    def __init__(self, vm, handler=None):
        self.vm = vm
        self.handler = handler
        self.checks = []  # (ok, what)
        self.files = {}   # name -> text
        self.rc = None
        self.boot_s = None
        self.says = []

    def run(self, timeout):
        deadline = time.monotonic() + timeout
        capture = None
        while True:
            line = self.vm.readline(deadline)
            if line is None:
                raise Fail("the guest stopped answering after %.0f s (see serial.log)" % self.vm.elapsed())
            if capture is not None:
                if line == "VMTEST_LOG_END":
                    self.files[capture[0]] = "\n".join(capture[1]) + "\n"
                    capture = None
                else:
                    capture[1].append(line)
                continue
            if line.startswith("VMTEST_BOOTED"):
                self.boot_s = self.vm.elapsed()
                note("booted to /init in %.1f s (guest uptime %s s)" %
                     (self.boot_s, line.rsplit("uptime=", 1)[-1]))
            elif line.startswith("VMTEST_CASE "):
                note("guest: case %s begins at %.1f s" % (line.split()[1], self.vm.elapsed()))
            elif line.startswith("VMTEST_CHECK "):
                _, verdict, what = line.split(" ", 2)
                self.checks.append((verdict == "ok", "guest: " + what))
            elif line.startswith("VMTEST_SAY "):
                self.says.append(line[len("VMTEST_SAY "):])
                note("guest: " + line[len("VMTEST_SAY "):])
            elif line.startswith("VMTEST_LOG_BEGIN "):
                capture = (line.split(" ", 1)[1], [])
            elif line.startswith("VMTEST_DONE rc="):
                self.rc = int(line.split("=", 1)[1])
                return
            elif line.startswith("@@ "):
                words = line[3:].split()
                if words[0] == "screendump":
                    self.vm.screendump(words[1])
                    reply = "ok"
                elif self.handler is not None:
                    reply = self.handler(self, words)
                else:
                    reply = "unknown"
                self.vm.answer(reply)

    def check(self, ok, what):
        self.checks.append((bool(ok), what))


# --- cases ----------------------------------------------------------------------


def write(path, text):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(text)


def kept_png(vm_out, name):
    """The PPM screendump as a PNG beside it (for --keep)."""
    w, h, data = read_ppm(os.path.join(vm_out, name + ".ppm"))
    raw = b"".join(b"\x00" + data[y * w * 3:(y + 1) * w * 3] for y in range(h))

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    with open(os.path.join(vm_out, name + ".png"), "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) +
                chunk(b"IDAT", zlib.compress(raw, 1)) + chunk(b"IEND", b""))


class Context:
    def __init__(self, args):
        self.args = args
        self.build = os.path.abspath(args.build)
        self.cache = os.path.join(self.build, "vm")
        os.makedirs(self.cache, exist_ok=True)
        self.kdir = None
        self.version = None
        self.root_image = None
        self.boot_cpio = None
        self.lensletd = find_binary(self.build, "lensletd")
        self.lenslet = find_binary(self.build, "lenslet")
        self.data = os.path.join(self.cache, "data")

    def kernel(self):
        return os.path.join(self.kdir, "boot", "vmlinux-" + self.version)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--build", required=True)
    parser.add_argument("--keep")
    parser.add_argument("--tolerance", type=int, default=0,
                        help="largest per-channel difference allowed in a pixel comparison")
    parser.add_argument("cases", nargs="*")
    args = parser.parse_args()
    import vmcases  # noqa: E402 (the cases, beside this file)

    names = args.cases or CASES
    for n in names:
        if n not in CASES:
            parser.error("unknown case %s (cases: %s)" % (n, " ".join(CASES)))
    results = []
    ctx = None
    setup_error = None
    try:
        ensure_tools(["qemu-system-x86_64", "busybox", "cpio", "depmod", "iasl", "mkfs.ext4"])
        ctx = Context(args)
        t0 = time.monotonic()
        ctx.kdir, ctx.version = fetch_kernel(ctx.cache)
        extra = vmcases.prepare(ctx, names)
        ctx.root_image = build_root(ctx.cache, ctx.kdir, ctx.version, ctx.build, extra)
        note("set-up took %.1f s" % (time.monotonic() - t0))
    except Skip as e:
        setup_error = ("skip", str(e))
    except (Fail, subprocess.CalledProcessError, OSError) as e:
        detail = getattr(e, "output", None)
        setup_error = ("fail", str(e) + (": " + detail.strip()[-2000:] if detail else ""))
    # Cases in the order of CASES: the busybox ones share one boot.
    names = [n for n in CASES if n in names]
    runner = vmcases.Runner(ctx, names) if ctx else None
    for name in names:
        t0 = time.monotonic()
        out = os.path.join(args.keep or os.path.join(ctx.cache if ctx else "/tmp", "runs"), name)
        if setup_error:
            result, why = setup_error
            note("%s: %s" % (name, why))
        else:
            shutil.rmtree(out, ignore_errors=True)
            os.makedirs(out)
            try:
                runner.run(name, out)
                result = "pass"
            except Skip as e:
                result = "skip"
                note("%s skipped: %s" % (name, e))
            except Fail as e:
                result = "fail"
                note("%s FAILED: %s" % (name, e))
                note("the serial log: " + os.path.join(out, "serial.log"))
        seconds = time.monotonic() - t0
        print("case=%s result=%s seconds=%.0f" % (name, result, seconds), flush=True)
        results.append(result)
    if runner is not None:
        runner.close()
    if "fail" in results:
        return 1
    if "pass" not in results:
        return 77
    return 0


if __name__ == "__main__":
    sys.path.insert(0, HERE)
    import vmtest  # the module the cases import, so that they share Fail and Skip

    sys.exit(vmtest.main())
