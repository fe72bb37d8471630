"""tools/gpu-bench.sh without a GPU: on a machine with no NVIDIA GPU it runs
up to the point where it looks for one and says so in one line (exit 3);
with PoCL standing in for the GPU (--device) it runs end to end on a small
scene and writes its tables; the report flags a GPU image far from the
CPU's; `segcast-bench --against-cpu` gives the errors it reports."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
B = os.environ.get("B", "build")
SCRIPT = ROOT / "tools" / "gpu-bench.sh"
REPORT = ROOT / "tools" / "gpu-bench-report.py"
SEGCAST = ROOT / B / "segcast"
BENCH = ROOT / B / "segcast-bench"

pytestmark = pytest.mark.skipif(not SEGCAST.exists(), reason="%s is not built" % SEGCAST)


def has_nvidia_gpu():
    try:
        return subprocess.run(["nvidia-smi", "-L"], stdout=subprocess.PIPE,
                              stderr=subprocess.DEVNULL, timeout=60).returncode == 0
    except OSError:
        return False


def opencl_devices():
    out = subprocess.run([str(SEGCAST), "info"], stdout=subprocess.PIPE,
                         timeout=60).stdout.decode()
    return [l.split(": ", 1)[1] for l in out.splitlines() if l.startswith("opencl device ")]


def gpu_bench(tmp_path, *args, env=None):
    e = dict(os.environ, B=B, **(env or {}))
    e.pop("OUT", None)
    return subprocess.run(["sh", str(SCRIPT), "--no-install", "--out", str(tmp_path), *args],
                          cwd=str(tmp_path), env=e, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, timeout=600)


@pytest.mark.skipif(has_nvidia_gpu(), reason="an NVIDIA GPU is here: the bench would run")
def test_without_a_gpu_it_stops_with_one_line(tmp_path):
    p = gpu_bench(tmp_path)
    lines = (p.stdout + p.stderr).decode().splitlines()
    assert p.returncode == 3, lines
    assert len(lines) == 1, lines
    assert lines[0].startswith("gpu-bench: no NVIDIA GPU usable through OpenCL: segcast info "
                               "lists "), lines
    # It got that far: built (make), searched the driver, asked segcast.
    log = (tmp_path / "gpu-bench.log").read_text()
    assert "make -j" in log and "segcast info" in log.replace(str(SEGCAST), "segcast")


def test_usage_errors():
    p = subprocess.run(["sh", str(SCRIPT), "--repeat", "0"], stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, timeout=60)
    assert p.returncode == 2
    assert p.stderr.decode().startswith("gpu-bench: --repeat 0: an integer in 1..64")


def pocl_device():
    names = [n for n in opencl_devices() if "Portable Computing Language" in n]
    if not names:
        pytest.skip("no PoCL device to stand in for the GPU")
    return "Portable Computing Language"


@pytest.mark.parametrize("fp32", [False, True])
def test_end_to_end_with_pocl_standing_in(tmp_path, fp32):
    env = ({"SEGCAST_OPENCL_FP32": "1", "SEGCAST_OPENCL_FP64": ""} if fp32
           else {"SEGCAST_OPENCL_FP32": "", "SEGCAST_OPENCL_FP64": "1"})
    p = gpu_bench(tmp_path, "--device", pocl_device(), "--scenes", "marschner-lobb-128",
                  "--size", "40x32", "--repeat", "1", env=env)
    out = p.stdout.decode()
    assert p.returncode in (0, 4), (out, p.stderr.decode())
    doc = json.loads((tmp_path / "gpu-bench.json").read_text())
    rows = doc["rows"]
    help_text = subprocess.run([str(SEGCAST), "render", "--help"],
                               stdout=subprocess.PIPE).stdout.decode()
    methods = [r["method"] for r in rows]
    assert methods and all(m in help_text for m in methods)
    assert {"trc", "src", "src-fixed"} <= set(methods)
    for r in rows:
        assert r["scene"] == "marschner-lobb-128" and (r["width"], r["height"]) == (40, 32)
        assert r["gpu_fps"] > 0 and r["cpu_fps"] > 0 and r["cpu_isa"]
        if not fp32:
            # Doubles on the device: the scalar path's image, bit for bit.
            assert r["exact"] and r["psnr_vs_cpu"] is None and r["samples_match_cpu"]
        else:
            assert not r["exact"] and r["psnr_vs_cpu"] > 40
        assert r["accurate"] == (r["exact"] or r["psnr_vs_cpu"] >= doc["min_psnr_db"])
    assert p.returncode == (0 if all(r["accurate"] for r in rows) else 4)
    md = (tmp_path / "gpu-bench.md").read_text()
    assert md in out and md.count("\n| marschner-lobb-128 | 40x32 |") == len(rows)
    assert "not measured" in doc["goal"]  # the goal is ch2-anterior TRC at 512x512


def bench_doc(opencl_rmse):
    row = {"scene": "ch2-anterior", "width": 512, "height": 512, "method": "trc",
           "parameters": {"step": 0.5}, "device": "cpu", "repeat": 5, "median_ms": 100.0,
           "min_ms": 90.0, "max_ms": 110.0, "setup_ms": 1.0, "samples": 10,
           "composites": 10, "isa": "avx2", "threads": 16, "psnr": None, "rmse": None,
           "max_error": None, "backend": "cpu"}
    gpu = dict(row, backend="opencl", device="NVIDIA CUDA: NVIDIA H100", isa=None,
               threads=None, median_ms=4.0, min_ms=3.9, max_ms=4.2, rmse=opencl_rmse,
               max_error=opencl_rmse * 3, psnr=None if opencl_rmse == 0 else 40.0)
    return {"segcast_version": "0.1.0", "timing": "t", "errors_against": "cpu",
            "results": [row, gpu]}


@pytest.mark.parametrize("rmse,rc", [(0.0, 0), (0.01, 4)])
def test_report_flags_a_gpu_image_far_from_the_cpu(tmp_path, rmse, rc):
    (tmp_path / "bench.json").write_text(json.dumps(bench_doc(rmse)))
    p = subprocess.run([sys.executable, str(REPORT), str(tmp_path / "bench.json"),
                        str(tmp_path)], stdout=subprocess.PIPE, timeout=60)
    assert p.returncode == rc
    doc = json.loads((tmp_path / "gpu-bench.json").read_text())
    (r,) = doc["rows"]
    assert r["gpu_fps"] == 250.0 and r["gpu_over_cpu"] == 25.0
    assert r["accurate"] == (rc == 0) and r["exact"] == (rmse == 0)
    assert doc["goal"] == "ch2-anterior trc > 200 fps: 250.0 fps, met"
    assert ("| NO |" in p.stdout.decode()) == (rc == 4)


def test_bench_against_cpu_needs_the_cpu():
    p = subprocess.run([str(BENCH), "--backend", "opencl", "--against-cpu"],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=60)
    assert p.returncode == 2
    assert "--against-cpu: needs cpu among --backend" in p.stderr.decode()


def test_bench_against_cpu_compares_other_isas_with_the_first(tmp_path):
    out = tmp_path / "b.json"
    p = subprocess.run([str(BENCH), "--scene", "marschner-lobb-128", "--size",
                        "24x20", "--repeat", "1", "--method", "trc,src", "--isa", "scalar,auto",
                        "--against-cpu", "--json", str(out)],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=120)
    assert p.returncode == 0, p.stderr.decode()
    doc = json.loads(out.read_text())
    assert doc["errors_against"] == "cpu"
    res = doc["results"]
    assert [r["isa"] for r in res][:2] == ["scalar", "scalar"]
    # The first ISA is the baseline (no error); the float32 SIMD paths agree
    # with it within the 1e-5 per channel that segcast.h states.
    assert all(r["rmse"] is None for r in res[:2])
    assert all(r["max_error"] is not None and r["max_error"] <= 1e-5 for r in res[2:])
    assert len(res) == 4
    assert all(r["reference"] is None for r in res)
