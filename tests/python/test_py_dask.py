"""segcast.dask: chunks of a dask array rendered as bricks and composited
in visibility order equal the render of the whole volume (TRC and fixed
SRC), for
orthographic and perspective cameras, oblique and axis-aligned, the eye
outside and inside the volume, an oriented volume, uneven chunks and a
last chunk of one voxel; on the default scheduler and on a
dask.distributed cluster."""
import numpy as np
import pytest

import segcast

da = pytest.importorskip("dask.array")
sd = pytest.importorskip("segcast.dask")

N = 97  # chunks of 32 along z leave a last chunk of one voxel
CHUNKS = (32, 40, 28)
W, H = 96, 84
D = np.array([[0.8, -0.6, 0.0], [0.6, 0.8, 0.0], [0.0, 0.0, 1.0]])
PLACE = dict(spacing=(1.0, 0.9, 1.2), origin=(3.3, -7.1, 12.0), direction=D)


@pytest.fixture(scope="module")
def scene():
    vox = segcast.phantom("shepp-logan", N)
    tf = segcast.TransferFunction.preset("shepp-logan")
    vol = segcast.Volume(vox, **PLACE)
    c = np.array(vol.center)
    cams = {
        "orthographic oblique": segcast.Camera.orthographic(c + (-150, 110, 90), c, (0, 0, 1), 150),
        "orthographic axis": segcast.Camera.looking(vol, "-y", "+z"),
        "perspective outside": segcast.Camera.perspective(c + (-120, 90, 60), c, (0, 0, 1), 50),
        "perspective inside": segcast.Camera.perspective(c + (5, -8, 3), c + (40, 20, -10),
                                                         (0, 0, 1), 80),
    }
    return vox, tf, vol, cams


@pytest.mark.parametrize("camera", ["orthographic oblique", "orthographic axis",
                                    "perspective outside", "perspective inside"])
def test_trc_equals_whole_volume(scene, camera):
    vox, tf, vol, cams = scene
    cam = cams[camera]
    want, _ = segcast.render(vol, tf, cam, W, H, method="trc", early_stop=1.0, isa="scalar")
    got, stats = sd.render(da.from_array(vox, chunks=CHUNKS), tf, cam, W, H, method="trc",
                           isa="scalar", **PLACE)
    assert want.max() > 0.3  # the volume is in view
    assert np.abs(got - want).max() <= 1e-5
    # 4 x 3 x 4 chunks, the last z chunk (one voxel) has no samples of its own.
    assert stats["chunks"] == 48 and stats["bricks"] <= 36
    assert stats["samples"] > 0


@pytest.mark.parametrize("camera", ["orthographic oblique", "orthographic axis",
                                    "perspective outside", "perspective inside"])
@pytest.mark.parametrize("n, step", [(3, 0.5), (6, 0.8)])
def test_fixed_src_equals_whole_volume(scene, camera, n, step):
    """Fixed SRC's segments lie on the lattice and a chunk's first segment
    takes the whole render's representative, which the widened overlap
    holds: the whole render within float rounding (segments that started
    at each chunk's entry differed by up to 0.3)."""
    vox, tf, vol, cams = scene
    cam = cams[camera]
    opts = dict(method="src-fixed", n=n, step=step, isa="scalar")
    want, _ = segcast.render(vol, tf, cam, W, H, early_stop=1.0, **opts)
    got, stats = sd.render(da.from_array(vox, chunks=CHUNKS), tf, cam, W, H, **opts, **PLACE)
    assert want.max() > 0.3
    assert np.abs(got - want).max() <= 1e-5
    assert stats["bricks"] > 20


def test_fixed_src_reach():
    """The voxels read beyond each face: ceil((n - 1) dt |d_a| / spacing_a),
    one more where that is a whole number; the bound |d_a| <= 1 for
    perspective; nothing for other methods."""
    spacing, direction = (1.0, 2.0, 0.5), np.eye(3)
    ortho = segcast.Camera.orthographic((0, 0, -10), (0, 0, 0), (0, 1, 0), 10)
    persp = segcast.Camera.perspective((0, 0, -10), (0, 0, 0), (0, 1, 0), 40)
    # dt = 0.5 * 0.5; along z: e = 2 * 0.25 / 0.5 = 1 (whole: 2).
    assert sd._fixed_reach(spacing, direction, ortho, {"method": "src-fixed"}) == (0, 0, 2)
    assert sd._fixed_reach(spacing, direction, persp, {"method": "src-fixed", "n": 5}) == (2, 1, 3)
    assert sd._fixed_reach(spacing, direction, persp, {"method": "trc"}) == (0, 0, 0)


def test_simd_bricks_within_the_simd_bound(scene):
    """With the default (SIMD, float32) renderer the bricks stay within the
    SIMD paths' own bound against the scalar oracle (segcast.h,
    "Numerics": 1e-5 + n 2^-23 for rays of n samples)."""
    vox, tf, vol, cams = scene
    samples = 2 * np.linalg.norm(np.array(vol.dims) * vol.spacing)  # step 0.5
    for cam in cams.values():
        oracle, _ = segcast.render(vol, tf, cam, W, H, method="trc", early_stop=1.0,
                                   isa="scalar")
        got, _ = sd.render(da.from_array(vox, chunks=CHUNKS), tf, cam, W, H, method="trc",
                           **PLACE)
        assert np.abs(got - oracle).max() <= 1e-5 + samples * 2.0 ** -23
        # Fixed SRC: each brick's SIMD samples are the oracle's within the
        # same position bound, through W(alpha, n) (measured 3e-6 here).
        oracle, _ = segcast.render(vol, tf, cam, W, H, method="src-fixed", early_stop=1.0,
                                   isa="scalar")
        got, _ = sd.render(da.from_array(vox, chunks=CHUNKS), tf, cam, W, H,
                           method="src-fixed", **PLACE)
        assert np.abs(got - oracle).max() <= 1e-5 + samples * 2.0 ** -23


def test_background_and_axes(scene):
    vox, tf, vol, cams = scene
    cam = cams["orthographic oblique"]
    bg = (0.1, 0.2, 0.3, 1.0)
    want, _ = segcast.render(vol, tf, cam, W, H, method="trc", background=bg, early_stop=1.0,
                             isa="scalar")
    # The same voxels indexed (x, y, z), as nibabel gives them.
    xyz = da.from_array(np.ascontiguousarray(vox.transpose(2, 1, 0)), chunks=(30, 33, 50))
    got, _ = sd.render(xyz, tf, cam, W, H, method="trc", background=bg, axes="xyz",
                       isa="scalar", **PLACE)
    assert np.abs(got - want).max() <= 1e-5


def test_footprints_bound_the_bytes(scene):
    """Each brick sends only its screen footprint: far less than a full
    image per brick, and never a pixel it touches left out."""
    vox, tf, vol, cams = scene
    cam = cams["orthographic oblique"]
    _, stats = sd.render(da.from_array(vox, chunks=CHUNKS), tf, cam, W, H, method="trc", **PLACE)
    assert stats["partial_bytes"] < 0.5 * stats["bricks"] * W * H * 16
    # The overlap: slabs of two voxels past the upper faces (of a brick of
    # 32 x 40 x 28 at most 2 / 28 + 2 / 40 + 2 / 32 of its voxels more), and
    # fixed SRC's reach on both sides on top of that.
    assert 0 < stats["overlap_bytes"] < 0.25 * vox.nbytes
    _, fixed = sd.render(da.from_array(vox, chunks=CHUNKS), tf, cam, W, H, method="src-fixed",
                         **PLACE)
    assert fixed["overlap_bytes"] > 1.5 * stats["overlap_bytes"]


def test_order_matters(scene):
    """The reduction keeps the visibility order: compositing the same
    bricks back to front is visibly wrong (so the test above can fail)."""
    vox, tf, vol, cams = scene
    cam = cams["perspective outside"]
    want, _ = segcast.render(vol, tf, cam, W, H, method="trc", early_stop=1.0, isa="scalar")
    spacing, origin, direction = sd._placement(PLACE["spacing"], PLACE["origin"],
                                               PLACE["direction"], None)
    bricks = sd._plan(vox.shape, da.from_array(vox, chunks=CHUNKS).chunks, spacing, origin,
                      direction, cam, W, H, False)
    parts = [sd._render_brick((vox[b["slices"]].shape, [((slice(None),) * 3, vox[b["slices"]],
                                                         (slice(None),) * 3)]), sd._tf_spec(tf), sd._camera_spec(cam), W, H,
                              spacing, b["origin"], direction, b["region"], b["footprint"],
                              {"method": "trc", "threads": 1, "early_stop": 1.0,
                               "isa": "scalar"}) for b in bricks]
    full = (0, 0, W, H)
    assert np.abs(sd.composite_over(parts, full).rgba - want).max() <= 1e-5
    assert np.abs(sd.composite_over(parts[::-1], full).rgba - want).max() > 1e-2


def test_composite_over_matches_numpy():
    """segcast_composite_over is d + (1 - d_a) * p in float32, clipped to
    the destination box: the same bits as numpy."""
    rng = np.random.default_rng(7)
    parts = []
    for x, y, w, h in ((0, 0, 5, 4), (3, 2, 6, 5), (-0, 6, 2, 2), (7, 1, 4, 3)):
        a = rng.random((h, w, 1), np.float32)
        rgb = rng.random((h, w, 3), np.float32) * a
        parts.append(sd.Partial(x, y, np.concatenate([rgb, a], axis=2)))
    got = sd.composite_over(parts, (1, 1, 9, 7)).rgba
    want = np.zeros((7, 9, 4), np.float32)
    for p in parts:
        h, w = p.rgba.shape[:2]
        for yy in range(h):
            for xx in range(w):
                fx, fy = p.x + xx - 1, p.y + yy - 1
                if 0 <= fx < 9 and 0 <= fy < 7:
                    d = want[fy, fx]
                    want[fy, fx] = d + (np.float32(1) - d[3]) * p.rgba[yy, xx]
    assert np.array_equal(got, want)


def test_arguments(scene):
    vox, tf, vol, cams = scene
    cam = cams["orthographic axis"]
    arr = da.from_array(vox, chunks=CHUNKS)
    with pytest.raises(TypeError, match="dask array"):
        sd.render(vox, tf, cam, W, H)
    with pytest.raises(ValueError, match="early_stop"):
        sd.render(arr, tf, cam, W, H, early_stop=0.998)
    with pytest.raises(ValueError, match="axes"):
        sd.render(arr, tf, cam, W, H, axes="xyy")
    with pytest.raises(TypeError, match="unknown option"):
        sd.render(arr, tf, cam, W, H, colour="red")
    with pytest.raises(ValueError, match="method"):
        sd.render(arr, tf, cam, W, H, method="fast")


def test_distributed_cluster(scene, tmp_path):
    """On a LocalCluster of single-threaded worker processes with a memory
    limit, from a zarr store, as the README's route runs."""
    distributed = pytest.importorskip("distributed")
    zarr = pytest.importorskip("zarr")
    vox, tf, vol, cams = scene
    store = zarr.open(str(tmp_path / "v.zarr"), mode="w", shape=vox.shape, chunks=CHUNKS,
                      dtype=vox.dtype)
    store[...] = vox
    arr = da.from_zarr(str(tmp_path / "v.zarr"))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, memory_limit="512MB",
                                  processes=True, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        for name in ("orthographic oblique", "perspective inside"):
            want, _ = segcast.render(vol, tf, cams[name], W, H, method="trc", early_stop=1.0, isa="scalar")
            got, _ = sd.render(arr, tf, cams[name], W, H, method="trc", client=client,
                               isa="scalar", **PLACE)
            assert np.abs(got - want).max() <= 1e-5
