"""Output publishing (issue 19, items 1, 2, 5, 7): what -o does to the files
and devices it names.  Device nodes are private `mknod` copies in a
temporary folder (root only), never the system's own."""
import os
import socket
import stat
import subprocess

import pytest

from conftest import BIN, files_in, one_error_line, read_nrrd_image, read_png, run

PH = ["--phantom", "shepp-logan", "--phantom-size", "32", "--size", "32x32"]
ROOT = os.geteuid() == 0


def render(out, *args, env=None):
    cmd = [str(BIN), "render"] + PH + list(args) + ["-o", str(out)]
    return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          timeout=120, env=env)


def node(tmp_path, name, kind, major, minor):
    """A private device node (root only)."""
    if not ROOT:
        pytest.skip("mknod needs root")
    path = tmp_path / name
    os.mknod(str(path), kind | 0o666, os.makedev(major, minor))
    return path


# --- item 1: a failed turntable keeps what was there -------------------------

def test_turntable_failure_keeps_existing_files(tmp_path):
    """The issue's case: spin-000.png exists, spin-001.png is a directory.
    The names are all checked first, so nothing is rendered or touched
    (the old code published frame 0 over spin-000.png, then unlinked it)."""
    (tmp_path / "spin-000.png").write_bytes(b"the user's file")
    (tmp_path / "spin-001.png").mkdir()
    p = render(tmp_path / "spin.png", "--turntable", "3")
    line = one_error_line(p, 1)
    assert "spin-001.png" in line and "directory" in line
    assert (tmp_path / "spin-000.png").read_bytes() == b"the user's file"
    assert files_in(tmp_path) == ["spin-000.png", "spin-001.png"]


def test_turntable_write_protected_frame_fails_before_rendering(tmp_path):
    (tmp_path / "t-000.png").write_bytes(b"old 0")
    (tmp_path / "t-002.png").write_bytes(b"old 2")
    os.chmod(str(tmp_path / "t-002.png"), 0o444)
    p = render(tmp_path / "t.png", "--turntable", "3")
    assert "write-protected" in one_error_line(p, 1)
    assert files_in(tmp_path) == ["t-000.png", "t-002.png"]
    assert (tmp_path / "t-000.png").read_bytes() == b"old 0"
    p = render(tmp_path / "t.png", "--turntable", "3", "--force")
    assert p.returncode == 0, p.stderr
    assert files_in(tmp_path) == ["t-000.png", "t-001.png", "t-002.png"]
    for f in files_in(tmp_path):
        assert read_png((tmp_path / f).read_bytes())[:2] == (32, 32)
    assert stat.S_IMODE(os.stat(str(tmp_path / "t-002.png")).st_mode) == 0o444


# --- item 2: devices, FIFOs and other special files --------------------------

def test_character_device_is_written_not_replaced(tmp_path):
    null = node(tmp_path, "null", stat.S_IFCHR, 1, 3)
    before = os.stat(str(null))
    p = render(null)
    assert p.returncode == 0, p.stderr
    after = os.stat(str(null))
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev
    assert after.st_ino == before.st_ino
    assert files_in(tmp_path) == ["null"]


def test_dev_null_as_any_user():
    """-o /dev/null for a timing run (only where it cannot replace the
    real node: not as root, where the node test above covers it)."""
    if ROOT:
        pytest.skip("as root the private node test covers /dev/null")
    p = render("/dev/null")
    assert p.returncode == 0, p.stderr
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def render_into_fifo(tmp_path, name):
    """Renders into a FIFO that `cat` reads; (status, what cat got)."""
    fifo = tmp_path / name
    os.mkfifo(str(fifo))
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE)
    try:
        p = render(fifo)
        out, _ = reader.communicate(timeout=30)
    finally:
        if reader.poll() is None:
            reader.kill()
            reader.wait()
    assert p.returncode == 0, p.stderr
    assert stat.S_ISFIFO(os.stat(str(fifo)).st_mode)
    assert files_in(tmp_path) == [name]
    return out


def test_fifo_is_written_directly(tmp_path):
    assert read_png(render_into_fifo(tmp_path, "pipe.png"))[:2] == (32, 32)


def test_fifo_gets_nrrd_too(tmp_path):
    fields, values = read_nrrd_image(render_into_fifo(tmp_path, "img.nrrd"))
    assert fields["sizes"] == "4 32 32" and len(values) == 4 * 32 * 32


def test_turntable_into_a_fifo_streams_every_frame(tmp_path):
    """A turntable into a FIFO (a video encoder's input) or a device writes
    the frames there one after the other, never OUT-000.png files beside."""
    fifo = tmp_path / "frames"
    os.mkfifo(str(fifo))
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE)
    try:
        p = render(fifo, "--turntable", "3")
        out, _ = reader.communicate(timeout=30)
    finally:
        if reader.poll() is None:
            reader.kill()
            reader.wait()
    assert p.returncode == 0, p.stderr
    pngs = out.split(b"\x89PNG\r\n\x1a\n")[1:]
    assert len(pngs) == 3
    for png in pngs:
        assert read_png(b"\x89PNG\r\n\x1a\n" + png)[:2] == (32, 32)
    assert files_in(tmp_path) == ["frames"]


def test_turntable_into_a_device(tmp_path):
    null = node(tmp_path, "null", stat.S_IFCHR, 1, 3)
    p = render(null, "--turntable", "4")
    assert p.returncode == 0, p.stderr
    assert files_in(tmp_path) == ["null"] and stat.S_ISCHR(os.stat(str(null)).st_mode)


def test_symbolic_link_is_followed(tmp_path):
    """As cp(1): the file the link names is replaced, the link stays."""
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "r.png"
    target.write_bytes(b"old")
    os.chmod(str(target), 0o600)
    os.symlink("real/r.png", str(tmp_path / "link.png"))
    p = render(tmp_path / "link.png")
    assert p.returncode == 0, p.stderr
    assert os.path.islink(str(tmp_path / "link.png"))
    assert read_png(target.read_bytes())[:2] == (32, 32)
    assert stat.S_IMODE(os.stat(str(target)).st_mode) == 0o600
    assert files_in(tmp_path / "real") == ["r.png"]


def test_socket_is_refused(tmp_path):
    path = tmp_path / "sock.png"
    s = socket.socket(socket.AF_UNIX)
    try:
        s.bind(str(path))
        p = render(path)
        line = one_error_line(p, 1)
        assert "socket" in line and "sock.png" in line
        assert stat.S_ISSOCK(os.stat(str(path)).st_mode)
        assert files_in(tmp_path) == ["sock.png"]
    finally:
        s.close()


def test_block_device_is_refused(tmp_path):
    blk = node(tmp_path, "disk.png", stat.S_IFBLK, 7, 0)
    p = render(blk)
    assert "block device" in one_error_line(p, 1)
    assert stat.S_ISBLK(os.stat(str(blk)).st_mode)
    assert files_in(tmp_path) == ["disk.png"]


def test_directory_is_refused(tmp_path):
    (tmp_path / "d.png").mkdir()
    assert "directory" in one_error_line(render(tmp_path / "d.png"), 1)
    assert files_in(tmp_path) == ["d.png"]


# --- item 7: a full disk says so ------------------------------------------------

def full_device(tmp_path):
    return node(tmp_path, "full", stat.S_IFCHR, 1, 7) if ROOT else "/dev/full"


@pytest.mark.parametrize("fmt", ["png", "nrrd", "png16"])
def test_disk_full_error_names_errno(tmp_path, fmt):
    full = full_device(tmp_path)
    p = render(full, "--format", fmt)
    line = one_error_line(p, 1)
    assert "No space left on device" in line, line
    if ROOT:
        assert stat.S_ISCHR(os.stat(str(full)).st_mode)
        assert files_in(tmp_path) == ["full"]


def test_phantom_to_full_disk_names_errno(tmp_path):
    full = full_device(tmp_path)
    for extra in ([], ["--gzip"]):
        p = run(["phantom", "noise", "64", "-o", full] + extra)
        assert "No space left on device" in one_error_line(p, 1)


# --- item 7: long names, write-protected files, modes ---------------------------

@pytest.mark.parametrize("length", [246, 250, 255])
def test_output_names_up_to_name_max(tmp_path, length):
    name = "n" * (length - 4) + ".png"
    p = render(tmp_path / name)
    assert p.returncode == 0, p.stderr
    assert files_in(tmp_path) == [name]
    assert read_png((tmp_path / name).read_bytes())[:2] == (32, 32)


def test_write_protected_output_needs_force(tmp_path):
    out = tmp_path / "a.png"
    out.write_bytes(b"protected")
    os.chmod(str(out), 0o444)
    line = one_error_line(render(out), 1)
    assert "write-protected" in line and "--force" in line
    assert out.read_bytes() == b"protected"
    assert files_in(tmp_path) == ["a.png"]
    p = render(out, "--force")
    assert p.returncode == 0, p.stderr
    assert read_png(out.read_bytes())[:2] == (32, 32)
    assert stat.S_IMODE(os.stat(str(out)).st_mode) == 0o444
    assert files_in(tmp_path) == ["a.png"]


def test_phantom_write_protected_needs_force(tmp_path):
    out = tmp_path / "v.nrrd"
    out.write_bytes(b"protected")
    os.chmod(str(out), 0o400)
    assert "write-protected" in one_error_line(run(["phantom", "noise", "8", "-o", out]), 1)
    assert out.read_bytes() == b"protected"
    run(["phantom", "noise", "8", "-o", out, "--force"], check=0)
    assert out.read_bytes().startswith(b"NRRD0004")
    assert stat.S_IMODE(os.stat(str(out)).st_mode) == 0o400


def test_replaced_file_keeps_its_mode(tmp_path):
    out = tmp_path / "a.png"
    out.write_bytes(b"old")
    os.chmod(str(out), 0o640)
    assert render(out).returncode == 0
    assert stat.S_IMODE(os.stat(str(out)).st_mode) == 0o640
    assert read_png(out.read_bytes())[:2] == (32, 32)


def test_new_file_mode_follows_umask(tmp_path):
    old = os.umask(0o027)
    try:
        assert render(tmp_path / "a.png").returncode == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(str(tmp_path / "a.png")).st_mode) == 0o640


# --- item 5: temporary names that cannot collide -----------------------------

def candidate_names(seed, count):
    """The temporary names a run tries with SEGCAST_TEST_TEMP_SEED=seed
    (splitmix64, as tools/segcast/util.c)."""
    letters = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"
    mask, state, names = (1 << 64) - 1, seed, []
    for _ in range(count):
        state = (state + 0x9e3779b97f4a7c15) & mask
        z = state
        z = ((z ^ (z >> 30)) * 0xbf58476d1ce4e5b9) & mask
        z = ((z ^ (z >> 27)) * 0x94d049bb133111eb) & mask
        z ^= z >> 31
        chars = []
        for _ in range(10):
            chars.append(letters[z % 62])
            z //= 62
        names.append(".segcast-" + "".join(chars) + ".tmp")
    return names


def test_temporary_name_collision(tmp_path):
    """Another run (another PID namespace) holds the temporary names this
    run will try first: the first by the seed seam, the PID-based one by
    our own PID (forked, so it is known before the exec).  Neither may be
    removed or published; the run's own image must be."""
    out = tmp_path / "img.png"
    seed = 12345
    first, second = candidate_names(seed, 2)
    (tmp_path / first).write_bytes(b"the other run's half-written image")
    env = dict(os.environ, SEGCAST_TEST_TEMP_SEED=str(seed))
    cmd = [str(BIN), "render"] + PH + ["-o", str(out)]
    pid = os.fork()
    if pid == 0:  # the child: plant OUT.tmp.PID, then become segcast
        try:
            with open("%s.tmp.%d" % (out, os.getpid()), "wb") as f:
                f.write(b"the other run's pid-named file")
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 2)
            os.execve(cmd[0], cmd, env)
        finally:
            os._exit(127)
    _, status = os.waitpid(pid, 0)
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0, status
    assert read_png(out.read_bytes())[:2] == (32, 32)
    assert (tmp_path / first).read_bytes() == b"the other run's half-written image"
    pid_named = "img.png.tmp.%d" % pid
    assert (tmp_path / pid_named).read_bytes() == b"the other run's pid-named file"
    assert files_in(tmp_path) == sorted([first, "img.png", pid_named])
    assert second not in files_in(tmp_path)


def test_two_runs_with_the_same_names_both_publish(tmp_path):
    """Two runs that try the same temporary names at once: each publishes
    its own image and nothing is left behind."""
    env = dict(os.environ, SEGCAST_TEST_TEMP_SEED="777")
    runs = [subprocess.Popen([str(BIN), "render"] + PH + ["--look", look, "-o",
                              str(tmp_path / (name + ".png"))],
                             stderr=subprocess.PIPE, env=env)
            for name, look in (("a", "-y"), ("b", "+x"))]
    for r in runs:
        assert r.wait(timeout=120) == 0, r.stderr.read()
    assert files_in(tmp_path) == ["a.png", "b.png"]
    expected = {name: run(["render"] + PH + ["--look", look, "-o", "-"], check=0).stdout
                for name, look in (("a", "-y"), ("b", "+x"))}
    for name, data in expected.items():
        assert (tmp_path / (name + ".png")).read_bytes() == data


# --- item 7: a spacing too large to frame ----------------------------------------

@pytest.mark.parametrize("spacing", ["1e200,1,1", "1e-200,1e-200,1e-200"])
def test_unframeable_spacing_is_named(tmp_path, spacing):
    raw = tmp_path / "v.raw"
    raw.write_bytes(bytes(range(27)))
    p = run(["render", raw, "--dims", "3,3,3", "--spacing", spacing, "-o",
             tmp_path / "x.png"])
    line = one_error_line(p, 1)
    assert "spacing" in line and "out of range" in line, line
    assert "eye" not in line
    assert files_in(tmp_path) == ["v.raw"]
