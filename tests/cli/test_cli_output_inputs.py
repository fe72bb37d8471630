"""Inputs that change or never end (issue 19, items 3, 6 and 7's memory):
a file truncated while it is read, devices and pipes read only as far as
their header declares, and a 1 GiB volume rendered without a second copy."""
import os
import resource
import subprocess
import time

import pytest

from conftest import BIN, one_error_line
from volgen import nifti_bytes, nrrd_bytes

MIB = 1 << 20


def run_measured(args, stdin=None, timeout=120):
    """(status, stderr, peak resident bytes) of segcast ARGS, from wait4's
    rusage (the figure /usr/bin/time -v prints)."""
    p = subprocess.Popen([str(BIN)] + [str(a) for a in args], stdin=stdin,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    end = time.monotonic() + timeout
    while True:
        pid, status, usage = os.wait4(p.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() > end:
            p.kill()
            os.wait4(p.pid, 0)
            pytest.fail("segcast %s did not end in %d s" % (args, timeout))
        time.sleep(0.01)
    p.returncode = os.waitstatus_to_exitcode(status)
    err = p.stderr.read()
    p.stdout.close()
    p.stderr.close()
    return p.returncode, err, usage.ru_maxrss * 1024


def sanitized():
    """An ASan build (make check-sanitize): its shadow memory and quarantine
    make resident sizes say nothing about ours."""
    with open(str(BIN), "rb") as f:
        return b"__asan_init" in f.read()


_baseline = []


def baseline_peak():
    """The peak resident size of a run that reads 8 bytes: what the
    process costs before any input."""
    if not _baseline:
        _baseline.append(run_measured(["info", "/dev/zero", "--dims", "2,2,2"])[2])
    return _baseline[0]


# --- item 3: a file that shrinks while it is read ---------------------------------

def reading_started(pid, path):
    """segcast has `path` open and has read part of it (its file position
    is past the first chunk), or has it mapped (the old code)."""
    try:
        with open("/proc/%d/maps" % pid) as f:
            if str(path) in f.read():
                return True
        for fd in os.listdir("/proc/%d/fd" % pid):
            if os.readlink("/proc/%d/fd/%s" % (pid, fd)) == str(path):
                with open("/proc/%d/fdinfo/%s" % (pid, fd)) as f:
                    pos = int(f.readline().split()[1])
                if pos >= 4 * MIB:
                    return True
    except (FileNotFoundError, ProcessLookupError, ValueError, IndexError):
        pass
    return False


@pytest.mark.parametrize("command", ["info", "render"])
def test_file_truncated_while_read(tmp_path, command):
    """A second process (this one) truncates the file as soon as segcast has
    read (or mapped) its first chunk; 256 MiB of a sparse file takes tens of
    read calls after that.  One error line and status 1, never SIGBUS."""
    path = tmp_path / "v.raw"
    with open(path, "wb") as f:
        f.truncate(256 * MIB)
    args = [command, path, "--dims", "1024,1024,256"]
    if command == "render":
        args += ["--size", "8x8", "-o", tmp_path / "out.png"]
    p = subprocess.Popen([str(BIN)] + [str(a) for a in args],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    end = time.monotonic() + 60
    while not reading_started(p.pid, path):
        if p.poll() is not None or time.monotonic() > end:
            p.kill()
            pytest.fail("segcast read the whole file before the truncation")
    os.truncate(path, 1000)
    out, err = p.communicate(timeout=120)
    p.stdout, p.stderr = out, err
    line = one_error_line(p, 1)
    assert "changed while being read" in line, line
    assert sorted(os.listdir(tmp_path)) == ["v.raw"]


def test_short_regular_file_says_truncated(tmp_path):
    """Short from the start (not shrinking): the reader's own message."""
    path = tmp_path / "v.raw"
    path.write_bytes(b"\0" * 100)
    line = one_error_line(subprocess.run([str(BIN), "info", str(path), "--dims", "8,8,8"],
                                         capture_output=True), 1)
    assert "truncated" in line


# --- item 6: devices and pipes ---------------------------------------------------

def test_info_dev_zero_fails_fast_with_little_memory():
    rc, err, peak = run_measured(["info", "/dev/zero", "--max-bytes", "100000000"])
    assert rc == 1
    assert b"unknown format" in err, err
    assert peak < baseline_peak() + 16 * MIB, (peak, baseline_peak())


def test_info_dev_zero_default_limit():
    """Without --max-bytes (8 GiB) too: the format is known from 4 bytes."""
    rc, err, peak = run_measured(["info", "/dev/zero"], timeout=60)
    assert rc == 1 and b"unknown format" in err, err
    assert peak < baseline_peak() + 16 * MIB, (peak, baseline_peak())


def test_raw_from_dev_zero_reads_only_the_declared_voxels():
    rc, err, peak = run_measured(["info", "/dev/zero", "--dims", "64,64,64", "--type",
                                  "uint16", "--offset", "100"])
    assert rc == 0, err
    assert peak < baseline_peak() + 16 * MIB, (peak, baseline_peak())


def test_render_raw_from_dev_zero(tmp_path):
    rc, err, _ = run_measured(["render", "/dev/zero", "--dims", "16,16,16", "--size",
                               "8x8", "-o", tmp_path / "z.png"])
    assert rc == 0, err
    assert (tmp_path / "z.png").read_bytes()[:4] == b"\x89PNG"


VOLUMES = {
    "nrrd-raw": lambda: nrrd_bytes((5, 4, 3), "uint16")[0],
    "nrrd-gzip": lambda: nrrd_bytes((5, 4, 3), "int16", encoding="gzip")[0],
    "nrrd-byte-skip": lambda: nrrd_bytes((5, 4, 3), "uint8", extra=("byte skip: 7",))[0]
                              .replace(b"\n\n", b"\n\n" + b"s" * 7, 1),
    "nrrd-unsigned-short-int": lambda: nrrd_bytes((5, 4, 3), "uint16",
                                                  type_name="unsigned short int")[0],
    "nifti": lambda: nifti_bytes((5, 4, 3), "float32"),
    "nifti-big-endian": lambda: nifti_bytes((5, 4, 3), "int16", big=True),
    "nifti-gz": lambda: nifti_bytes((6, 5, 4), "uint8", gz=True),
    "nifti-offset": lambda: nifti_bytes((5, 4, 3), "uint8", vox_offset=1000.0),
}


def info_from_open_pipe(args, data, piece=None):
    """segcast info ARGS - reading `data` from a pipe this process keeps open
    (written in pieces of `piece` bytes); its stdout once it has ended."""
    r, w = os.pipe()
    p = subprocess.Popen([str(BIN), "info", "-"] + args, stdin=r,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    os.close(r)
    try:
        step = piece or len(data)
        for i in range(0, len(data), step):
            os.write(w, data[i:i + step])
        out, err = p.communicate(timeout=30)
    finally:
        os.close(w)
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 0, err
    return out


@pytest.mark.parametrize("kind", sorted(VOLUMES))
def test_pipe_left_open_after_the_volume(kind):
    """The writer keeps the pipe open after the volume (a producer that
    goes on, a FIFO held by a shell): reading stops at the declared end,
    it does not wait for the end of the stream."""
    assert b"dims: " in info_from_open_pipe([], VOLUMES[kind]())


def test_raw_pipe_left_open():
    out = info_from_open_pipe(["--dims", "4,4,4", "--type", "float32"], b"\0" * 256)
    assert b"dims: 4 4 4" in out


def test_volume_of_a_pipe_in_pieces():
    """Header and voxels arriving in many separate writes."""
    data = nrrd_bytes((40, 30, 20), "uint16")[0]
    assert b"dims: 40 30 20" in info_from_open_pipe([], data, piece=997)


# --- item 7: no second copy of the volume ------------------------------------------

def mem_available():
    with open("/proc/meminfo") as f:
        for line in f:
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    return 0


def test_one_gib_volume_renders_in_one_gib(tmp_path):
    """A 1 GiB raw volume (1024^3 uint8, a sparse file with a few solid
    slabs) rendered at 16x16: the peak resident size stays under 1.2 GiB,
    so the voxels exist once (the old code copied them: 2 GiB and more)."""
    if sanitized():
        pytest.skip("an ASan build: resident sizes are the sanitizer's")
    need = 3 << 30  # the volume, and room for the others on this machine
    if mem_available() < need:
        pytest.skip("needs %d MiB of available memory, %d MiB free"
                    % (need >> 20, mem_available() >> 20))
    st = os.statvfs(str(tmp_path))
    if st.f_bavail * st.f_frsize < 64 * MIB:
        pytest.skip("needs 64 MiB of disk in %s" % tmp_path)
    path = tmp_path / "big.raw"
    with open(path, "wb") as f:
        f.truncate(1 << 30)
        for z in (100, 500, 900):  # something to see: three slabs of 200
            f.seek(z << 20)
            f.write(b"\xc8" * (4 << 20))
    # --no-skip: the empty-space grid of 2^30 voxels costs time, not memory.
    rc, err, peak = run_measured(["render", path, "--dims", "1024,1024,1024", "--tf",
                                  "mri-soft", "--tf-domain", "0,255", "--size", "16x16",
                                  "--no-skip", "-o", tmp_path / "big.png"], timeout=300)
    assert rc == 0, err
    assert peak <= 1.2 * (1 << 30), "peak resident %.0f MiB" % (peak / MIB)
    # info reads it the same way.
    rc, err, peak = run_measured(["info", path, "--dims", "1024,1024,1024"], timeout=300)
    assert rc == 0, err
    assert peak <= 1.2 * (1 << 30), "info: peak resident %.0f MiB" % (peak / MIB)
