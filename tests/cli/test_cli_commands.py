"""Every subcommand: --help, --version, info (with and without a file),
tf, phantom (raw and gzip, stdout and file)."""
import gzip

import pytest

from conftest import files_in, one_error_line, run

COMMANDS = ["render", "info", "phantom", "tf", "demo"]


def test_version(segcast):
    p = run(["--version"], check=0)
    assert p.stdout.decode().startswith("segcast 0.4.0")


def test_usage(segcast):
    p = run([], check=2)
    assert b"usage: segcast" in p.stderr
    p = run(["--help"], check=0)
    for c in COMMANDS:
        assert c.encode() in p.stdout


@pytest.mark.parametrize("cmd", COMMANDS)
def test_help(segcast, cmd):
    p = run([cmd, "--help"], check=0)
    assert b"usage" in p.stdout.lower() and p.stderr == b""
    assert run(["help", cmd], check=0).stdout == p.stdout


def test_info_library(segcast):
    out = run(["info"], check=0).stdout.decode()
    keys = dict(l.split(": ", 1) for l in out.splitlines())
    assert keys["library"] == "0.4.0"
    assert "scalar" in keys["isa supported"].split()
    assert keys["isa best"] in ("scalar", "sse2", "avx2", "avx512")
    assert keys["backends"].split()[0] == "cpu"
    assert "opencl devices" in keys
    if keys["opencl devices"].startswith("0"):
        assert "(" in keys["opencl devices"], "says why there is none"
    assert "shepp-logan" in keys["phantoms"]


def test_tf_list_and_print(segcast):
    names = run(["tf"], check=0).stdout.decode().split()
    assert "mri-soft" in names and len(names) >= 4
    table = run(["tf", "mri-soft"], check=0).stdout.decode()
    op, col = [], []
    for line in table.splitlines():
        if line.startswith("#"):
            continue
        v = [float(x) for x in line.split()]
        (op if len(v) == 2 else col).append(v)
    assert len(op) == len(col) == 256
    by_value = {v[0]: v[1] for v in op}
    # mri-soft: opacity 0 at <= 50, 0.10 at 100, 0.40 at >= 200.
    assert by_value[50] == 0 and by_value[100] == pytest.approx(0.1)
    assert by_value[200] == pytest.approx(0.4) and by_value[255] == pytest.approx(0.4)
    assert col[0][1:] == pytest.approx([0.8, 0.4, 0.3], abs=1e-6)
    assert col[-1][1:] == pytest.approx([1.0, 1.0, 0.9], abs=1e-6)


@pytest.mark.parametrize("gz", [False, True], ids=["raw", "gzip"])
def test_phantom(segcast, tmp_path, gz):
    args = ["phantom", "marschner-lobb", "12"] + (["--gzip"] if gz else [])
    data = run(args, check=0).stdout
    head, _, body = data.partition(b"\n\n")
    assert head.startswith(b"NRRD0004\n")
    assert b"sizes: 12 12 12" in head and b"type: uint8" in head
    assert (b"encoding: gzip" if gz else b"encoding: raw") in head
    raw = gzip.decompress(body) if gz else body
    assert len(raw) == 12 ** 3 and max(raw) > 200
    out = tmp_path / "ml.nrrd"
    run(args + ["-o", out], check=0)
    assert out.read_bytes() == data
    assert files_in(tmp_path) == ["ml.nrrd"]
    info = run(["info", out], check=0).stdout.decode()
    assert "dims: 12 12 12" in info


def test_unknown_command(segcast):
    one_error_line(run(["frobnicate"]), 2)
    one_error_line(run(["help", "frobnicate"]), 2)
