"""The readers' side of issue 13: NIfTI-2, .hdr/.img pairs, xyzt_units,
nifti_clib scaling, the qform/sform/pixdim rules; NRRD kinds, 4-D files,
the ascii/hex/bzip2 encodings and multi-file data.  Values are checked
against what nibabel, SimpleITK and Teem's unu read from the same file."""
import bz2
import gzip
import shutil
import subprocess

import numpy as np
import pytest

from conftest import one_error_line, run
from test_cli_orient import grid_of, info, read_image_nrrd

nib = pytest.importorskip("nibabel")
sitk = pytest.importorskip("SimpleITK")
nrrd = pytest.importorskip("nrrd")
UNU = shutil.which("teem-unu") or shutil.which("unu")


def ramp(shape=(5, 6, 7), dtype=np.int16):
    return np.arange(np.prod(shape), dtype=dtype).reshape(shape, order="F")


def error(args):
    p = run(args)
    one_error_line(p, 1)
    return p.stderr.decode()


# --- NIfTI ------------------------------------------------------------------------

@pytest.mark.parametrize("code,pixdim,mm", [(3, 900.0, 0.9), (1, 0.0009, 0.9), (2, 0.9, 0.9),
                                            (0, 0.9, 0.9)])
def test_xyzt_units_in_mm(segcast, tmp_path, code, pixdim, mm):
    """Micrometres and metres become mm, as SimpleITK reads them."""
    img = nib.Nifti1Image(ramp(), np.diag([pixdim, pixdim, pixdim, 1.0]))
    img.header["xyzt_units"] = code
    p = tmp_path / "u.nii"
    img.to_filename(str(p))
    origin, direction, spacing = grid_of(info(p))
    np.testing.assert_allclose(spacing, [mm] * 3, rtol=1e-6)
    np.testing.assert_allclose(spacing, sitk.ReadImage(str(p)).GetSpacing(), rtol=1e-6)


def test_nan_intercept_with_a_slope(segcast, tmp_path):
    """scl_slope 2, scl_inter NaN: nifti_clib (and ITK) read the intercept
    as 0 and scale; the old reader dropped the scaling."""
    img = nib.Nifti1Image(ramp(), np.eye(4))
    img.header.set_slope_inter(2.0, 0.0)
    p = tmp_path / "s.nii"
    img.to_filename(str(p))
    b = bytearray(p.read_bytes())
    b[116:120] = np.float32(np.nan).tobytes()
    p.write_bytes(bytes(b))
    d = info(p)
    assert d["scaling"] == "applied"
    assert [float(x) for x in d["value range"].split()] == [0.0, 2.0 * (5 * 6 * 7 - 1)]
    assert sitk.GetArrayFromImage(sitk.ReadImage(str(p))).max() == 2.0 * (5 * 6 * 7 - 1)


@pytest.mark.parametrize("slope", [0.0, float("nan"), float("inf")])
def test_no_scaling_for_invalid_slope(segcast, tmp_path, slope):
    img = nib.Nifti1Image(ramp(), np.eye(4))
    p = tmp_path / "s.nii"
    img.to_filename(str(p))
    b = bytearray(p.read_bytes())
    b[112:116] = np.float32(slope).tobytes()
    p.write_bytes(bytes(b))
    d = info(p)
    assert d["scaling"] == "none" and d["type"] == "int16" and "converted to" not in d


def test_qform_when_sform_code_is_zero_and_pixdim_without_either(segcast, tmp_path):
    aff = np.array([[0, 0, -2.0, 10], [1.5, 0, 0, -4], [0, 1.0, 0, 3], [0, 0, 0, 1]])
    img = nib.Nifti1Image(ramp(), None)
    img.set_qform(aff, code=1)
    img.set_sform(np.diag([9.0, 9, 9, 1]), code=0)  # must be ignored
    p = tmp_path / "q.nii"
    img.to_filename(str(p))
    d = info(p)
    assert d["orientation from"] == "qform"
    origin, direction, spacing = grid_of(d)
    np.testing.assert_allclose(direction * spacing, aff[:3, :3], atol=1e-6)
    np.testing.assert_allclose(origin, aff[:3, 3], atol=1e-6)
    # Neither: the standard's "method 1" as nifti_clib builds it (ITK takes
    # identity in its LPS, nibabel flips x and centres: segcast(1) says so).
    p2 = tmp_path / "none.nii"
    img.to_filename(str(p2))
    b = bytearray(p2.read_bytes())
    b[252:256] = bytes(4)  # qform_code, sform_code: 0 (nibabel would set one)
    b[80:92] = np.array([1.5, 1.25, 2.0], "<f4").tobytes()  # pixdim[1..3]
    p2.write_bytes(bytes(b))
    assert int(nib.load(str(p2)).header["qform_code"]) == 0
    d = info(p2)
    assert d["orientation from"] == "pixdim"
    origin, direction, spacing = grid_of(d)
    np.testing.assert_allclose(spacing, [1.5, 1.25, 2.0])
    assert origin.tolist() == [0, 0, 0] and np.array_equal(direction, np.eye(3))


def test_sheared_sform_gives_way_to_the_qform(segcast, tmp_path):
    img = nib.Nifti1Image(ramp(), None)
    img.set_qform(np.diag([2.0, 2, 2, 1]), code=1)
    shear = np.diag([2.0, 2, 2, 1])
    shear[0, 1] = 1.0
    img.set_sform(shear, code=2)
    p = tmp_path / "sh.nii"
    img.to_filename(str(p))
    assert info(p)["orientation from"] == "qform"
    b = bytearray(p.read_bytes())
    b[252:254] = bytes(2)  # qform_code 0
    p.write_bytes(bytes(b))
    d = info(p)
    assert d["orientation from"].startswith("sform (sheared")


def test_nifti2_matches_nifti1(segcast, tmp_path):
    aff = np.array([[-1.5, 0, 0, 30], [0, 0, 1.2, -5], [0, 2.0, 0, 7], [0, 0, 0, 1]])
    a, b = tmp_path / "one.nii", tmp_path / "two.nii.gz"
    nib.Nifti1Image(ramp(dtype=np.float32), aff).to_filename(str(a))
    nib.Nifti2Image(ramp(dtype=np.float32), aff).to_filename(str(b))
    da, db = info(a), info(b)
    assert db["format"] == "NIfTI-2" and da["format"] == "NIfTI-1"
    for k in ("dims", "orientation", "value range"):
        assert da[k] == db[k], k
    # NIfTI-1 stores float32, NIfTI-2 double: equal to float rounding.
    for x, y in zip(grid_of(da), grid_of(db)):
        np.testing.assert_allclose(x, y, rtol=1e-6, atol=1e-6)


def test_cifti2_is_refused_clearly(segcast, tmp_path):
    hdr = nib.Nifti2Header()
    hdr.set_data_shape((1, 1, 1, 1, 3, 100))
    hdr.set_data_dtype(np.float32)
    hdr["intent_code"] = 3006
    p = tmp_path / "x.dscalar.nii"
    nib.Nifti2Image(np.zeros((1, 1, 1, 1, 3, 100), np.float32), None, hdr).to_filename(str(p))
    msg = error(["info", p])
    assert "CIFTI-2" in msg


@pytest.mark.parametrize("ext", [".hdr", ".hdr.gz"])
def test_header_image_pairs(segcast, tmp_path, ext):
    aff = np.diag([-1.0, 2.0, 3.0, 1.0])
    p = tmp_path / ("pair" + ext)
    nib.Nifti1Pair(ramp(), aff).to_filename(str(p))
    d = info(p)
    assert d["orientation"] == "LAS" and d["value range"] == "0 209"
    assert d["data file"].startswith("pair.img")
    img = tmp_path / ("pair.img" + ext[4:])
    msg = error(["info", img])
    assert "pair.hdr" in msg and "header" in msg
    img.unlink()
    assert "image file" in error(["info", p])


def test_pair_header_from_stdin_is_refused_clearly(segcast, tmp_path):
    p = tmp_path / "pair.hdr"
    nib.Nifti1Pair(ramp(), np.eye(4)).to_filename(str(p))
    r = run(["info", "-"], input=p.read_bytes())
    one_error_line(r, 1)
    assert b".hdr" in r.stderr


# --- NRRD -------------------------------------------------------------------------

def test_own_rgba_output_is_refused_by_kinds(segcast, tmp_path):
    out = tmp_path / "img.nrrd"
    assert run(["render", "--phantom", "noise", "--phantom-size", "8", "--size", "8x8",
                "-o", out]).returncode == 0
    msg = error(["render", out, "-o", tmp_path / "x.png"])
    assert "RGBA-color" in msg and "axis 0" in msg


def test_four_dimensions_with_one_sample_axis(segcast, tmp_path):
    a = ramp((4, 5, 6, 1), np.uint8)
    p = tmp_path / "t.nrrd"
    nrrd.write(str(p), a, {"kinds": ["space", "space", "space", "time"]}, index_order="F")
    d = info(p)
    assert d["dims"] == "4 5 6" and d["value range"] == "0 119"
    b = ramp((2, 4, 5, 6), np.uint8)
    q = tmp_path / "v.nrrd"
    nrrd.write(str(q), b, {"kinds": ["vector", "space", "space", "space"]}, index_order="F")
    assert "vector" in error(["info", q])
    nrrd.write(str(q), b, {}, index_order="F")
    assert "4 axes" in error(["info", q])


@pytest.mark.skipif(not UNU, reason="Teem's unu is not installed (Debian teem-apps)")
def test_unu_axinsert_stub_axis(segcast, tmp_path):
    p = tmp_path / "a.nrrd"
    nrrd.write(str(p), ramp((4, 5, 6), np.int16), {}, index_order="F")
    q = tmp_path / "b.nrrd"
    subprocess.run([UNU, "axinsert", "-a", "1", "-i", str(p), "-o", str(q)], check=True,
                   capture_output=True)
    assert b"sizes: 4 1 5 6" in q.read_bytes()
    assert info(q)["dims"] == "4 5 6" and info(q)["value range"] == info(p)["value range"]


@pytest.mark.parametrize("encoding", ["ascii", "hex", "bzip2", "gzip", "raw"])
@pytest.mark.parametrize("dtype", [np.int16, np.float32, np.uint8, np.float64])
def test_encodings_read_as_pynrrd_wrote(segcast, tmp_path, encoding, dtype):
    a = (ramp((3, 4, 5), dtype) * (1.5 if dtype in (np.float32, np.float64) else 1)) - 7
    if dtype == np.uint8:
        a = ramp((3, 4, 5), dtype)
    p = tmp_path / "e.nrrd"
    if encoding == "hex":
        # pynrrd cannot write hex: write the header ourselves.
        body = "".join("%02x" % x for x in np.asfortranarray(a).ravel(order="F")
                       .astype(a.dtype.newbyteorder("<")).tobytes())
        t = {np.int16: "short", np.float32: "float", np.uint8: "uchar",
             np.float64: "double"}[dtype]
        p.write_bytes(("NRRD0004\ntype: %s\ndimension: 3\nsizes: 3 4 5\nendian: little\n"
                       "encoding: hex\n\n" % t).encode() +
                      "\n".join(body[i:i + 64] for i in range(0, len(body), 64)).encode())
        if UNU:
            r = subprocess.run([UNU, "minmax", str(p)], capture_output=True, check=True)
            assert b"min: %g" % a.min() in r.stdout
    else:
        nrrd.write(str(p), a, {"encoding": encoding}, index_order="F")
    lo, hi = [float(x) for x in info(p)["value range"].split()]
    assert (lo, hi) == (float(a.min()), float(a.max()))
    assert info(p)["encoding"] == encoding


@pytest.mark.parametrize("form", ["list", "pattern", "pattern-subdim", "list-gzip"])
def test_multi_file_data(segcast, tmp_path, form):
    data = np.arange(4 * 3 * 6, dtype=np.uint8)
    if form.startswith("list"):
        names = ["s%d.raw" % i for i in (2, 0, 1, 5, 4, 3)]
        head = "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 3 6\nencoding: %s\n" \
               "data file: LIST\n" % ("gzip" if form == "list-gzip" else "raw")
        head += "".join(n + "\n" for n in names)
        for n, chunk in zip(names, np.split(data, 6)):
            b = chunk.tobytes()
            (tmp_path / n).write_bytes(gzip.compress(b) if form == "list-gzip" else b)
    else:
        # SUBDIM 1: each file one row of 4 voxels (18 files); default: slices.
        count = 18 if form == "pattern-subdim" else 6
        names = ["v%03d.raw" % i for i in range(10, 10 + 2 * count, 2)]
        for n, chunk in zip(names, np.split(data, count)):
            (tmp_path / n).write_bytes(chunk.tobytes())
        head = "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 3 6\nencoding: raw\n" \
               "data file: v%%03d.raw 10 %d 2%s\n" % (10 + 2 * (count - 1),
                                                     " 1" if count == 18 else "")
    p = tmp_path / "m.nhdr"
    p.write_text(head)
    d = info(p)
    assert d["dims"] == "4 3 6" and d["value range"] == "0 71"
    out = tmp_path / "img.nrrd"
    assert run(["render", p, "-o", out, "--size", "8x8", "--tf-domain", "0,71"]).returncode == 0
    if UNU:
        one = tmp_path / "one.nrrd"
        subprocess.run([UNU, "save", "-f", "nrrd", "-e", "raw", "-i", str(p), "-o", str(one)],
                       check=True, capture_output=True)
        out2 = tmp_path / "img2.nrrd"
        assert run(["render", one, "-o", out2, "--size", "8x8",
                    "--tf-domain", "0,71"]).returncode == 0
        assert np.array_equal(read_image_nrrd(out), read_image_nrrd(out2))
    # A missing file is named in one line.
    (tmp_path / names[-1]).unlink()
    assert names[-1] in error(["info", p])


def test_bzip2_concatenated_and_corrupt(segcast, tmp_path):
    a = ramp((4, 4, 4), np.uint8).ravel(order="F").tobytes()
    head = b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 4 4\nencoding: bzip2\n\n"
    p = tmp_path / "c.nrrd"
    p.write_bytes(head + bz2.compress(a[:30]) + bz2.compress(a[30:]))
    assert info(p)["value range"] == "0 63"
    good = bz2.compress(a)
    p.write_bytes(head + good[:len(good) // 2])
    assert "bzip2" in error(["info", p])
    p.write_bytes(head + good[:10] + bytes(x ^ 0x55 for x in good[10:30]) + good[30:])
    assert "bzip2" in error(["info", p])


@pytest.mark.parametrize("space,flip", [("left-posterior-superior", (-1, -1, 1)),
                                        ("LPS", (-1, -1, 1)),
                                        ("left-anterior-superior", (-1, 1, 1)),
                                        ("right-anterior-superior", (1, 1, 1)),
                                        ("scanner-xyz", (1, 1, 1)),
                                        ("3D-right-handed", (1, 1, 1))])
def test_spaces_into_ras(segcast, tmp_path, space, flip):
    m = np.array([[0.0, 1.0, 0], [0, 0, 2.0], [1.5, 0, 0]])  # rows: axis vectors
    o = np.array([3.0, -4.0, 5.0])
    p = tmp_path / "s.nrrd"
    nrrd.write(str(p), ramp((3, 4, 5), np.uint8),
               {"space": space, "space directions": m, "space origin": o}, index_order="F")
    origin, direction, spacing = grid_of(info(p))
    f = np.diag(flip)
    np.testing.assert_allclose(direction * spacing, f @ m.T)
    np.testing.assert_allclose(origin, f @ o)


def test_time_space_with_a_time_axis(segcast, tmp_path):
    p = tmp_path / "t.nrrd"
    p.write_bytes(b"NRRD0004\ntype: uchar\ndimension: 4\nsizes: 2 2 2 1\nencoding: raw\n"
                  b"space: RAST\nspace directions: (1,0,0,0) (0,2,0,0) (0,0,3,0) (0,0,0,1)\n"
                  b"space origin: (1,2,3,0)\nkinds: space space space time\n\n" + bytes(range(8)))
    d = info(p)
    assert d["dims"] == "2 2 2" and d["spacing"] == "1 2 3" and d["origin"] == "1 2 3"
