"""segcast render's shading, blend, back-to-front and clipping options
(issue 16's names): they reach the library (the statistics say so and the
image changes), and bad values are refused with a one-line usage error."""
import json
import subprocess

import pytest

from conftest import ROOT

CLI = str(ROOT / "build" / "segcast")
BASE = ["render", "--phantom", "shepp-logan", "--phantom-size", "32", "--size", "24x24",
        "--format", "nrrd", "--stats"]


def render(tmp_path, *args):
    out = tmp_path / "out.nrrd"
    p = subprocess.run([CLI] + BASE + ["-o", str(out)] + list(args), capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stderr.strip().splitlines()[-1]), out.read_bytes()


def test_options_reach_the_library(tmp_path):
    plain, image = render(tmp_path)
    assert plain["shade"] is False and plain["blend"] == "composite"
    assert plain["gradient_samples"] == 0
    shaded, lit = render(tmp_path, "--shade", "--ambient", "0.2", "--diffuse", "0.6",
                         "--specular", "0.5", "--specular-power", "20", "--light", "1,-1,0")
    # The SIMD renderers shade too: the same renderer as unshaded.
    assert shaded["shade"] is True and shaded["isa"] == plain["isa"]
    assert shaded["gradient_samples"] > 0 and lit != image
    same, ambient_only = render(tmp_path, "--shade", "--ambient", "1", "--diffuse", "0",
                                "--specular", "0", "--isa", "scalar")
    _, scalar = render(tmp_path, "--isa", "scalar")
    assert ambient_only == scalar
    mip, projected = render(tmp_path, "--blend", "mip")
    assert mip["blend"] == "mip" and mip["skipped_samples"] == 0 and projected != image
    btf, _ = render(tmp_path, "--back-to-front", "--method", "trc")
    assert btf["back_to_front"] is True and btf["terminated_rays"] == 0
    clipped, _ = render(tmp_path, "--clip", "15.5,15.5,15.5,0,1,0", "--clip",
                        "15.5,15.5,15.5,1,0,0", "--blend", "mip")
    assert clipped["clip_planes"] == 2 and 0 < clipped["samples"] < mip["samples"]
    _, _ = render(tmp_path, "--gradient-opacity")


@pytest.mark.parametrize("args, message", [
    (["--blend", "max"], "--blend"),
    (["--clip", "1,2,3"], "--clip"),
    (["--clip", "1,2,3,0,0,0"], "normal"),
    (["--clip", "0,0,0,1,0,0"] * 7, "at most 6"),
    (["--light", "0,0,0"], "--light"),
    (["--ambient", "-1"], "--ambient"),
    (["--specular-power", "x"], "--specular-power"),
    (["--shade", "--blend", "mip"], "--shade"),
    (["--back-to-front", "--blend", "average"], "--back-to-front"),
])
def test_bad_values_are_usage_errors(tmp_path, args, message):
    out = tmp_path / "bad.png"
    p = subprocess.run([CLI] + BASE + ["-o", str(out)] + args, capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 2, p.stderr
    assert message in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert not out.exists()
