"""segcast render --tolerance (issue 15's name): E or 8bit reaches the
library, --stats reports what the tolerance mode chose, 0 is TRC at
--step, and bad values are refused with a one-line usage error."""
import json
import subprocess

from conftest import ROOT

CLI = str(ROOT / "build" / "segcast")
BASE = ["render", "--phantom", "marschner-lobb", "--phantom-size", "32", "--size", "24x24",
        "--format", "nrrd", "--stats"]


def run(tmp_path, *args):
    out = tmp_path / "out.nrrd"
    return subprocess.run([CLI] + BASE + ["-o", str(out)] + list(args), capture_output=True,
                          text=True, timeout=120), out


def render(tmp_path, *args):
    p, out = run(tmp_path, *args)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stderr.strip().splitlines()[-1]), out.read_bytes()


def test_tolerance_reaches_the_library(tmp_path):
    plain, _ = render(tmp_path)
    assert plain["tolerance"] == -1 and plain["brick_segments"] == 0
    assert plain["estimated_error"] == 0 and plain["step"] == 0.5
    tol, _ = render(tmp_path, "--tolerance", "8bit")
    assert abs(tol["tolerance"] - 1 / 510) < 1e-12 and tol["isa"] == plain["isa"]
    scalar, _ = render(tmp_path, "--tolerance", "8bit", "--isa", "scalar")
    assert scalar["isa"] == "scalar" and scalar["coarse_segments"] > 0
    assert tol["step"] == 0.0625 and 0 < tol["termination"] <= 1 / 510
    assert tol["coarse_segments"] > 0 and tol["estimated_error"] > 0
    loose, _ = render(tmp_path, "--tolerance", "0.05")
    assert loose["samples"] < tol["samples"]
    zero, image = render(tmp_path, "--tolerance", "0", "--step", "0.7", "--method", "src")
    trc, want = render(tmp_path, "--method", "trc", "--step", "0.7", "--early-stop", "1")
    assert zero["step"] == 0.7 and image == want


def test_bad_tolerances_are_refused(tmp_path):
    for bad in ("-1", "x", "nan", "7bit", "inf"):
        p, out = run(tmp_path, "--tolerance", bad)
        assert p.returncode == 2, (bad, p.stderr)
        assert "--tolerance" in p.stderr and len(p.stderr.strip().splitlines()) <= 2, p.stderr
        assert not out.exists()
    p, out = run(tmp_path, "--tolerance", "0.01", "--shade")
    assert p.returncode != 0 and "tolerance" in p.stderr, p.stderr
    assert not out.exists()
