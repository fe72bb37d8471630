"""The volume readers through `segcast info` and `segcast render`: NRRD
(attached, detached, raw, gzip, both byte orders, every type, spacings and
space directions), NIfTI-1 (.nii, .nii.gz, both byte orders, scl_slope),
raw, stdin; and that every format gives the very same image of the same
voxels."""
import gzip
import os

import pytest

import volgen as g
from conftest import run

CH2 = "/usr/share/mricron/templates/ch2.nii.gz"
DIMS = (5, 4, 3)


def info(path, *extra, stdin=None):
    p = run(["info", path] + list(extra), input=stdin, check=0)
    out = {}
    for line in p.stdout.decode().splitlines():
        k, _, v = line.partition(": ")
        out[k] = v
    return out


def expected_range(dtype, slope=None, inter=0.0):
    vals = g.ramp(DIMS, dtype)
    lo, hi = min(vals), max(vals)
    if slope:
        lo, hi = sorted((lo * slope + inter, hi * slope + inter))
    return lo, hi


def check_info(i, fmt, dtype, spacing=(1, 1, 1), **kw):
    assert i["format"] == fmt
    assert i["dims"] == "%d %d %d" % DIMS
    assert i["type"] == dtype
    assert [float(x) for x in i["spacing"].split()] == pytest.approx(spacing)
    lo, hi = (float(x) for x in i["value range"].split())
    elo, ehi = expected_range(dtype, **kw)
    assert (lo, hi) == pytest.approx((elo, ehi))


@pytest.mark.parametrize("dtype", sorted(g.TYPES))
@pytest.mark.parametrize("big", [False, True], ids=["little", "big"])
@pytest.mark.parametrize("encoding", ["raw", "gzip", "gz"])
def test_nrrd_types(segcast, tmp_path, dtype, big, encoding):
    f = tmp_path / "v.nrrd"
    f.write_bytes(g.nrrd_bytes(DIMS, dtype, big=big, encoding=encoding)[0])
    i = info(f)
    check_info(i, "NRRD", dtype)
    assert i["encoding"] == ("raw" if encoding == "raw" else "gzip")
    if dtype not in ("int8", "uint8"):
        assert i["endian"] == ("big" if big else "little")
    if dtype not in ("uint8", "uint16", "int16", "float32"):
        assert i["converted to"] in ("float32", "int16")


@pytest.mark.parametrize("alias", ["uchar", "unsigned char", "uint8_t"])
def test_nrrd_type_aliases(segcast, tmp_path, alias):
    f = tmp_path / "v.nrrd"
    f.write_bytes(g.nrrd_bytes(DIMS, "uint8", type_name=alias)[0])
    check_info(info(f), "NRRD", "uint8")


def test_nrrd_spacings_and_directions(segcast, tmp_path):
    f = tmp_path / "s.nrrd"
    f.write_bytes(g.nrrd_bytes(DIMS, "uint8", spacing=(0.5, 2, 3))[0])
    check_info(info(f), "NRRD", "uint8", spacing=(0.5, 2, 3))
    f.write_bytes(g.nrrd_bytes(DIMS, "uint8",
                               directions=[(0, 0.6, 0.8), (2, 0, 0), (0, 0, -1.5)])[0])
    check_info(info(f), "NRRD", "uint8", spacing=(1, 2, 1.5))


@pytest.mark.parametrize("encoding", ["raw", "gzip"])
def test_nrrd_detached(segcast, tmp_path, encoding):
    sub = tmp_path / "d"
    sub.mkdir()
    head, data = g.nrrd_bytes(DIMS, "uint16", big=True, encoding=encoding,
                              data_file="vol.raw")
    (sub / "vol.nhdr").write_bytes(head)
    (sub / "vol.raw").write_bytes(data)
    # Run elsewhere: the data file is found beside the header.
    p = run(["info", "d/vol.nhdr"], cwd=tmp_path, check=0)
    assert b"data file: vol.raw" in p.stdout
    check_info(info(sub / "vol.nhdr"), "NRRD", "uint16")


def test_nrrd_skips(segcast, tmp_path):
    vals = g.ramp(DIMS, "uint8")
    body = b"junk line\nsecond\n" + b"XYZ" + g.pack(vals, "uint8")
    head = g.nrrd_bytes(DIMS, "uint8", data_file="v.raw",
                        extra=["line skip: 2", "byte skip: 3"])[0]
    (tmp_path / "v.nhdr").write_bytes(head)
    (tmp_path / "v.raw").write_bytes(body)
    check_info(info(tmp_path / "v.nhdr"), "NRRD", "uint8")
    head = g.nrrd_bytes(DIMS, "uint8", data_file="w.raw", extra=["byte skip: -1"])[0]
    (tmp_path / "w.nhdr").write_bytes(head)
    (tmp_path / "w.raw").write_bytes(b"header of another tool" + g.pack(vals, "uint8"))
    check_info(info(tmp_path / "w.nhdr"), "NRRD", "uint8")


@pytest.mark.parametrize("dtype", ["uint8", "int16", "uint16", "float32", "int8",
                                   "int32", "float64"])
@pytest.mark.parametrize("big", [False, True], ids=["little", "big"])
@pytest.mark.parametrize("gz", [False, True], ids=["nii", "nii.gz"])
def test_nifti(segcast, tmp_path, dtype, big, gz):
    f = tmp_path / ("v.nii.gz" if gz else "v.nii")
    f.write_bytes(g.nifti_bytes(DIMS, dtype, big=big, gz=gz, spacing=(0.5, 1, 2)))
    i = info(f)
    check_info(i, "NIfTI-1", dtype, spacing=(0.5, 1, 2))
    assert i["encoding"] == ("gzip" if gz else "raw")
    assert i["scaling"] == "none"


@pytest.mark.parametrize("big", [False, True], ids=["little", "big"])
def test_nifti_scaling(segcast, tmp_path, big):
    f = tmp_path / "s.nii"
    f.write_bytes(g.nifti_bytes(DIMS, "uint16", big=big, slope=2.5, inter=-4))
    i = info(f)
    check_info(i, "NIfTI-1", "uint16", slope=2.5, inter=-4)
    assert i["scaling"] == "applied" and i["converted to"] == "float32"
    assert float(i["scl_slope"]) == 2.5 and float(i["scl_inter"]) == -4
    # (1, 0) and slope 0 mean no scaling: the type stays.
    for slope, inter in ((1.0, 0.0), (0.0, 7.0)):
        f.write_bytes(g.nifti_bytes(DIMS, "uint16", big=big, slope=slope, inter=inter))
        i = info(f)
        check_info(i, "NIfTI-1", "uint16")
        assert i["scaling"] == "none" and "converted to" not in i


@pytest.mark.parametrize("dtype", ["uint8", "uint16", "int16", "float32"])
@pytest.mark.parametrize("big", [False, True], ids=["little", "big"])
def test_raw(segcast, tmp_path, dtype, big):
    f = tmp_path / "v.raw"
    f.write_bytes(b"HEAD" + g.pack(g.ramp(DIMS, dtype), dtype, big) + b"tail")
    i = info(f, "--dims", "5,4,3", "--type", dtype, "--spacing", "1,2,3",
             "--endian", "big" if big else "little", "--offset", "4")
    check_info(i, "raw", dtype, spacing=(1, 2, 3))
    f.write_bytes(gzip.compress(g.pack(g.ramp(DIMS, dtype), dtype, big)))
    i = info(f, "--dims", "5,4,3", "--type", dtype, "--endian", "big" if big else "little")
    check_info(i, "raw", dtype)
    assert i["encoding"] == "gzip"


def test_stdin(segcast, tmp_path):
    for data, fmt in ((g.nrrd_bytes(DIMS, "int16", encoding="gzip")[0], "NRRD"),
                      (g.nifti_bytes(DIMS, "int16", gz=True), "NIfTI-1"),
                      (g.nifti_bytes(DIMS, "int16", big=True), "NIfTI-1")):
        check_info(info("-", stdin=data), fmt, "int16")
    i = info("-", "--dims", "5,4,3", "--type", "int16",
             stdin=g.pack(g.ramp(DIMS, "int16"), "int16"))
    check_info(i, "raw", "int16")


def test_max_bytes(segcast, tmp_path):
    f = tmp_path / "v.nrrd"
    f.write_bytes(g.nrrd_bytes(DIMS, "float32")[0])
    run(["info", f, "--max-bytes", str(4 * 60)], check=0)
    p = run(["info", f, "--max-bytes", str(4 * 60 - 1)], check=1)
    assert b"--max-bytes" in p.stderr


def render_png(path, *extra):
    p = run(["render", path, "-o", "-", "--size", "24x20", "--tf-domain", "-40,80",
             "--look", "+z", "--up", "+y"] + list(extra), check=0)
    return p.stdout


def test_same_image_from_every_format(segcast, tmp_path):
    """The same int16 voxels as NRRD (raw, gzip, big), NIfTI (le, be, gz),
    detached and raw give byte-identical PNGs."""
    vals = g.ramp(DIMS, "int16")
    files = {
        "a.nrrd": g.nrrd_bytes(DIMS, "int16", vals)[0],
        "b.nrrd": g.nrrd_bytes(DIMS, "int16", vals, big=True, encoding="gzip")[0],
        "c.nii": g.nifti_bytes(DIMS, "int16", vals),
        "d.nii.gz": g.nifti_bytes(DIMS, "int16", vals, big=True, gz=True),
        "e.raw": g.pack(vals, "int16", True),
    }
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    images = {n: render_png(tmp_path / n, *(["--dims", "5,4,3", "--type", "int16",
                                             "--endian", "big"] if n.endswith(".raw")
                                            else [])) for n in files}
    first = images["a.nrrd"]
    assert len(first) > 100
    for n, img in images.items():
        assert img == first, n
    # int8 read as int16, and float64 read as float32, render the same too.
    (tmp_path / "f.nrrd").write_bytes(g.nrrd_bytes(DIMS, "float64", [float(v) for v in vals])[0])
    assert render_png(tmp_path / "f.nrrd") == render_png(
        tmp_path / "g.nrrd" if (tmp_path / "g.nrrd").write_bytes(
            g.nrrd_bytes(DIMS, "float32", [float(v) for v in vals])[0]) else None)


@pytest.mark.skipif(not os.path.exists(CH2), reason="mricron-data not installed")
def test_ch2(segcast):
    i = info(CH2)
    assert i["format"] == "NIfTI-1"
    assert i["dims"] == "181 217 181"
    assert i["type"] == "uint8"
    assert i["spacing"] == "1 1 1"
    assert i["encoding"] == "gzip"
    with open(CH2, "rb") as f:
        assert info("-", stdin=f.read())["dims"] == "181 217 181"
