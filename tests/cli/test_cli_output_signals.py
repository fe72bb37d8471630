"""SIGINT and SIGTERM (issue 19 item 4, issue 12 item 4): no temporary file
is left, no partial output appears, an existing output survives, and the
process dies of the signal (a shell reports 130 or 143).  Each test waits
for the moment it targets by watching the output folder, not the clock."""
import os
import signal
import subprocess
import time

import pytest

from conftest import BIN, files_in, read_png

SIGNALS = [signal.SIGINT, signal.SIGTERM]


def wait_for(proc, condition, what, limit=300.0):
    """Polls until condition() holds; fails if proc ends first."""
    end = time.monotonic() + limit
    while time.monotonic() < end:
        if condition():
            return
        if proc.poll() is not None:
            pytest.fail("segcast ended (%s) before %s: %s"
                        % (proc.returncode, what, proc.stderr.read().decode()))
        time.sleep(0.001)
    proc.kill()
    pytest.fail("never saw " + what)


def start(args):
    return subprocess.Popen([str(BIN), "render"] + [str(a) for a in args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


@pytest.mark.parametrize("sig", SIGNALS)
def test_signal_during_png_write(tmp_path, sig):
    """A 4096x4096 16-bit PNG of an almost empty view: a fast render and a
    write of seconds.  The signal comes once the temporary file exists."""
    out = tmp_path / "out.png"
    out.write_bytes(b"the previous image")
    p = start(["--phantom", "noise", "--phantom-size", "4", "--zoom", "0.01",
               "--size", "4096x4096", "--format", "png16", "-o", out])
    wait_for(p, lambda: len(files_in(tmp_path)) > 1, "a temporary file")
    p.send_signal(sig)
    assert p.wait(timeout=60) == -sig, p.stderr.read()
    assert files_in(tmp_path) == ["out.png"]
    assert out.read_bytes() == b"the previous image"


@pytest.mark.parametrize("sig", SIGNALS)
def test_signal_during_turntable(tmp_path, sig):
    """Frames already published stay (complete); the frame being written
    leaves no temporary file; frames not reached keep their old files."""
    last = tmp_path / "t-039.png"
    last.write_bytes(b"an old frame")
    p = start(["--phantom", "shepp-logan", "--phantom-size", "64", "--size",
               "256x256", "--turntable", "40", "-o", tmp_path / "t.png"])
    wait_for(p, lambda: len([f for f in files_in(tmp_path)
                             if f.startswith("t-0")]) >= 3, "two new frames")
    p.send_signal(sig)
    assert p.wait(timeout=60) == -sig, p.stderr.read()
    names = files_in(tmp_path)
    assert all(n.startswith("t-0") and n.endswith(".png") for n in names), names
    assert last.read_bytes() == b"an old frame"
    frames = [n for n in names if n != "t-039.png"]
    assert 2 <= len(frames) < 39
    assert frames == ["t-%03d.png" % i for i in range(len(frames))]
    for n in frames:
        assert read_png((tmp_path / n).read_bytes())[:2] == (256, 256)


@pytest.mark.parametrize("sig", SIGNALS)
def test_signal_during_phantom_write(tmp_path, sig):
    out = tmp_path / "v.nrrd"
    out.write_bytes(b"the previous volume")
    p = subprocess.Popen([str(BIN), "phantom", "noise", "512", "--gzip", "-o",
                          str(out)], stderr=subprocess.PIPE)
    wait_for(p, lambda: len(files_in(tmp_path)) > 1, "a temporary file")
    p.send_signal(sig)
    assert p.wait(timeout=60) == -sig
    assert files_in(tmp_path) == ["v.nrrd"]
    assert out.read_bytes() == b"the previous volume"


@pytest.mark.parametrize("sig", SIGNALS)
def test_signal_during_a_long_render(tmp_path, sig):
    """The signal comes while the render runs (the bar, forced, says it
    has started): the process ends, by the signal, long before the render
    could have finished (the bar never reached 100%), with no output."""
    out = tmp_path / "out.png"
    out.write_bytes(b"the previous image")
    p = start(["--phantom", "shepp-logan", "--phantom-size", "128", "--size",
               "1024x1024", "--step", "0.01", "--isa", "scalar", "--threads", "1",
               "--progress", "-o", out])
    first = p.stderr.read(1)  # the first byte of the bar: rendering has begun
    assert first == b"\r", first
    p.send_signal(sig)
    assert p.wait(timeout=60) == -sig
    rest = p.stderr.read().decode()
    assert "100%" not in rest
    assert files_in(tmp_path) == ["out.png"]
    assert out.read_bytes() == b"the previous image"


def test_ignored_signal_stays_ignored(tmp_path):
    """Started with SIGINT ignored (nohup, `cmd &` in a script), segcast
    does not take it back: the render completes."""
    out = tmp_path / "out.png"
    p = subprocess.Popen([str(BIN), "render", "--phantom", "shepp-logan",
                          "--phantom-size", "32", "--size", "64x64", "--turntable", "3",
                          "-o", str(out)], stderr=subprocess.PIPE,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    p.send_signal(signal.SIGINT)
    assert p.wait(timeout=120) == 0, p.stderr.read()
    assert files_in(tmp_path) == ["out-000.png", "out-001.png", "out-002.png"]
