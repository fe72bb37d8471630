"""segcast-bench (tools/bench, `make bench`) and `segcast demo` on small
images (fast).

The figures themselves are machine-dependent and not tested; what is tested
is that the table and the JSON hold every key, that the errors against the
reference are consistent (PSNR = 20 log10(1/RMSE), 0 <= RMSE <= max error),
that the reference is TRC at step 1/16 (benching exactly that gives an exact
match), that the cache is used and changes nothing, and that the sampling
microbenchmark takes exactly TRC's lattice points.
"""
import json
import math
import os
import struct
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
# $SEGCAST_BIN (a sanitizer build) as in conftest.py; segcast-bench beside it.
SEGCAST = os.environ.get("SEGCAST_BIN", os.path.join(ROOT, "build", "segcast"))
BENCH = os.path.join(os.path.dirname(SEGCAST), "segcast-bench")
SCENE = "marschner-lobb-128"  # a 128^3 phantom: generated in milliseconds

pytestmark = pytest.mark.skipif(not os.access(SEGCAST, os.X_OK) or not os.access(BENCH, os.X_OK),
                                reason="build/segcast or build/segcast-bench is not built "
                                       "(make cli bench-bin)")

RESULT_KEYS = {
    "scene", "width", "height", "method", "parameters", "backend", "isa", "device", "threads",
    "repeat", "median_ms", "min_ms", "max_ms", "call_median_ms", "setup_ms", "load_ms",
    "msamples_per_s", "rays", "samples", "tf_lookups", "composites", "skipped_samples",
    "terminated_rays", "psnr", "rmse", "max_error", "reference",
}


def run(*args, cwd=None):
    """`segcast-bench ARGS` for "bench", else `segcast ARGS`."""
    cmd = [BENCH, *args[1:]] if args and args[0] == "bench" else [SEGCAST, *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=120)


def bench(tmp_path, *args):
    out = tmp_path / "bench.json"
    p = run("bench", "--scene", SCENE, "--size", "48x40", "--repeat", "1", "--threads", "2",
            "--cache-dir", str(tmp_path / "cache"), "--json", str(out), *args)
    assert p.returncode == 0, p.stderr
    with open(out) as f:
        doc = json.load(f)
    return p, doc["results"]


@pytest.fixture(scope="module")
def four_methods(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bench")
    p, results = bench(tmp, "--method", "trc,src,src-fixed,sample")
    return tmp, p, results


def test_json_keys_and_table(four_methods):
    _, p, results = four_methods
    assert [r["method"] for r in results] == ["trc", "src", "src-fixed", "sample"]
    for r in results:
        assert RESULT_KEYS <= set(r), RESULT_KEYS - set(r)
        assert r["scene"] == SCENE and (r["width"], r["height"]) == (48, 40)
        assert r["backend"] == "cpu" and r["isa"] in ("scalar", "sse2", "avx2", "avx512")
        assert r["threads"] >= 1 and r["repeat"] == 1
        assert r["parameters"]["step"] == 0.5
        assert 0 < r["min_ms"] <= r["median_ms"] <= r["max_ms"]
        assert r["rays"] == 48 * 40 and r["samples"] > 0
        assert r["msamples_per_s"] == pytest.approx(r["samples"] / (r["median_ms"] * 1e3), rel=1e-3)
        # One markdown row per result.
        assert f"| {SCENE} | 48x40 | {r['method']} |" in p.stdout
    src = results[1]
    assert src["parameters"]["S"] == 3 and src["parameters"]["M"] == 3
    assert results[2]["parameters"]["n"] == 3
    assert p.stdout.startswith("| scene |")


def test_errors_are_sane(four_methods):
    _, _, results = four_methods
    for r in results[:3]:
        assert 0 < r["rmse"] <= r["max_error"] <= 1, r
        assert r["psnr"] == pytest.approx(20 * math.log10(1 / r["rmse"]), abs=1e-3)
        assert r["psnr"] > 15, r  # the same scene, not some other image
        assert r["reference"]["method"] == "trc" and r["reference"]["step"] == 0.0625
        assert os.path.exists(r["reference"]["file"])
    trc, src, fixed = results[:3]
    # Work counters: TRC classifies and composites each sample; SRC and
    # fixed SRC fewer, and SRC (S = 3, M = 3) at most a third fewer.
    assert trc["tf_lookups"] == trc["composites"] == trc["samples"]
    assert trc["samples"] / 3 <= src["composites"] <= src["samples"]
    assert fixed["samples"] < trc["samples"]
    sample = results[3]
    assert sample["psnr"] is None and sample["tf_lookups"] == 0 and sample["composites"] == 0


def test_sampling_takes_trcs_lattice(four_methods):
    _, _, results = four_methods
    trc, sample = results[0], results[3]
    # Without termination TRC visits every lattice point once: sampled or skipped.
    if trc["terminated_rays"] == 0:
        assert sample["samples"] == trc["samples"] + trc["skipped_samples"]
    else:
        assert sample["samples"] >= trc["samples"]


def test_reference_is_trc_at_one_sixteenth_and_cached(four_methods):
    tmp, _, first = four_methods
    assert first[0]["reference"]["cached"] is False
    p, again = bench(tmp, "--method", "trc", "--step", "0.0625", "--isa", "scalar",
                     "--early-stop", "1")
    r = again[0]
    assert r["reference"]["cached"] is True
    assert "from the cache" in p.stderr
    # The reference is exactly this render: the scalar oracle, exact mode.
    assert r["rmse"] == 0 and r["max_error"] == 0 and r["psnr"] is None
    p, third = bench(tmp, "--method", "trc")
    assert third[0]["rmse"] == pytest.approx(first[0]["rmse"], rel=1e-6)


def test_early_stop_rows(tmp_path):
    # One row per early_stop; the default is 1 - 2^-9 and stops rays, the
    # exact mode takes every sample and is as close to the reference.
    _, rows = bench(tmp_path, "--method", "trc", "--early-stop", "default,1", "--no-cache")
    assert [r["parameters"]["early_stop"] for r in rows] == [1 - 2 ** -9, 1.0]
    fast, exact = rows
    assert fast["terminated_rays"] > 0 and fast["samples"] < exact["samples"]
    assert fast["max_error"] <= exact["max_error"] + 2 ** -9
    assert fast["ns_per_ray"] > 0


def test_saved_images(tmp_path):
    bench(tmp_path, "--method", "trc", "--save-images", str(tmp_path / "img"), "--no-cache")
    names = sorted(os.listdir(tmp_path / "img"))
    assert f"{SCENE}-reference.png" in names
    assert any(n.startswith(f"{SCENE}-trc-") for n in names)


def usage_fails(*args):
    p = run(*args)
    assert p.returncode == 2, (args, p.returncode, p.stderr)
    lines = p.stderr.strip().splitlines()
    program = "segcast-bench" if args[0] == "bench" else "segcast"
    assert len(lines) == 1 and lines[0].startswith(program + ": "), p.stderr
    assert "(see %s" % program in lines[0], lines[0]


def test_usage_errors():
    usage_fails("bench", "--scene", "no-such-scene")
    usage_fails("bench", "--method", "fast")
    usage_fails("bench", "--isa", "mmx")
    usage_fails("bench", "--size", "0x10")
    usage_fails("bench", "--repeat")
    usage_fails("bench", "--frobnicate")
    usage_fails("bench", "--early-stop", "1.5")
    usage_fails("bench", "--early-stop", "default,")
    usage_fails("bench", "--threads", "257")
    usage_fails("bench", "-S", "-1")
    usage_fails("bench", "--no-skip=1")
    usage_fails("bench", "--all", "--scene", SCENE)
    usage_fails("bench", "--backend", "opencl", "--against-cpu")
    usage_fails("bench", "ch2-anterior")
    usage_fails("bench", "--blend", "sum")
    usage_fails("bench", "--ambient", "-0.1")
    usage_fails("bench", "--specular-power", "x")
    usage_fails("bench", "--shade=1")
    usage_fails("bench", "--shade", "--blend", "mip")
    usage_fails("bench", "--back-to-front", "--blend", "average")
    usage_fails("demo", "--size", "12")
    usage_fails("demo", "--scene", "no-such-scene")


def test_options_set_the_render(tmp_path):
    """The table-driven options reach the settings: -S, -M, -n, --step and
    --no-skip show in the JSON and in the work counters."""
    _, rows = bench(tmp_path, "--method", "src,src-fixed", "-S", "1.5", "-M", "5", "-n", "4",
                    "--step", "1", "--no-skip", "--no-reference")
    src, fixed = rows
    assert src["parameters"] == {"step": 1, "S": 1.5, "M": 5, "early_stop": 1 - 2 ** -9,
                                 "empty_space_skipping": False, "shade": False,
                                 "blend": "composite", "back_to_front": False}
    assert fixed["parameters"]["n"] == 4
    assert src["skipped_samples"] == 0 and fixed["skipped_samples"] == 0
    _, (skipping,) = bench(tmp_path, "--method", "src-fixed", "-n", "4", "--step", "1",
                           "--no-reference")
    assert skipping["skipped_samples"] > 0


def test_the_user_tool_has_no_bench():
    p = subprocess.run([SEGCAST, "bench", "--help"], capture_output=True, text=True)
    assert p.returncode == 2 and "unknown command" in p.stderr, p.stderr
    p = subprocess.run([SEGCAST, "--help"], capture_output=True, text=True)
    assert "bench" not in p.stdout


def test_help_and_list():
    p = run("bench", "--help")
    assert p.returncode == 0 and p.stdout.startswith("usage: segcast-bench ")
    # Every option `segcast bench` had, in the help.
    for opt in ("--scene", "--all", "--method", "-S", "-M", "-n", "--step", "--early-stop",
                "--backend", "--isa", "--threads", "--repeat", "--size", "--no-skip", "--json",
                "--save-images", "--cache-dir", "--no-cache", "--no-reference",
                "--against-cpu", "--list", "--shade", "--ambient", "--diffuse", "--specular",
                "--specular-power", "--blend", "--back-to-front", "--shading"):
        assert "\n  %s " % opt in p.stdout, opt
    p = run("demo", "--help")
    assert p.returncode == 0 and "usage: segcast demo" in p.stdout
    names = ("ch2-anterior", "ch2better-anterior", "shepp-logan-256", "marschner-lobb-128",
             "noise-256")
    for name in names:  # demo's help lists the scenes it takes
        assert "\n  %s " % name in p.stdout, name
    p = run("bench", "--list")
    assert p.returncode == 0
    for name in names + ("default",):
        assert name in p.stdout


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


def test_demo(tmp_path):
    out = tmp_path / "demo.png"
    p = run("demo", "--scene", SCENE, "--size", "40x32", "--repeat", "1",
            "--cache-dir", str(tmp_path / "cache"), "-o", str(out))
    assert p.returncode == 0, p.stderr
    assert png_size(out) == (80, 32)  # TRC and SRC side by side
    for text in ("TRC", "SRC S=3 M=3", "SRC against TRC:", "TRC against the reference:",
                 "SRC against the reference:", "PSNR"):
        assert text in p.stdout, p.stdout
    assert "reference TRC step 1/16 computed" in p.stdout
    p = run("demo", "--scene", SCENE, "--size", "40x32", "--repeat", "1",
            "--cache-dir", str(tmp_path / "cache"), "-o", str(out))
    assert "reference TRC step 1/16 from the cache" in p.stdout, p.stdout
    p = run("demo", "--scene", SCENE, "--size", "40x32", "--repeat", "1", "--no-reference",
            "-o", str(out))
    assert p.returncode == 0 and "against the reference" not in p.stdout


def png_pixels(path):
    """The decompressed, unfiltered-as-stored IDAT bytes: equal images from
    one writer give equal bytes."""
    import zlib
    with open(path, "rb") as f:
        data = f.read()
    pos, idat, ihdr = 8, b"", None
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            ihdr = body
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    return ihdr, zlib.decompress(idat)


def test_scene_is_the_cli_render(tmp_path):
    """scenes.c documents that `segcast render --look -y --up +z
    --view-height H` renders the very same scene."""
    bench(tmp_path, "--method", "trc", "--no-reference", "--save-images", str(tmp_path))
    bench_png = next(tmp_path.glob(f"{SCENE}-trc-*.png"))
    out = tmp_path / "render.png"
    # marschner-lobb-128: the cube's face (127 voxels) plus 10 %.
    p = run("render", "--phantom", "marschner-lobb", "--phantom-size", "128", "--method", "trc",
            "--step", "0.5", "--look", "-y", "--up", "+z", "--view-height", repr(1.1 * 127),
            "--size", "48x40", "--background", "0,0,0,1", "--threads", "2", "-o", str(out))
    assert p.returncode == 0, p.stderr
    assert png_pixels(out) == png_pixels(bench_png)


def test_sampling_takes_trcs_lattice_on_an_oriented_volume(tmp_path):
    # ch2-anterior's NRRD is LPS, so its volume is not in the identity frame:
    # the microbenchmark must move the camera into the local frame as
    # segcast_render does, or it samples other rays.
    out = tmp_path / "b.json"
    p = run("bench", "--scene", "ch2-anterior", "--size", "48x40", "--repeat", "1",
            "--method", "trc,sample", "--early-stop", "1", "--no-reference",
            "--json", str(out))
    if "not installed" in p.stderr:
        pytest.skip("ch2-anterior's data is not installed")
    assert p.returncode == 0, p.stderr
    with open(out) as f:
        trc, sample = json.load(f)["results"]
    assert trc["terminated_rays"] == 0
    assert sample["samples"] == trc["samples"] + trc["skipped_samples"]


def bench_image(tmp_path, name, *args):
    """One TRC row of segcast-bench with ARGS, its JSON result and its image
    (the PNG it saves)."""
    d = tmp_path / name
    _, (row,) = bench(d, "--method", "trc", "--save-images", str(d), "--no-cache", *args)
    return row, png_pixels(next(d.glob(f"{SCENE}-trc-*.png")))


def render_image(tmp_path, name, *args):
    """`segcast render` of the bench scene (see test_scene_is_the_cli_render) with ARGS."""
    out = tmp_path / f"{name}.png"
    p = run("render", "--phantom", "marschner-lobb", "--phantom-size", "128", "--method", "trc",
            "--step", "0.5", "--look", "-y", "--up", "+z", "--view-height", repr(1.1 * 127),
            "--size", "48x40", "--background", "0,0,0,1", "--threads", "2", "-o", str(out),
            *args)
    assert p.returncode == 0, p.stderr
    return png_pixels(out)


SHADE_ARGS = ("--shade", "--ambient", "0.25", "--diffuse", "0.5", "--specular", "0.4",
              "--specular-power", "20")


def test_shading_options_reach_the_render(tmp_path):
    """--shade and its coefficients are segcast render's: the same image as
    `segcast render` with the same flags, in the JSON and the table, with
    gradient samples counted, and no error columns (the reference is unshaded)."""
    plain, plain_img = bench_image(tmp_path, "plain")
    shaded, shaded_img = bench_image(tmp_path, "shaded", *SHADE_ARGS)
    assert shaded_img == render_image(tmp_path, "shaded", *SHADE_ARGS)
    assert shaded_img != plain_img
    p = shaded["parameters"]
    assert p["shade"] is True and plain["parameters"]["shade"] is False
    assert (p["ambient"], p["diffuse"], p["specular"], p["specular_power"]) == (0.25, 0.5, 0.4, 20)
    assert "ambient" not in plain["parameters"]
    assert shaded["gradient_samples"] > 0 and plain["gradient_samples"] == 0
    assert shaded["psnr"] is None and shaded["reference"] is None
    assert plain["psnr"] is not None
    proc, _ = bench(tmp_path, "--method", "trc", "--no-cache", *SHADE_ARGS)
    assert " shaded 0.25/0.5/0.4/20 |" in proc.stdout, proc.stdout
    # Ambient 1, no diffuse or specular: the unshaded image.
    _, flat_img = bench_image(tmp_path, "flat", "--shade", "--ambient", "1", "--diffuse", "0",
                              "--specular", "0")
    assert flat_img == plain_img


def test_blend_and_back_to_front_reach_the_render(tmp_path):
    mip, mip_img = bench_image(tmp_path, "mip", "--blend", "mip")
    assert mip["parameters"]["blend"] == "mip" and mip["psnr"] is None
    assert mip_img == render_image(tmp_path, "mip", "--blend", "mip")
    noskip, noskip_img = bench_image(tmp_path, "mip-noskip", "--blend", "mip", "--no-skip")
    assert noskip_img == mip_img and noskip["skipped_samples"] == 0
    minip, minip_img = bench_image(tmp_path, "minip", "--blend", "minip")
    assert minip["parameters"]["blend"] == "minip" and minip_img != mip_img
    btf, btf_img = bench_image(tmp_path, "btf", "--back-to-front", "--early-stop", "1")
    assert btf["parameters"]["back_to_front"] is True and btf["terminated_rays"] == 0
    assert btf_img == render_image(tmp_path, "btf", "--back-to-front", "--early-stop", "1")
    # Back to front keeps the reference (the same image within float rounding).
    ftb, _ = bench_image(tmp_path, "ftb", "--early-stop", "1")
    assert btf["psnr"] is not None and ftb["psnr"] is not None
    assert abs(btf["psnr"] - ftb["psnr"]) < 0.01 and abs(btf["max_error"] - ftb["max_error"]) < 1e-4


def test_shading_off_on_in_one_run(tmp_path):
    """--shading off,on: each method unshaded and shaded in one run (their
    frames alternate round by round, which make bench's shading line pairs
    through round_ms), the same images and errors as separate runs."""
    d = tmp_path / "both"
    _, rows = bench(d, "--method", "trc,src", "--shading", "off,on", "--repeat", "3",
                    "--save-images", str(d), "--no-cache", *SHADE_ARGS[1:])
    assert [(r["method"], r["parameters"]["shade"]) for r in rows] == \
        [("trc", False), ("trc", True), ("src", False), ("src", True)]
    for r in rows:
        assert len(r["round_ms"]) == 3 and all(t > 0 for t in r["round_ms"])
        assert sorted(r["round_ms"])[1] == pytest.approx(r["median_ms"], abs=1e-3)
        shaded = r["parameters"]["shade"]
        assert (r["gradient_samples"] > 0) == shaded
        assert (r["psnr"] is None) == shaded and (r["reference"] is None) == shaded
    plain, plain_img = bench_image(tmp_path, "plain")
    shaded, shaded_img = bench_image(tmp_path, "shaded", *SHADE_ARGS)
    assert png_pixels(d / f"{SCENE}-trc-{rows[0]['isa']}.png") == plain_img
    assert png_pixels(d / f"{SCENE}-trc-{rows[1]['isa']}-shaded.png") == shaded_img
    assert rows[0]["psnr"] == plain["psnr"]
    usage_fails("bench", "--shading", "off,maybe")
    usage_fails("bench", "--shading", "on", "--blend", "mip")
