"""segcast.render: equal to the C tool's render of the same scene, the GIL
released while it runs, deterministic across threads."""
import math
import os
import subprocess
import threading
import time

import numpy as np
import pytest

import segcast

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
CLI = os.path.join(ROOT, "build", "segcast")
AXES = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0),
        "+z": (0, 0, 1), "-z": (0, 0, -1)}


def read_nrrd(path):
    """A float32 raw NRRD as written by `segcast render --format nrrd`:
    sizes 4 W H -> an (H, W, 4) array."""
    with open(path, "rb") as f:
        data = f.read()
    header, _, body = data.partition(b"\n\n")
    fields = dict(line.split(": ", 1) for line in header.decode().splitlines()[1:]
                  if ": " in line and not line.startswith("#"))
    assert fields["type"] == "float" and fields["encoding"] == "raw", fields
    c, w, h = map(int, fields["sizes"].split())
    dtype = np.dtype("<f4" if fields.get("endian", "little") == "little" else ">f4")
    return np.frombuffer(body, dtype, count=c * w * h).reshape(h, w, c).astype(np.float32)


def cli_camera(volume, look="-y", up="+z", perspective=False, fov=30.0, zoom=1.0):
    """The camera `segcast render` makes (tools/segcast/render.c): centred,
    the eye one box diagonal away (orthographic, view height the diagonal /
    zoom) or where that view height spans fov at the centre (perspective)."""
    center = np.array(volume.center)
    extent = (np.array(volume.dims) - 1) * np.array(volume.spacing)
    diag = math.sqrt(float(np.sum(extent * extent)))
    height = diag / zoom
    d = np.array(AXES[look], float)
    dist = height / 2 / math.tan(fov * math.pi / 360) if perspective else diag
    eye = center - dist * d
    if perspective:
        return segcast.Camera.perspective(eye, center, AXES[up], fov)
    return segcast.Camera.orthographic(eye, center, AXES[up], height)


def run_cli(tmp_path, args):
    out = tmp_path / "cli.nrrd"
    proc = subprocess.run([CLI, "render", "--phantom", "shepp-logan", "--phantom-size", "64",
                           "--format", "nrrd", "-o", str(out)] + args,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return read_nrrd(out)


SCENES = [
    # (CLI options, Python keywords, camera keywords)
    (["--method", "src", "--size", "48x40"], dict(method="src"), {}),
    (["--method", "trc", "--step", "0.25", "--size", "40x40", "--look", "+x", "--up", "-z"],
     dict(method="trc", step=0.25), dict(look="+x", up="-z")),
    (["--method", "src-fixed", "-n", "4", "--size", "32x48", "--perspective", "--fov", "40",
      "--no-skip"], dict(method="src-fixed", n=4, skip=False), dict(perspective=True, fov=40.0)),
    (["--method", "src", "-S", "5", "-M", "4", "--representative", "mean", "-G", "2",
      "--early-stop", "0.9", "--size", "40x32", "--threads", "1", "--isa", "scalar"],
     dict(method="src", S=5, M=4, representative="mean", G=2.0, early_stop=0.9, threads=1,
          isa="scalar"), {}),
]


@pytest.mark.skipif(not os.access(CLI, os.X_OK), reason="build/segcast is not built")
@pytest.mark.parametrize("cli_args,kw,cam_kw", SCENES)
def test_render_equals_the_cli(tmp_path, cli_args, kw, cam_kw):
    vol = segcast.Volume(segcast.phantom("shepp-logan", 64))
    tf = segcast.TransferFunction.preset("shepp-logan")
    w, h = map(int, cli_args[cli_args.index("--size") + 1].split("x"))
    image, stats = segcast.render(vol, tf, cli_camera(vol, **cam_kw), w, h, **kw)
    assert image.shape == (h, w, 4) and image.dtype == np.float32
    assert stats["rays"] == w * h and image[..., 3].max() > 0.1
    want = run_cli(tmp_path, cli_args + ["--tf", "shepp-logan"])
    np.testing.assert_array_equal(image, want)


@pytest.mark.skipif(not os.access(CLI, os.X_OK), reason="build/segcast is not built")
@pytest.mark.parametrize("dtype", ["uint8", "int16", "float32"])
def test_render_of_a_raw_file_equals_the_cli(tmp_path, dtype):
    # Not a cube, not isotropic: the (z, y, x) array and its x-fastest raw
    # file, with dims (nx, ny, nz) = shape[::-1], are the same volume.
    data = segcast.phantom("shepp-logan", 64)[8:48, 4:54, :].astype(dtype) * 2
    assert data.shape == (40, 50, 64)
    raw = tmp_path / "vol.raw"
    data.tofile(raw)
    vol = segcast.Volume(data, spacing=(1.0, 0.75, 1.5))
    opacity = [(20, 0.0), (60, 0.3), (200, 0.6)]
    color = [(0, (1.0, 0.5, 0.2)), (200, (0.3, 0.6, 1.0))]
    tf = segcast.TransferFunction.from_points(opacity, color, domain=(0, 255), size=4096)
    # The same points in the CLI's text format ("v a" and "v r g b" lines),
    # which it samples at 4096 entries (tools/segcast/tfload.c).
    tf_file = tmp_path / "tf.txt"
    tf_file.write_text("".join("%r %r\n" % p for p in opacity) +
                       "".join("%r %r %r %r\n" % ((v,) + rgb) for v, rgb in color))
    cam = cli_camera(vol, look="+x", up="+z")
    image, _ = segcast.render(vol, tf, cam, 40, 36, method="src", step=0.5)
    out = tmp_path / "cli.nrrd"
    proc = subprocess.run([CLI, "render", str(raw), "--dims", "64,50,40", "--type", dtype,
                           "--spacing", "1,0.75,1.5", "--look", "+x", "--up", "+z",
                           "--tf", str(tf_file), "--tf-domain", "0,255", "--size", "40x36",
                           "--format", "nrrd", "-o", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    np.testing.assert_array_equal(image, read_nrrd(out))
    assert image[..., 3].max() > 0.1


@pytest.mark.skipif(not os.access(CLI, os.X_OK), reason="build/segcast is not built")
def test_render_equals_the_cli_with_background(tmp_path):
    vol = segcast.Volume(segcast.phantom("shepp-logan", 64))
    tf = segcast.TransferFunction.preset("mri-soft")
    # The CLI takes a straight colour; render() a premultiplied one.
    image, _ = segcast.render(vol, tf, cli_camera(vol), 32, 32,
                              background=(0.1, 0.2, 0.3, 0.5))
    want = run_cli(tmp_path, ["--size", "32x32", "--tf", "mri-soft",
                              "--background", "0.2,0.4,0.6,0.5"])
    np.testing.assert_allclose(image, want, rtol=0, atol=1e-6)
    assert image[0, 0, 3] == pytest.approx(0.5)


def test_looking_camera_is_the_cli_camera():
    vol = segcast.Volume(segcast.phantom("noise", 20), spacing=(1.0, 0.5, 2.0))
    tf = segcast.TransferFunction.preset("noise")
    a, _ = segcast.render(vol, tf, segcast.Camera.looking(vol, "-y", "+z"), 24, 24)
    b, _ = segcast.render(vol, tf, cli_camera(vol), 24, 24)
    np.testing.assert_allclose(a, b, atol=1e-5)


def test_threads_and_tiles_give_the_same_bits():
    vol = segcast.Volume(segcast.phantom("marschner-lobb", 32))
    tf = segcast.TransferFunction.preset("marschner-lobb")
    cam = segcast.Camera.looking(vol, "-z", "+y")
    one, s1 = segcast.render(vol, tf, cam, 50, 45, threads=1)
    two, s2 = segcast.render(vol, tf, cam, 50, 45, threads=2, tile_size=7)
    np.testing.assert_array_equal(one, two)
    assert s1["threads"] == 1 and s2["threads"] == 2
    for key in ("rays", "samples", "tf_lookups", "composites", "skipped_samples"):
        assert s1[key] == s2[key], key
    # Skipping is exact for TRC.
    a, _ = segcast.render(vol, tf, cam, 30, 30, method="trc", skip=True)
    b, sb = segcast.render(vol, tf, cam, 30, 30, method="trc", skip=False)
    np.testing.assert_array_equal(a, b)
    assert sb["skipped_samples"] == 0


def test_regions_composite_to_the_whole():
    # segcast.h: sub-boxes sharing a face, rendered with a zero background
    # and composited front to back with `over`, give the TRC image.
    vol = segcast.Volume(segcast.phantom("shepp-logan", 24))
    tf = segcast.TransferFunction.preset("shepp-logan")
    cam = segcast.Camera.looking(vol, "-y", "+z")   # the eye is at +y
    # Exactly so in the exact mode (early_stop 1) on the double-precision
    # scalar path; tests/c/test_render.c bounds the float SIMD paths.
    exact = dict(method="trc", early_stop=1.0, isa="scalar")
    whole, _ = segcast.render(vol, tf, cam, 32, 32, **exact)
    front, _ = segcast.render(vol, tf, cam, 32, 32, region=((0, 10, 0), (23, 23, 23)), **exact)
    back, _ = segcast.render(vol, tf, cam, 32, 32, region=((0, 0, 0), (23, 10, 23)), **exact)
    over = front + (1 - front[..., 3:]) * back
    np.testing.assert_allclose(over, whole, atol=2e-6)


def test_gil_is_released_while_rendering():
    """cffi releases the GIL around each C call: the main thread keeps
    running Python code during the whole render in another thread.  With
    the GIL held it could not run at all for the length of the C call."""
    vol = segcast.Volume(segcast.phantom("noise", 96))
    tf = segcast.TransferFunction.preset("noise")
    cam = segcast.Camera.looking(vol)
    result = {}

    def worker():
        t0 = time.perf_counter()
        # The scalar path, so the render stays long enough to measure.
        result["image"], result["stats"] = segcast.render(vol, tf, cam, 160, 160, method="trc",
                                                          step=0.25, threads=1, skip=False,
                                                          isa="scalar")
        result["span"] = (t0, time.perf_counter())

    th = threading.Thread(target=worker)
    ticks = []
    th.start()
    while th.is_alive():
        ticks.append(time.perf_counter())
    th.join()
    t0, t1 = result["span"]
    render_s = result["stats"]["render_ms"] / 1000.0
    assert render_s > 0.05, "the render is too short to tell"
    inside = [t for t in ticks if t0 <= t <= t1]
    gaps = np.diff([t0] + inside + [t1])
    # Held GIL: one gap as long as the C call.  Released: the main thread
    # only waits for its turn now and then (sys.getswitchinterval()).
    assert gaps.max() < 0.5 * render_s, (gaps.max(), render_s)


def test_parallel_renders_in_threads_match():
    vol = segcast.Volume(segcast.phantom("shepp-logan", 32))
    tf = segcast.TransferFunction.preset("shepp-logan")
    cam = segcast.Camera.looking(vol)
    want, _ = segcast.render(vol, tf, cam, 40, 40, threads=1)
    images = [None] * 4

    def worker(i):
        images[i], _ = segcast.render(vol, tf, cam, 40, 40, threads=1)
    threads = [threading.Thread(target=worker, args=(i,)) for i in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for image in images:
        np.testing.assert_array_equal(image, want)


def test_isa_and_backend_keywords():
    vol = segcast.Volume(segcast.phantom("shepp-logan", 32))
    tf = segcast.TransferFunction.preset("shepp-logan")
    cam = segcast.Camera.looking(vol)
    want, stats = segcast.render(vol, tf, cam, 40, 40, isa="scalar")
    assert stats["isa"] == "scalar" and stats["backend"] == "cpu"
    for isa in ("sse2", "avx2", "avx512"):
        if segcast.isa_supported(isa):
            image, stats = segcast.render(vol, tf, cam, 40, 40, isa=isa)
            assert stats["isa"] == isa
            np.testing.assert_allclose(image, want, atol=1e-5)


def test_opencl_backend_keywords():
    vol = segcast.Volume(segcast.phantom("shepp-logan", 32))
    tf = segcast.TransferFunction.preset("shepp-logan")
    cam = segcast.Camera.looking(vol)
    want, _ = segcast.render(vol, tf, cam, 40, 40, isa="scalar")
    devices = segcast.opencl_devices()
    if not devices:
        pytest.skip("no OpenCL device")
    for device in ("0", devices[0].split(":")[-1].strip()[:6]):
        image, stats = segcast.render(vol, tf, cam, 40, 40, backend="opencl", device=device)
        assert stats["backend"] == "opencl" and stats["device"] == devices[0]
        np.testing.assert_allclose(image, want, atol=1e-4)
