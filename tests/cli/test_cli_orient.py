"""Volumes in world space through the CLI (issue 13): files written by
nibabel, SimpleITK, pynrrd and Teem's unu, in RAS, LAS, LPS, a sagittal
permutation and an oblique rotation, render the same image of the same
object; `segcast info` reports the grid each writer meant; the mricron
templates are seen from the front with the subject's right on the left."""
import glob
import os
import shutil
import subprocess

import numpy as np
import pytest

from conftest import one_error_line, run

nib = pytest.importorskip("nibabel")
nrrd = pytest.importorskip("nrrd")
sitk = pytest.importorskip("SimpleITK")
UNU = shutil.which("teem-unu") or shutil.which("unu")

SHAPE = (18, 22, 26)
SPACING = np.array([1.5, 1.2, 1.0])
ORIGIN = np.array([-10.0, 20.0, 5.0])
LPS = np.diag([-1.0, -1.0, 1.0])


def world_object():
    """An object with no symmetry, on an RAS grid (index = x, y, z)."""
    i, j, k = np.meshgrid(*[np.arange(n, dtype=float) for n in SHAPE], indexing="ij")
    x, y, z = i * SPACING[0], j * SPACING[1], k * SPACING[2]
    v = 220 * np.exp(-((x - 8) ** 2 + (y - 16) ** 2 + (z - 18) ** 2) / 18)
    v += 160 * np.exp(-((x - 19) ** 2 + (y - 8) ** 2 + (z - 8) ** 2) / 10)
    v += 120 * ((x > 20) & (y > 18) & (z < 8))
    return v.astype(np.float32)


def rot_z(deg):
    t = np.radians(deg)
    return np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])


def variants():
    """name -> (stored array (x fastest in memory order F), 4x4 RAS affine):
    one object, stored five ways (the oblique one is the object turned by
    30 degrees about z)."""
    w = world_object()
    n = np.array(SHAPE) - 1
    out = {}
    a = np.eye(4)
    a[:3, :3] = np.diag(SPACING)
    a[:3, 3] = ORIGIN
    out["ras"] = (w, a)
    b = a.copy()
    b[:3, 0] *= -1
    b[:3, 3] = ORIGIN + [n[0] * SPACING[0], 0, 0]
    out["las"] = (w[::-1], b)
    c = a.copy()
    c[:3, 0] *= -1
    c[:3, 1] *= -1
    c[:3, 3] = ORIGIN + [n[0] * SPACING[0], n[1] * SPACING[1], 0]
    out["lps"] = (w[::-1, ::-1], c)
    # Sagittal storage: index axes (y, z, x), x running right to left.
    d = np.zeros((4, 4))
    d[3, 3] = 1
    d[1, 0], d[2, 1], d[0, 2] = SPACING[1], SPACING[2], -SPACING[0]
    d[:3, 3] = ORIGIN + [n[0] * SPACING[0], 0, 0]
    out["sagittal"] = (np.ascontiguousarray(w[::-1].transpose(1, 2, 0)), d)
    e = a.copy()
    e[:3, :3] = rot_z(30) @ np.diag(SPACING)
    out["oblique"] = (w, e)
    return out


VARIANTS = variants()


# --- writers: each writes (array, RAS affine) to a file, returns its path ---

def w_nibabel(tmp, arr, aff, name):
    p = tmp / (name + ".nii.gz")
    nib.Nifti1Image(arr, aff).to_filename(str(p))
    return p


def w_nibabel_qform(tmp, arr, aff, name):
    """qform only (qfac -1 for mirrored grids), sform_code 0."""
    img = nib.Nifti1Image(arr, None)
    img.set_qform(aff, code=1)
    img.set_sform(None, code=0)
    p = tmp / (name + "_q.nii")
    img.to_filename(str(p))
    assert int(nib.load(str(p)).header["sform_code"]) == 0
    return p


def w_nibabel_nifti2(tmp, arr, aff, name):
    p = tmp / (name + ".nii")
    nib.Nifti2Image(arr, aff).to_filename(str(p))
    return p


def w_nibabel_pair(tmp, arr, aff, name):
    p = tmp / (name + ".hdr")
    nib.Nifti1Pair(arr, aff).to_filename(str(p))
    assert (tmp / (name + ".img")).exists()
    return p


def _sitk_image(arr, aff):
    img = sitk.GetImageFromArray(np.ascontiguousarray(arr.transpose(2, 1, 0)))
    m = aff[:3, :3]
    sp = np.linalg.norm(m, axis=0)
    img.SetSpacing([float(s) for s in sp])
    img.SetDirection([float(x) for x in (LPS @ (m / sp)).ravel()])
    img.SetOrigin([float(x) for x in LPS @ aff[:3, 3]])
    return img


def w_sitk_nrrd(tmp, arr, aff, name):
    p = tmp / (name + "_itk.nrrd")
    sitk.WriteImage(_sitk_image(arr, aff), str(p))
    return p


def w_sitk_nifti(tmp, arr, aff, name):
    p = tmp / (name + "_itk.nii.gz")
    sitk.WriteImage(_sitk_image(arr, aff), str(p))
    return p


def w_pynrrd_lps(tmp, arr, aff, name, encoding="raw"):
    p = tmp / ("%s_%s.nrrd" % (name, encoding))
    hdr = {"space": "left-posterior-superior",
           "space directions": (LPS @ aff[:3, :3]).T,
           "space origin": LPS @ aff[:3, 3], "encoding": encoding,
           "kinds": ["domain"] * 3}
    nrrd.write(str(p), np.asfortranarray(arr), hdr, index_order="F")
    return p


def w_pynrrd_ras_bzip2(tmp, arr, aff, name):
    p = tmp / (name + "_ras.nhdr")
    hdr = {"space": "RAS", "space directions": aff[:3, :3].T,
           "space origin": aff[:3, 3], "encoding": "bzip2"}
    nrrd.write(str(p), np.asfortranarray(arr), hdr, index_order="F",
               detached_header=True)
    return p


def w_pynrrd_ascii(tmp, arr, aff, name):
    return w_pynrrd_lps(tmp, arr, aff, name, "ascii")


def w_unu(tmp, arr, aff, name, encoding="raw"):
    raw = tmp / (name + ".f32")
    np.asfortranarray(arr, dtype="<f4").ravel(order="F").tofile(str(raw))
    m = LPS @ aff[:3, :3]
    o = LPS @ aff[:3, 3]
    vec = lambda v: "(%s)" % ",".join(repr(float(x)) for x in v)  # noqa: E731
    p = tmp / ("%s_unu_%s.nrrd" % (name, encoding))
    subprocess.run([UNU, "make", "-i", str(raw), "-t", "float", "-e", "raw", "-en",
                    "little", "-s"] + [str(s) for s in arr.shape] +
                   ["-spc", "LPS", "-orig", vec(o), "-dirs",
                    " ".join(vec(m[:, c]) for c in range(3)), "-o", str(p)],
                   check=True, capture_output=True)
    if encoding != "raw":
        subprocess.run([UNU, "save", "-f", "nrrd", "-e", encoding, "-i", str(p), "-o",
                        str(p)], check=True, capture_output=True)
    return p


def w_unu_hex(tmp, arr, aff, name):
    return w_unu(tmp, arr, aff, name, "hex")


def w_unu_bzip2(tmp, arr, aff, name):
    return w_unu(tmp, arr, aff, name, "bzip2")


WRITERS = {"nibabel": w_nibabel, "nibabel-qform": w_nibabel_qform,
           "nibabel-nifti2": w_nibabel_nifti2, "nibabel-pair": w_nibabel_pair,
           "sitk-nrrd": w_sitk_nrrd, "sitk-nifti": w_sitk_nifti,
           "pynrrd-lps": w_pynrrd_lps, "pynrrd-ras-bzip2": w_pynrrd_ras_bzip2,
           "pynrrd-ascii": w_pynrrd_ascii, "unu": w_unu, "unu-hex": w_unu_hex,
           "unu-bzip2": w_unu_bzip2}


def writer(name):
    if name.startswith("unu") and not UNU:
        pytest.skip("Teem's unu is not installed (Debian teem-apps)")
    return WRITERS[name]


# --- rendering and info -------------------------------------------------------

def read_image_nrrd(path):
    """A float32 4 x W x H NRRD image (segcast's --format nrrd) as H x W x 4."""
    b = open(path, "rb").read()
    i = b.index(b"\n\n")
    sizes = [int(x) for line in b[:i].decode().splitlines()
             if line.startswith("sizes:") for x in line.split()[1:]]
    return np.frombuffer(b[i + 2:], dtype="<f4").reshape(sizes[::-1])


def render(path, tmp, *args, size="40x40"):
    out = tmp / ("r%d.nrrd" % len(os.listdir(tmp)))
    p = run(["render", path, "-o", out, "--size", size, "--threads", "1"] + list(args))
    assert p.returncode == 0, p.stderr
    img = read_image_nrrd(out)
    out.unlink()
    return img


def info(path):
    p = run(["info", path])
    assert p.returncode == 0, p.stderr
    d = {}
    for line in p.stdout.decode().splitlines():
        k, _, v = line.partition(": ")
        d[k] = v
    return d


def grid_of(d):
    """(origin, direction, spacing) from `segcast info`."""
    origin = np.array([float(x) for x in d["origin"].split()])
    direction = np.array([[float(x) for x in row.split()]
                          for row in d["direction"].split(";")])
    spacing = np.array([float(x) for x in d["spacing"].split()])
    return origin, direction, spacing


# Two renders of one object differ only where sample positions round
# differently: far below what an orientation error does (values ~0.5).
TOL = 2e-3
VIEWS = (("-y", "+z"), ("-x", "+z"), ("+z", "+y"))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ref")
    arr, aff = VARIANTS["ras"]
    p = w_nibabel(tmp, arr, aff, "ref")
    return {look: render(p, tmp, "--look", look, "--up", up) for look, up in VIEWS}


@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("wname", sorted(WRITERS))
def test_writer_grid_reported(segcast, tmp_path, wname, variant):
    """info's origin, direction and spacing are the writer's affine (NumPy
    reference: the affine's columns normalised), its axis codes nibabel's."""
    arr, aff = VARIANTS[variant]
    p = writer(wname)(tmp_path, arr, aff, variant)
    d = info(p)
    origin, direction, spacing = grid_of(d)
    m = aff[:3, :3]
    want_sp = np.linalg.norm(m, axis=0)
    np.testing.assert_allclose(spacing, want_sp, atol=1e-5)
    np.testing.assert_allclose(direction, m / want_sp, atol=1e-6)
    np.testing.assert_allclose(origin, aff[:3, 3], atol=1e-4)
    assert d["orientation"] == "".join(nib.aff2axcodes(aff))
    assert [int(x) for x in d["dims"].split()] == list(arr.shape)


@pytest.mark.parametrize("variant", ["las", "lps", "sagittal"])
@pytest.mark.parametrize("wname", sorted(WRITERS))
def test_writers_render_the_same_object(segcast, tmp_path, reference, wname, variant):
    """Every storage of the object renders the RAS file's image."""
    arr, aff = VARIANTS[variant]
    p = writer(wname)(tmp_path, arr, aff, variant)
    for look, up in VIEWS:
        img = render(p, tmp_path, "--look", look, "--up", up)
        assert img[..., 3].max() > 0.3, "empty image"
        err = np.abs(img - reference[look]).max()
        assert err < TOL, "%s %s --look %s: max difference %g" % (wname, variant, look, err)


@pytest.mark.parametrize("wname", sorted(WRITERS))
def test_oblique_is_a_turned_camera(segcast, tmp_path, reference, wname):
    """The object turned by +30 degrees about z, seen along -y, is the
    upright object seen with the camera turned by -30 degrees (--azimuth)."""
    arr, aff = VARIANTS["oblique"]
    p = writer(wname)(tmp_path, arr, aff, "oblique")
    img = render(p, tmp_path, "--look", "-y", "--up", "+z")
    ras = w_nibabel(tmp_path, *VARIANTS["ras"], "upright")
    turned = render(ras, tmp_path, "--look", "-y", "--azimuth", "-30")
    assert np.abs(img - turned).max() < TOL
    assert np.abs(img - reference["-y"]).max() > 0.1, "the rotation was ignored"


def test_orientation_changes_the_image(segcast, tmp_path, reference):
    """The test object is not symmetric: an unflipped LAS array would fail."""
    arr, aff = VARIANTS["ras"]
    raw = w_nibabel(tmp_path, arr[::-1].copy(), aff, "mirror")
    assert np.abs(render(raw, tmp_path, "--look", "-y", "--up", "+z") -
                  reference["-y"]).max() > 0.1


def test_negative_spacing_from_unu_make(segcast, tmp_path, reference):
    """`unu make -sp -1.5 ...` (no space): x runs the other way, as LAS."""
    if not UNU:
        pytest.skip("Teem's unu is not installed (Debian teem-apps)")
    arr, _ = VARIANTS["las"]
    raw = tmp_path / "v.f32"
    np.asfortranarray(arr, dtype="<f4").ravel(order="F").tofile(str(raw))
    p = tmp_path / "neg.nrrd"
    subprocess.run([UNU, "make", "-i", str(raw), "-t", "float", "-en", "little", "-s"] +
                   [str(s) for s in arr.shape] + ["-sp", "-1.5", "1.2", "1", "-o", str(p)],
                   check=True, capture_output=True)
    assert b"spacings: -1.5" in p.read_bytes()
    d = info(p)
    assert d["orientation"] == "LAS"
    assert np.abs(render(p, tmp_path, "--look", "-y", "--up", "+z") -
                  reference["-y"]).max() < TOL


# --- the mricron templates -----------------------------------------------------

TEMPLATES = sorted(glob.glob("/usr/share/mricron/templates/*.nii.gz"))


@pytest.mark.skipif(not TEMPLATES, reason="mricron-data is not installed")
@pytest.mark.parametrize("path", TEMPLATES, ids=[os.path.basename(t) for t in TEMPLATES])
def test_templates_seen_from_the_front(segcast, tmp_path, path):
    """--look -y shows the face from the front, subject's right on the image's
    left: the template renders as its RAS-resampled copy (nibabel's
    as_closest_canonical), and an LAS-stored one as the mirror image of its
    raw-index render."""
    img = nib.load(path)
    canon = nib.as_closest_canonical(img)
    c = tmp_path / "canonical.nii.gz"
    canon.to_filename(str(c))
    # TRC: SRC's segment decisions (a similarity threshold) would turn the
    # rounding of mirrored index arithmetic into visible steps on label maps.
    args = ("--look", "-y", "--method", "trc",
            "--tf-domain", "0,%g" % max(1.0, float(np.max(img.dataobj))))
    mine = render(path, tmp_path, *args, size="48x48")
    assert np.abs(mine - render(c, tmp_path, *args, size="48x48")).max() < TOL
    assert info(path)["orientation"] == "".join(nib.aff2axcodes(img.affine))
    if nib.aff2axcodes(img.affine) == ("L", "A", "S"):
        raw = tmp_path / "raw.nii.gz"
        zooms = [float(z) for z in img.header.get_zooms()[:3]]
        nib.Nifti1Image(np.asarray(img.dataobj), np.diag(zooms + [1.0])).to_filename(str(raw))
        plain = render(raw, tmp_path, *args, size="48x48")
        assert np.abs(mine - plain[:, ::-1]).max() < TOL
        assert np.abs(mine - plain).max() > 0.05


def test_ch2_renders_as_before(segcast, tmp_path):
    """ch2 is RAS with an origin: its image is the one of an unoriented
    volume of the same voxels (what segcast 0.1 drew)."""
    path = "/usr/share/mricron/templates/ch2.nii.gz"
    if not os.path.exists(path):
        pytest.skip("mricron-data is not installed")
    img = nib.load(path)
    raw = tmp_path / "raw.nii"
    plain = nib.Nifti1Image(np.asarray(img.dataobj), np.eye(4))
    plain.set_sform(None, code=0)
    plain.to_filename(str(raw))
    a = render(path, tmp_path, size="64x64")
    b = render(raw, tmp_path, size="64x64")
    assert np.array_equal(a, b)


# --- --look / --up aliases -------------------------------------------------------

@pytest.mark.parametrize("alias,axis", [("anterior", "-y"), ("posterior", "+y"),
                                        ("left", "+x"), ("right", "-x"),
                                        ("superior", "-z"), ("inferior", "+z")])
def test_look_aliases(segcast, tmp_path, alias, axis):
    arr, aff = VARIANTS["ras"]
    p = w_nibabel(tmp_path, arr, aff, "v")
    up = ["--up", "anterior"] if axis[1] == "z" else []
    up_axis = ["--up", "+y"] if axis[1] == "z" else []
    assert np.array_equal(render(p, tmp_path, "--look", alias, *up),
                          render(p, tmp_path, "--look", axis, *up_axis))


def test_up_aliases(segcast, tmp_path):
    arr, aff = VARIANTS["ras"]
    p = w_nibabel(tmp_path, arr, aff, "v")
    for alias, axis in (("superior", "+z"), ("inferior", "-z"), ("right", "+x"),
                        ("left", "-x")):
        look = "-y" if axis[1] != "y" else "-z"
        assert np.array_equal(render(p, tmp_path, "--up", alias, "--look", look),
                              render(p, tmp_path, "--up", axis, "--look", look))


def test_bad_look_alias(segcast, tmp_path):
    p = run(["render", "--phantom", "noise", "--phantom-size", "8", "--look", "front",
             "-o", tmp_path / "x.png"])
    one_error_line(p, 1)
    assert b"anterior" in p.stderr
