"""The man pages: no groff (or mandoc) warnings, every option of every
subcommand's --help in segcast(1), and segcast(3)'s example compiles,
links the static library and runs."""
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from conftest import ROOT, run

MAN = ROOT / "man"
PAGES = ["segcast.1", "segcast.3", "segcast_volume.3", "segcast_tf.3",
         "segcast_camera.3", "segcast_render.3", "segcast_segment_weight.3"]


@pytest.mark.parametrize("page", PAGES)
def test_groff_clean(page):
    if not shutil.which("groff"):
        pytest.skip("groff not installed")
    p = subprocess.run(["groff", "-ww", "-z", "-man", str(MAN / page)],
                       capture_output=True, text=True)
    assert p.returncode == 0 and p.stderr == "", p.stderr


@pytest.mark.parametrize("page", PAGES)
def test_mandoc_lint(page):
    if not shutil.which("mandoc"):
        pytest.skip("mandoc not installed")
    p = subprocess.run(["mandoc", "-T", "lint", str(MAN / page)],
                       capture_output=True, text=True)
    assert p.stdout == "" and p.stderr == "", p.stdout + p.stderr


def man_text(page):
    """The page's source with the common escapes undone."""
    s = (MAN / page).read_text()
    return s.replace("\\-", "-").replace("\\e", "\\").replace("\\(dq", '"')


@pytest.mark.parametrize("cmd", ["render", "info", "phantom", "tf"])
def test_every_option_documented(segcast, cmd):
    text = man_text("segcast.1")
    help_text = run([cmd, "--help"], check=0).stdout.decode()
    options = set(re.findall(r"(?<![\w-])(--?[a-zA-Z][\w-]*)", help_text))
    assert options
    missing = [o for o in sorted(options) if not re.search(
        r"(?<![\w-])" + re.escape(o) + r"(?![\w-])", text)]
    assert not missing, missing


def test_every_page_linked():
    text = "".join(man_text(p) for p in PAGES)
    for p in PAGES:
        name, sec = p.rsplit(".", 1)
        assert ".BR %s (%s)" % (name, sec) in text or name == "segcast", p


def test_example_compiles_and_runs(segcast, tmp_path):
    lib = ROOT / "build" / "libsegcast.a"
    if not lib.exists():
        pytest.fail("build/libsegcast.a is missing: run make lib")
    text = man_text("segcast.3")
    m = re.search(r'\.\\" example-begin\n(.*?)\.\\" example-end', text, re.S)
    assert m, "no example in segcast.3"
    src = tmp_path / "example.c"
    src.write_text(m.group(1))
    exe = tmp_path / "example"
    p = subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
                        "-I", str(ROOT / "include"), str(src), str(lib), "-o", str(exe),
                        "-lm", "-lpthread", "-ldl"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    out = tmp_path / "out.ppm"
    p = subprocess.run([str(exe), str(out)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert "samples" in p.stdout
    data = out.read_bytes()
    assert data.startswith(b"P6\n128 128\n255\n")
    pixels = data[len(b"P6\n128 128\n255\n"):]
    assert len(pixels) == 3 * 128 * 128 and max(pixels) > 0
