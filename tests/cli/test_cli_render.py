"""`segcast render`: pipes, output formats, statistics, cameras, transfer
functions, turntables.  Images are read back with the zlib PNG reader of
conftest.py."""
import json
import os
import pty
import subprocess

import pytest

from conftest import BIN, files_in, read_nrrd_image, read_png, run

PH = ["--phantom", "shepp-logan", "--phantom-size", "48", "--size", "40x32"]


def png(args):
    p = run(["render"] + PH + list(args) + ["-o", "-"], check=0)
    return read_png(p.stdout)


def alpha_pixels(image):
    w, h, depth, ch, rows = image
    assert ch == 4
    return sum(1 for r in rows for x in range(w) if r[4 * x + 3] > 0)


def test_phantom_through_a_pipe(segcast, tmp_path):
    out = tmp_path / "out.png"
    gen = subprocess.Popen([str(BIN), "phantom", "shepp-logan", "48"],
                           stdout=subprocess.PIPE)
    p = subprocess.run([str(BIN), "render", "-", "-o", str(out), "--size", "40x32"],
                       stdin=gen.stdout, stderr=subprocess.PIPE, timeout=60)
    gen.stdout.close()
    assert gen.wait() == 0
    assert p.returncode == 0, p.stderr
    assert p.stderr == b""
    img = read_png(out.read_bytes())
    assert img[:4] == (40, 32, 8, 4)
    # The pipe and the built-in phantom give the same image (same TF: the
    # pipe carries no name, so give the phantom's preset).
    same = run(["render", "-", "-o", "-", "--size", "40x32", "--tf", "shepp-logan"],
               input=run(["phantom", "shepp-logan", "48"], check=0).stdout, check=0)
    assert read_png(same.stdout) == png([])
    assert files_in(tmp_path) == ["out.png"]


def test_image_has_content(segcast):
    w, h, depth, ch, rows = png([])
    assert rows[0][3] == 0 and rows[-1][-1] == 0, "corners are background"
    assert 0 < alpha_pixels((w, h, depth, ch, rows)) < w * h


def test_formats(segcast, tmp_path):
    base = run(["render"] + PH + ["--method", "trc", "-o", "-"], check=0).stdout
    w, h, _, _, rgba8 = read_png(base)
    _, _, d16, c16, rgba16 = read_png(run(["render"] + PH + ["--method", "trc", "--format",
                                          "png16", "-o", "-"], check=0).stdout)
    assert (d16, c16) == (16, 4)
    _, _, d3, c3, rgb = read_png(run(["render"] + PH + ["--method", "trc", "--format",
                                      "rgb", "-o", "-"], check=0).stdout)
    assert (d3, c3) == (8, 3)
    out = tmp_path / "img.nrrd"
    run(["render"] + PH + ["--method", "trc", "-o", out], check=0)
    fields, f = read_nrrd_image(out.read_bytes())
    assert fields["sizes"] == "4 40 32" and len(f) == 4 * w * h
    seen = 0
    for y in range(h):
        for x in range(w):
            r, g, b, a = f[4 * (y * w + x):4 * (y * w + x) + 4]
            assert 0 <= a <= 1 and r <= a + 1e-6
            # 8-bit RGBA is straight alpha: rgb / a.
            assert rgba8[y][4 * x + 3] == round(a * 255)
            assert abs(rgba16[y][4 * x + 3] - a * 65535) <= 1
            # RGB is the premultiplied colour (over the transparent background).
            assert abs(rgb[y][3 * x] - r * 255) <= 0.51
            if a > 0.05:
                seen += 1
                assert abs(rgba8[y][4 * x] - r / a * 255) <= 0.51 + 0.5 / a
                assert abs(rgba16[y][4 * x] - r / a * 65535) <= 1 + 128 / a
    assert seen > 10


def test_extension_picks_format(segcast, tmp_path):
    run(["render"] + PH + ["-o", tmp_path / "a.nrrd"], check=0)
    assert (tmp_path / "a.nrrd").read_bytes().startswith(b"NRRD0004\n")
    run(["render"] + PH + ["-o", tmp_path / "b"], check=0)
    assert (tmp_path / "b").read_bytes().startswith(b"\x89PNG")
    run(["render"] + PH + ["-o", tmp_path / "c.nrrd", "--format", "png"], check=0)
    assert (tmp_path / "c.nrrd").read_bytes().startswith(b"\x89PNG")
    assert sorted(files_in(tmp_path)) == ["a.nrrd", "b", "c.nrrd"]


def stats(args):
    p = run(["render"] + PH + list(args) + ["--stats", "-o", "-"], check=0)
    lines = p.stderr.decode().splitlines()
    assert len(lines) == 1, lines
    return json.loads(lines[0])


KEYS = ["render_ms", "samples", "tf_lookups", "composites", "method", "backend",
        "threads", "setup_ms", "rays", "gradient_samples", "skipped_samples",
        "terminated_rays", "isa", "device", "width", "height", "step", "S", "M", "n"]


def test_stats(segcast):
    s = stats(["--method", "trc", "--threads", "1", "--step", "0.75"])
    for k in KEYS:
        assert k in s, k
    assert s["method"] == "trc" and s["backend"] == "cpu" and s["threads"] == 1
    assert (s["width"], s["height"], s["rays"]) == (40, 32, 40 * 32)
    assert s["step"] == 0.75
    assert s["tf_lookups"] == s["composites"] > 0
    s2 = stats(["--method", "src", "-S", "5", "-M", "4", "-n", "7", "-G", "2"])
    assert (s2["method"], s2["S"], s2["M"], s2["n"]) == ("src", 5, 4, 7)
    assert s2["gradient_samples"] > 0
    assert stats(["--method", "src-fixed"])["method"] == "src-fixed"
    assert stats(["--no-skip", "--method", "trc"])["skipped_samples"] == 0
    assert stats(["--isa", "scalar"])["isa"] == "scalar"
    assert stats(["--early-stop", "0.5"])["terminated_rays"] > 0


def test_threads_do_not_change_the_image(segcast):
    assert png(["--threads", "1"]) == png(["--threads", "2"])


def test_no_skip_is_exact_for_trc(segcast):
    assert png(["--method", "trc", "--no-skip"]) == png(["--method", "trc"])


def test_camera_options(segcast):
    ref = png([])
    assert png(["--azimuth", "0", "--look", "-y", "--up", "+z"]) == ref
    # Azimuth 90 about +z turns the -y view into the +x one; elevation 90
    # looks down -z with up -y.
    a, b = png(["--azimuth", "90"]), png(["--look", "+x"])
    assert alpha_pixels(a) == pytest.approx(alpha_pixels(b), rel=0.03)
    a, b = png(["--elevation", "90"]), png(["--look", "-z", "--up", "-y"])
    assert alpha_pixels(a) == pytest.approx(alpha_pixels(b), rel=0.03)
    assert png(["--look", "+z", "--up", "+y"]) != ref
    assert alpha_pixels(png(["--zoom", "2"])) > 1.5 * alpha_pixels(ref)
    assert alpha_pixels(png(["--view-height", "200"])) < alpha_pixels(ref)
    persp = png(["--perspective", "--fov", "40"])
    assert persp != ref and alpha_pixels(persp) > 0


def test_background(segcast):
    w, h, _, _, rows = png(["--background", "1,0,0,1"])
    assert rows[0][:4] == [255, 0, 0, 255]
    _, _, _, _, rgb = read_png(run(["render"] + PH + ["--background", "0,0.5,0,1",
                                   "--format", "rgb", "-o", "-"], check=0).stdout)
    assert rgb[0][:3] == [0, 128, 0]


def test_tf_files(segcast, tmp_path):
    table = run(["tf", "shepp-logan"], check=0).stdout
    (tmp_path / "p.tf").write_bytes(table)
    ref = png(["--tf", "shepp-logan"])
    # The printed table, read back, gives (nearly) the preset's image.
    w, h, _, _, a = ref
    _, _, _, _, b = png(["--tf", str(tmp_path / "p.tf")])
    diff = max(abs(a[y][i] - b[y][i]) for y in range(h) for i in range(4 * w))
    assert diff <= 2
    # ParaView JSON, and --opacity from another file.
    (tmp_path / "c.json").write_text(
        '[{"Name": "x", "RGBPoints": [0, 1, 0, 0, 255, 1, 1, 0]}]')
    (tmp_path / "o.tf").write_text("# opacity only\n0 0\n60 0\n255 0.8\n")
    red = png(["--tf", str(tmp_path / "c.json"), "--opacity", str(tmp_path / "o.tf")])
    assert alpha_pixels(red) > 0
    (tmp_path / "both.json").write_text(
        '{"RGBPoints": [0, 1, 0, 0, 255, 1, 1, 0], "Points": [0, 0, 0.5, 0, 60, 0, 0.5, 0,'
        ' 255, 0.8, 0.5, 0]}')
    assert png(["--tf", str(tmp_path / "both.json")]) == red
    # --tf-domain moves a preset: a domain far above the data is transparent.
    assert alpha_pixels(png(["--tf", "mri-soft", "--tf-domain", "1000,2000"])) == 0


def test_turntable(segcast, tmp_path):
    out = tmp_path / "spin.png"
    p = run(["render"] + PH + ["--turntable", "3", "--stats", "-o", out], check=0)
    assert files_in(tmp_path) == ["spin-000.png", "spin-001.png", "spin-002.png"]
    lines = p.stderr.decode().splitlines()
    # Not a terminal: no progress bar, one stats line per frame.
    assert [json.loads(l)["frame"] for l in lines] == [0, 1, 2]
    frames = [(tmp_path / f).read_bytes() for f in files_in(tmp_path)]
    assert frames[0] == run(["render"] + PH + ["-o", "-"], check=0).stdout
    assert frames[1] == run(["render"] + PH + ["--azimuth", "120", "-o", "-"], check=0).stdout
    assert frames[0] != frames[1]
    run(["render"] + PH + ["--turntable", "2", "-o", tmp_path / "noext"], check=0)
    assert "noext-001" in files_in(tmp_path)


def test_stdout_default_png(segcast):
    p = run(["render"] + PH + ["-o", "-"], check=0)
    assert p.stdout.startswith(b"\x89PNG") and p.stderr == b""


def test_turntable_progress_on_a_terminal(segcast, tmp_path):
    """--progress on a terminal: the bar with the frame count (a render this
    short draws none by default: test_cli_output_progress.py)."""
    master, slave = pty.openpty()
    p = subprocess.run([str(BIN), "render"] + PH + ["--turntable", "2", "--progress", "-o",
                       str(tmp_path / "t.png")], stderr=slave, stdout=subprocess.PIPE,
                       timeout=60)
    os.close(slave)
    out = b""
    try:
        while True:
            chunk = os.read(master, 4096)
            if not chunk:
                break
            out += chunk
    except OSError:  # EIO once the other side is closed
        pass
    os.close(master)
    assert p.returncode == 0
    assert b"2/2" in out and b"[" in out
    assert files_in(tmp_path) == ["t-000.png", "t-001.png"]
