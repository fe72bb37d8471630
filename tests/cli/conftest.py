"""Shared helpers of the CLI tests: the binary, running it, and minimal
readers for the PNG and NRRD images it writes (zlib only, no Pillow)."""
import os
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
# $SEGCAST_BIN overrides, e.g. for a sanitizer build.
BIN = Path(os.environ.get("SEGCAST_BIN", str(ROOT / "build" / "segcast")))
sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def segcast():
    if not BIN.exists():
        pytest.fail("%s is missing: run make cli first" % BIN)
    return str(BIN)


def run(args, input=None, cwd=None, check=None):
    """Runs build/segcast ARGS; returns CompletedProcess (bytes)."""
    p = subprocess.run([str(BIN)] + [str(a) for a in args], input=input,
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       cwd=cwd, timeout=120)
    if check is not None:
        assert p.returncode == check, (p.returncode, p.stderr.decode(errors="replace"))
    return p


def one_error_line(p, code):
    """The run failed with exit `code` and exactly one 'segcast: ' line."""
    err = p.stderr.decode(errors="replace")
    lines = err.splitlines()
    assert p.returncode == code, (p.returncode, err)
    assert len(lines) == 1, err
    assert lines[0].startswith("segcast: "), err
    return lines[0]


def _paeth(a, b, c):
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    if pa <= pb and pa <= pc:
        return a
    return b if pb <= pc else c


def read_png(data):
    """(width, height, bit depth, channels, rows: list of lists of ints)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, ihdr, ended = 8, b"", None, False
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        chunk = data[pos + 8:pos + 8 + n]
        crc, = struct.unpack(">I", data[pos + 8 + n:pos + 12 + n])
        assert zlib.crc32(kind + chunk) & 0xffffffff == crc, "bad CRC"
        pos += 12 + n
        if kind == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", chunk)
        elif kind == b"IDAT":
            idat += chunk
        elif kind == b"IEND":
            ended = True
            break
    assert ihdr and ended, "PNG without IHDR or IEND"
    w, h, depth, ctype, _, _, interlace = ihdr
    assert interlace == 0
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[ctype]
    bpp = channels * depth // 8
    raw = zlib.decompress(idat)
    stride = w * bpp
    assert len(raw) == h * (stride + 1)
    rows, prev = [], bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            line[i] = (line[i] + (0, a, b, (a + b) // 2, _paeth(a, b, c))[f]) & 0xff
        prev = line
        if depth == 16:
            rows.append([line[i] << 8 | line[i + 1] for i in range(0, stride, 2)])
        else:
            rows.append(list(line))
    return w, h, depth, channels, rows


def read_nrrd_image(data):
    """(header dict, list of floats) of the float32 NRRD image."""
    head, _, body = data.partition(b"\n\n")
    fields = {}
    for line in head.decode().splitlines()[1:]:
        if line.startswith("#"):
            continue
        k, _, v = line.partition(": ")
        fields[k] = v
    assert fields["type"] == "float" and fields["encoding"] == "raw"
    e = "<" if fields["endian"] == "little" else ">"
    n = len(body) // 4
    return fields, list(struct.unpack(e + "%df" % n, body))


def files_in(path):
    return sorted(os.listdir(path))
