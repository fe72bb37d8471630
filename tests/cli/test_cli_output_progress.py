"""The progress bar of `segcast render` (issue 12 item 4): on a terminal for a
render that takes over a second, never in a pipe unless --progress, never
with --no-progress."""
import os
import pty
import select
import signal
import subprocess
import time

from conftest import BIN, files_in, read_png

# Tens of seconds on any machine; each test stops it once it has seen
# enough (the bar shows within a second of the start when it shows at all).
LONG = ["--phantom", "shepp-logan", "--phantom-size", "128", "--size", "1024x1024",
        "--step", "0.01", "--isa", "scalar", "--threads", "1"]
SHORT = ["--phantom", "shepp-logan", "--phantom-size", "32", "--size", "32x32"]


def fractions(out):
    """The percentages the bar showed."""
    return {chunk.split(b"]")[1].split(b"%")[0].strip()
            for chunk in out.split(b"\r[")[1:] if b"]" in chunk and b"%" in chunk}


def watch(args, terminal, until, seconds):
    """Runs render with stderr on a pty (or a pipe) until until(output)
    holds or `seconds` pass, then SIGINT; (status, stderr bytes)."""
    if terminal:
        master, slave = pty.openpty()
    else:
        master, slave = os.pipe()
    p = subprocess.Popen([str(BIN), "render"] + [str(a) for a in args],
                         stderr=slave, stdout=subprocess.PIPE)
    os.close(slave)
    out, end, sent = b"", time.monotonic() + seconds, False
    while True:
        if not sent and (until(out) or time.monotonic() > end):
            p.send_signal(signal.SIGINT)
            sent = True
        ready, _, _ = select.select([master], [], [], 0.05)
        if not ready:
            continue
        try:
            chunk = os.read(master, 4096)
        except OSError:  # EIO: the pty's other side closed
            chunk = b""
        if not chunk:
            break
        out += chunk
    os.close(master)
    return p.wait(timeout=60), out


def test_bar_on_a_terminal_for_a_long_render(tmp_path):
    rc, out = watch(LONG + ["-o", tmp_path / "a.png"], True,
                    lambda out: len(fractions(out)) >= 3, 120)
    assert rc == -signal.SIGINT
    # Tile by tile: several distinct fractions before the end.
    assert len(fractions(out)) >= 3, out
    # Erased on the way out, so the prompt comes back on a clean line.
    assert out.endswith(b"\r\x1b[K"), out[-40:]
    assert files_in(tmp_path) == []


def test_no_bar_in_a_pipe(tmp_path):
    rc, err = watch(LONG + ["-o", tmp_path / "a.png"], False, lambda out: out, 3)
    assert rc == -signal.SIGINT and err == b"", err


def test_no_progress_on_a_terminal(tmp_path):
    rc, out = watch(LONG + ["--no-progress", "-o", tmp_path / "a.png"], True,
                    lambda out: out, 3)
    assert rc == -signal.SIGINT and out == b"", out


def test_a_short_render_completes_with_the_bar_erased(tmp_path):
    """--progress on a terminal: drawn from 0%, erased at the end."""
    rc, out = watch(SHORT + ["--progress", "-o", tmp_path / "a.png"], True,
                    lambda out: False, 120)
    assert rc == 0
    assert b"  0%" in out and b"100%" in out and out.endswith(b"\r\x1b[K"), out
    assert read_png((tmp_path / "a.png").read_bytes())[:2] == (32, 32)


def in_pipe(args):
    p = subprocess.run([str(BIN), "render"] + [str(a) for a in args],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=300)
    return p.returncode, p.stderr


def test_progress_forced_in_a_pipe(tmp_path):
    rc, err = in_pipe(SHORT + ["--progress", "-o", tmp_path / "a.png"])
    assert rc == 0
    assert b"\r[" in err and b"100%" in err and err.endswith(b"\n"), err
    assert b"\x1b" not in err  # no terminal codes into a log file


def test_progress_with_stats_keeps_json_lines_whole(tmp_path):
    rc, err = in_pipe(SHORT + ["--progress", "--stats", "--turntable", "2", "-o",
                               tmp_path / "t.png"])
    assert rc == 0
    lines = [l for l in err.decode().split("\n") if l.startswith("{")]
    assert len(lines) == 2 and all(l.endswith("}") for l in lines), err
    assert files_in(tmp_path) == ["t-000.png", "t-001.png"]


def test_progress_options_conflict_last_wins(tmp_path):
    rc, err = in_pipe(SHORT + ["--progress", "--no-progress", "-o", tmp_path / "a.png"])
    assert rc == 0 and err == b""
