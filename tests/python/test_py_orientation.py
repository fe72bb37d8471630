"""Volumes in the world from Python: affine= / origin= / direction=, the
declared axis order (no silent x-z swaps), Volume.from_nibabel and
Volume.from_nrrd, and an oblique volume against the NumPy reference."""
import os

import numpy as np
import pytest

import segcast
import segcast_reference as ref

CH2 = "/usr/share/mricron/templates/ch2.nii.gz"
# Two float32 ulps of 1, and a margin: what reordering the trilinear lerps
# (a permuted storage) or mirroring positions (a flip) can change.
ROUNDING = 5e-7


def sample_data():
    """A (z, y, x) = (18, 20, 24) uint8 ball with a shell and a texture (the
    golden scenes' volume): asymmetric in every axis, so a swap shows."""
    nz, ny, nx = 18, 20, 24
    z, y, x = np.mgrid[0:nz, 0:ny, 0:nx]
    r2 = (2 * x - nx) ** 2 + (2 * y - ny) ** 2 + (2 * z - nz) ** 2
    v = np.clip(255 - r2 * 255 // 420, 0, 255)
    v = np.where((r2 > 150) & (r2 < 230), 118, v) + ((x ^ (2 * y) ^ z) & 7) * 3
    v[:, :, :3] = 200  # a slab at low x, so left and right differ
    return np.clip(v, 0, 255).astype(np.uint8)


def rotation(axis, degrees):
    a = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    t = np.radians(degrees)
    return np.eye(3) + np.sin(t) * k + (1 - np.cos(t)) * k @ k


def affine_of(direction, spacing, origin):
    a = np.eye(4)
    a[:3, :3] = np.asarray(direction) * np.asarray(spacing, np.float64)
    a[:3, 3] = origin
    return a


TF = segcast.TransferFunction.preset("mri-soft")


def anterior(volume, size=40, **kw):
    """The view from the anterior side (RAS): along -y, +z up."""
    cam = segcast.Camera.looking(volume, "-y", "+z")
    return segcast.render(volume, TF, cam, size, size, isa="scalar", **kw)[0]


def check_close(a, b, tol=ROUNDING):
    assert a[..., 3].max() > 0.3, "nothing visible"
    d = np.abs(a - b).max()
    assert d <= tol, "images differ by %g" % d


# --- The axis order is declared ----------------------------------------------

def test_fortran_60_40_20_is_not_swapped():
    xyz = np.asfortranarray(np.random.default_rng(0).integers(0, 200, (60, 40, 20),
                                                              dtype=np.uint8))
    # Default axes: refused, with the fix (not np.ascontiguousarray).
    for copy in (False, True):
        with pytest.raises(ValueError, match=r'axes="xyz"') as e:
            segcast.Volume(xyz, copy=copy)
        assert "ascontiguousarray" not in str(e.value)
    vol = segcast.Volume(xyz, axes="xyz")
    assert vol.dims == (60, 40, 20) and vol.shape == (20, 40, 60)
    assert vol.borrowed and int(segcast.ffi.cast("uintptr_t", vol._buffer)) == xyz.ctypes.data
    # The same voxels as a C-ordered (z, y, x) array: the same image, bit
    # for bit; also when copied, or given as C-ordered xyz (then copied).
    zyx = np.ascontiguousarray(xyz.T)
    want = anterior(segcast.Volume(zyx))
    np.testing.assert_array_equal(anterior(vol), want)
    np.testing.assert_array_equal(anterior(segcast.Volume(xyz, axes="xyz", copy=True)), want)
    c_xyz = np.ascontiguousarray(xyz)
    with pytest.raises(ValueError, match="C-contiguous"):
        segcast.Volume(c_xyz, axes="xyz")
    np.testing.assert_array_equal(anterior(segcast.Volume(c_xyz, axes="xyz", copy=True)), want)
    # Declared (z, y, x) after all: copied in C order, as declared.
    assert segcast.Volume(xyz, axes="zyx", copy=True).dims == (20, 40, 60)
    # Any order of the letters; a thin Fortran array is caught too.
    yxz = np.ascontiguousarray(xyz.transpose(1, 0, 2))
    np.testing.assert_array_equal(anterior(segcast.Volume(yxz, axes="yxz", copy=True)), want)
    with pytest.raises(ValueError, match="Fortran order"):
        segcast.Volume(np.asfortranarray(np.zeros((60, 40, 1), np.uint8)))


def test_axes_argument_checked():
    data = np.zeros((4, 5, 6), np.uint8)
    for bad in ("xy", "xxz", "abc", 3):
        with pytest.raises(ValueError, match="axes"):
            segcast.Volume(data, axes=bad)


def test_strided_message_names_copy():
    data = np.zeros((8, 9, 20), np.uint8)[:, :, ::2]
    with pytest.raises(ValueError, match="copy=True") as e:
        segcast.Volume(data)
    assert "ascontiguousarray" not in str(e.value)


# --- affine=, origin=, direction= ---------------------------------------------

def test_affine_is_split_and_given_back():
    d = rotation((1, -2, 0.5), 30) @ np.diag([1, -1, 1])  # a rotation with a mirror
    a = affine_of(d, (0.9, 1.2, 2.5), (-90.0, 126.0, -72.0))
    vol = segcast.Volume(sample_data(), affine=a)
    np.testing.assert_allclose(vol.spacing, (0.9, 1.2, 2.5), rtol=1e-15)
    np.testing.assert_allclose(vol.direction, d, atol=1e-15)
    assert vol.origin == (-90.0, 126.0, -72.0)
    np.testing.assert_allclose(vol.affine, a, atol=1e-13)
    half = (np.array(vol.dims) - 1) * np.array(vol.spacing) / 2
    np.testing.assert_allclose(vol.center, a[:3, 3] + d @ half, atol=1e-12)
    cam = segcast.Camera.looking(vol, "-y", "+z")
    np.testing.assert_allclose(cam.center, vol.center, atol=1e-12)
    # The same with the keywords.
    same = segcast.Volume(sample_data(), spacing=(0.9, 1.2, 2.5), origin=a[:3, 3], direction=d)
    np.testing.assert_array_equal(anterior(vol), anterior(same))
    with pytest.raises(ValueError, match="either affine= or"):
        segcast.Volume(sample_data(), affine=a, spacing=(1, 1, 1))


def test_affine_shear_and_shape_refused():
    a = affine_of(np.eye(3), (1, 2, 3), (0, 0, 0))
    a[0, 1] = 2e-3 * 2  # column 1 tilted by 2e-3 towards x: a shear
    with pytest.raises(ValueError, match=r"not orthogonal .*shear"):
        segcast.Volume(sample_data(), affine=a)
    a[0, 1] = 1e-5 * 2  # within 1e-4: accepted, kept orthonormal
    vol = segcast.Volume(sample_data(), affine=a)
    assert np.abs(vol.direction.T @ vol.direction - np.eye(3)).max() < 1e-15
    for bad, what in ((np.eye(3), "4 x 4"), (np.diag([1, 1, 0, 1.0]), "column 2"),
                      (np.vstack([np.eye(4)[:3], [0, 0, 1, 1]]), "last row"),
                      (np.full((4, 4), np.nan), "non-finite")):
        with pytest.raises(ValueError, match=what):
            segcast.Volume(sample_data(), affine=bad)


def test_direction_checked_by_the_library():
    with pytest.raises(segcast.InvalidArgumentError, match="must be orthonormal within"):
        segcast.Volume(sample_data(), direction=[[1, 0, 0], [0, 2, 0], [0, 0, 1]])
    with pytest.raises(ValueError, match="3 x 3"):
        segcast.Volume(sample_data(), direction=[1, 0, 0, 1])
    with pytest.raises(segcast.InvalidArgumentError, match="origin"):
        segcast.Volume(sample_data(), origin=(0, np.inf, 0))
    # Identity volumes are what they were: no orientation, the same image.
    plain = segcast.Volume(sample_data())
    assert plain.origin == (0.0, 0.0, 0.0) and (plain.direction == np.eye(3)).all()
    np.testing.assert_array_equal(anterior(plain), anterior(
        segcast.Volume(sample_data(), origin=(0, 0, 0), direction=np.eye(3))))


def restored(data, perm, flips, spacing=(1.0, 1.1, 1.3)):
    """The (z, y, x) data re-stored so that new index axis c runs along old
    index axis perm[c], reversed where flips[c], with the affine that puts
    every voxel back where it was: the same object in the world."""
    xyz = data.T
    new = xyz.transpose(perm)
    for c in range(3):
        if flips[c]:
            new = np.flip(new, axis=c)
    a = np.zeros((4, 4))
    a[3, 3] = 1
    for c in range(3):
        old = perm[c]
        a[old, c] = -spacing[old] if flips[c] else spacing[old]
        if flips[c]:
            a[old, 3] = (xyz.shape[old] - 1) * spacing[old]
    return np.ascontiguousarray(new.T), a


@pytest.mark.parametrize("perm,flips", [((0, 1, 2), (1, 0, 0)), ((2, 1, 0), (0, 0, 0)),
                                        ((1, 2, 0), (0, 1, 1)), ((0, 2, 1), (1, 1, 1))])
def test_permuted_storage_renders_the_same(perm, flips):
    data = sample_data()
    want = anterior(segcast.Volume(data, spacing=(1.0, 1.1, 1.3)))
    stored, a = restored(data, perm, flips)
    got = anterior(segcast.Volume(stored, affine=a))
    check_close(got, want)
    # Read as if it were not re-stored, it is another picture.
    assert np.abs(anterior(segcast.Volume(stored)) - want).max() > 0.1


# --- Oblique: against the NumPy reference --------------------------------------

@pytest.mark.parametrize("projection", ["orthographic", "perspective"])
def test_oblique_30_degrees_matches_numpy_reference(projection):
    data = sample_data()
    d = rotation((1, 0, 0), 30) @ rotation((0, 0, 1), 30)
    a = affine_of(d, (1.0, 1.1, 1.3), (10.0, -20.0, 5.0))
    vol = segcast.Volume(data, affine=a)
    if projection == "orthographic":
        cam = segcast.Camera.looking(vol, "-y", "+z")
        origins, dirs = ref.camera_rays(cam.eye, cam.center, cam.up, 44, 36,
                                        view_height=cam.param)
    else:
        eye = np.array(vol.center) + (30.0, 40.0, 20.0)
        cam = segcast.Camera.perspective(eye, vol.center, (0, 0, 1), 40.0)
        origins, dirs = ref.camera_rays(eye, vol.center, (0, 0, 1), 44, 36, fov=40.0)
    got, _ = segcast.render(vol, TF, cam, 44, 36, method="trc", step=0.5, isa="scalar",
                            early_stop=1.0)  # the reference does not terminate
    want = ref.render_trc(data, a, TF, origins, dirs, step=0.5)
    # Measured: 3e-8, the float32 rounding of the output.
    check_close(got, want, tol=1e-6)
    # The reference sees the direction: without it, another picture.
    unrotated = ref.render_trc(data, affine_of(np.eye(3), (1.0, 1.1, 1.3), (10.0, -20.0, 5.0)),
                               TF, origins, dirs, step=0.5)
    assert np.abs(unrotated - want).max() > 0.1


# --- from_nibabel ---------------------------------------------------------------

class FakeImage:
    """What from_nibabel reads of a nibabel image: .affine, .dataobj."""

    def __init__(self, xyz, affine):
        self.dataobj = xyz
        self.affine = affine


class FakeFdataImage:
    def __init__(self, xyz, affine):
        self._xyz = xyz
        self.affine = affine

    def get_fdata(self, dtype=np.float64):
        return np.asarray(self._xyz, dtype=dtype, order="F")


def ras_and_las():
    """The test data as a RAS image and as the same object stored LAS
    (x reversed, as the mricron templates are): both (xyz, affine)."""
    data = sample_data()
    xyz = np.asfortranarray(data.T)
    ras = affine_of(np.eye(3), (1.0, 1.1, 1.3), (-11.5, -10.45, -11.05))
    las = ras.copy()
    las[0, 0] = -1.0
    las[0, 3] = 11.5
    return (xyz, ras), (np.asfortranarray(xyz[::-1]), las)


def test_from_nibabel_duck_typed():
    (xyz, ras), (xyz_las, las) = ras_and_las()
    vol = segcast.Volume.from_nibabel(FakeImage(xyz, ras), copy=False)
    assert vol.dims == xyz.shape and vol.borrowed
    want = anterior(segcast.Volume(sample_data(), spacing=(1.0, 1.1, 1.3)))
    np.testing.assert_array_equal(anterior(vol), want)
    check_close(anterior(segcast.Volume.from_nibabel(FakeImage(xyz_las, las))), want)
    fdata = segcast.Volume.from_nibabel(FakeFdataImage(xyz_las, las))
    assert fdata.dtype == np.float32
    check_close(anterior(fdata), want)
    # nt = 1 is dropped; other 4-D images are refused; non-images too.
    vol4 = segcast.Volume.from_nibabel(FakeImage(xyz[..., None], ras))
    np.testing.assert_array_equal(anterior(vol4), want)
    with pytest.raises(ValueError, match="3 spatial axes"):
        segcast.Volume.from_nibabel(FakeImage(np.stack([xyz, xyz], axis=-1), ras))
    with pytest.raises(TypeError, match="affine"):
        segcast.Volume.from_nibabel(xyz)


def test_anterior_view_puts_subject_right_on_image_left():
    # In RAS +x is the subject's right, so a blob at i < 6 (x = -11.5 + i,
    # the subject's left) shows in the right half of the anterior view,
    # stored RAS or LAS alike.
    (_, ras), (_, las) = ras_and_las()
    xyz = np.zeros((24, 20, 18), np.uint8, order="F")
    xyz[:6, 5:15, 5:13] = 200
    for img in (FakeImage(xyz, ras), FakeImage(np.asfortranarray(xyz[::-1]), las)):
        alpha = anterior(segcast.Volume.from_nibabel(img))[..., 3]
        cols = alpha.sum(axis=0)
        assert cols[20:].sum() > 1.0 and cols[:20].sum() == 0.0


def nibabel_files(tmp_path):
    """The same object written by nibabel in four orientations: RAS, LAS,
    LPS and a sagittal permutation (index axes y, z, x)."""
    nibabel = pytest.importorskip("nibabel")
    data = sample_data()
    paths = []
    for name, perm, flips in (("ras", (0, 1, 2), (0, 0, 0)), ("las", (0, 1, 2), (1, 0, 0)),
                              ("lps", (0, 1, 2), (1, 1, 0)), ("sag", (1, 2, 0), (0, 1, 0))):
        stored, a = restored(data, perm, flips)
        path = str(tmp_path / ("%s.nii.gz" % name))
        nibabel.Nifti1Image(np.asfortranarray(stored.T), a).to_filename(path)
        paths.append(path)
    return nibabel, paths


def test_from_nibabel_files_in_four_orientations(tmp_path):
    nibabel, paths = nibabel_files(tmp_path)
    want = anterior(segcast.Volume(sample_data(), spacing=(1.0, 1.1, 1.3)))
    for path in paths:
        img = nibabel.load(path)
        vol = segcast.Volume.from_nibabel(img, copy=False)
        assert vol.borrowed, path
        check_close(anterior(vol), want)
    # The calls of the issue no longer swap x and z in silence.
    img = nibabel.load(paths[0])
    with pytest.raises(ValueError, match='axes="xyz"'):
        segcast.Volume(img.dataobj)
    with pytest.raises(ValueError, match='axes="xyz"'):
        segcast.Volume(img.get_fdata(), copy=True)


@pytest.mark.skipif(not os.path.exists(CH2), reason="ch2.nii.gz (mricron-data) is missing")
def test_ch2_renders_as_before():
    # ch2 is RAS with a translation: from_nibabel places it in the world,
    # and the named camera sees exactly what the index-space volume of
    # segcast 0.1 showed (the camera moves with the volume).
    nibabel = pytest.importorskip("nibabel")
    img = nibabel.load(CH2)
    placed = segcast.Volume.from_nibabel(img, copy=False)
    before = segcast.Volume(np.asarray(img.dataobj).T, spacing=img.header.get_zooms()[:3])
    assert placed.origin == (-90.0, -125.0, -71.0)
    a, b = anterior(placed, size=64, step=1.0), anterior(before, size=64, step=1.0)
    check_close(a, b, tol=1e-6)


# --- from_nrrd --------------------------------------------------------------------

def test_from_nrrd_lps_and_spaceless(tmp_path):
    nrrd = pytest.importorskip("nrrd")
    data = sample_data()
    want = anterior(segcast.Volume(data, spacing=(1.0, 1.1, 1.3)))
    # The LAS-stored object in LPS coordinates (as ITK writes it): RAS
    # (x, y, z) is LPS (-x, -y, z).
    stored, a = restored(data, (0, 1, 2), (1, 0, 0))
    header = {"space": "left-posterior-superior",
              "space directions": (np.diag([-1, -1, 1.0]) @ a[:3, :3]).T,
              "space origin": np.diag([-1, -1, 1.0]) @ a[:3, 3],
              "kinds": ["domain"] * 3}
    path = str(tmp_path / "lps.nrrd")
    nrrd.write(path, np.asfortranarray(stored.T), header)
    for order in ("F", "C"):
        d, h = nrrd.read(path, index_order=order)
        check_close(anterior(segcast.Volume.from_nrrd(d, h, index_order=order)), want)
    # Read as if LPS were RAS: the picture turns by 180 degrees.
    d, h = nrrd.read(path)
    h["space"] = "right-anterior-superior"
    assert np.abs(anterior(segcast.Volume.from_nrrd(d, h)) - want).max() > 0.1
    # No space: spacings, a negative one running the axis backwards (the
    # x-reversed voxels then lie where the RAS ones do, shifted by 23).
    spaceless = {"spacings": [-1.0, 1.1, 1.3]}
    vol = segcast.Volume.from_nrrd(np.asfortranarray(stored.T), spaceless)
    assert (np.diag(vol.direction) == (-1, 1, 1)).all() and vol.spacing[0] == 1.0
    check_close(anterior(vol), want)


def test_from_nrrd_axes_that_are_not_spatial(tmp_path):
    data = sample_data()
    xyz = np.asfortranarray(data.T)
    dirs = np.vstack([np.full(3, np.nan), np.diag([1.0, 1.1, 1.3])])
    one = {"space": "RAS", "space directions": dirs, "kinds": ["none", "domain", "domain",
                                                                "domain"]}
    vol = segcast.Volume.from_nrrd(xyz[None], one)
    assert vol.dims == xyz.shape
    np.testing.assert_array_equal(anterior(vol), anterior(segcast.Volume(data, spacing=(
        1.0, 1.1, 1.3))))
    rgb = np.zeros((3,) + xyz.shape, np.uint8)
    with pytest.raises(ValueError, match="3 spatial axes"):
        segcast.Volume.from_nrrd(rgb, dict(one, kinds=["RGB-color", "domain", "domain",
                                                       "domain"]))
    with pytest.raises(ValueError, match="3 spatial axes"):
        segcast.Volume.from_nrrd(np.zeros((3, 4, 5), np.uint8),
                                 {"kinds": ["RGB-color", "domain", "domain"]})
    with pytest.raises(ValueError, match="not a NRRD space"):
        segcast.Volume.from_nrrd(xyz, {"space": "up-down", "space directions": np.eye(3)})
    with pytest.raises(ValueError, match="index_order"):
        segcast.Volume.from_nrrd(xyz, {}, index_order="A")
