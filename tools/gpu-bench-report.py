#!/usr/bin/env python3
"""gpu-bench-report.py BENCH.JSON OUTDIR [--device NAME] [--driver TEXT]
[--cold-setup-ms MS]: the tables of tools/gpu-bench.sh.

BENCH.JSON is `segcast-bench --backend cpu,opencl --against-cpu --json`:
per scene and method a CPU row and an OpenCL row whose errors are against
that CPU image.  Writes OUTDIR/gpu-bench.json and OUTDIR/gpu-bench.md and
prints the markdown.  Exit status 4 when a GPU image is further than
MIN_PSNR from the CPU's (the float kernel's bound in the tests), else 0.
Standard library only: it runs where nothing but the driver was installed.
"""
import argparse
import json
import math
import os
import sys

MIN_PSNR = 100.0  # dB; double-precision devices are expected to match exactly
GOAL = ("ch2-anterior", "trc", 200.0)  # issue 20: > 200 fps on an H100-class GPU


def fps(ms):
    return 1000.0 / ms if ms and ms > 0 else None


def rows_of(doc):
    # The first CPU row of a scene and method (the scalar oracle, which the
    # fp64 kernels reproduce bit for bit) is what errors are measured
    # against; the fastest CPU row (the best SIMD ISA) is what the GPU's
    # speed is compared with.
    cpu, fastest, gpu = {}, {}, []
    for r in doc["results"]:
        key = (r["scene"], r["method"])
        if r["backend"] == "cpu":
            cpu.setdefault(key, r)
            if key not in fastest or r["median_ms"] < fastest[key]["median_ms"]:
                fastest[key] = r
        elif r["backend"] == "opencl":
            gpu.append(r)
    rows = []
    for g in gpu:
        c = cpu.get((g["scene"], g["method"]))
        f = fastest.get((g["scene"], g["method"]))
        exact = g["rmse"] == 0 and g["max_error"] == 0
        psnr = math.inf if exact else g["psnr"]
        rows.append({
            "scene": g["scene"], "width": g["width"], "height": g["height"],
            "method": g["method"], "parameters": g["parameters"], "device": g["device"],
            "gpu_median_ms": g["median_ms"], "gpu_min_ms": g["min_ms"],
            "gpu_max_ms": g["max_ms"], "gpu_fps": fps(g["median_ms"]),
            "gpu_setup_ms": g["setup_ms"], "repeat": g["repeat"],
            "cpu_median_ms": f["median_ms"] if f else None,
            "cpu_fps": fps(f["median_ms"]) if f else None,
            "cpu_isa": f["isa"] if f else None, "cpu_threads": f["threads"] if f else None,
            "gpu_over_cpu": (f["median_ms"] / g["median_ms"]
                             if f and g["median_ms"] > 0 else None),
            # JSON has no Infinity: an exact match is psnr null, exact true.
            "psnr_vs_cpu": None if exact else g["psnr"], "rmse_vs_cpu": g["rmse"],
            "max_error_vs_cpu": g["max_error"], "exact": exact,
            "accurate": g["rmse"] is not None and (exact or (psnr or 0) >= MIN_PSNR),
            "samples": g["samples"], "samples_match_cpu": bool(c) and
            c["samples"] == g["samples"] and c["composites"] == g["composites"],
        })
    return rows


def num(v, fmt):
    return "-" if v is None else fmt % v


def markdown(rows, meta):
    out = ["# GPU benchmark (tools/gpu-bench.sh)", "",
           "- device: %s" % meta["device"], "- driver: %s" % meta["driver"],
           "- segcast %s; timing: median (min-max) of %s renders after one warm-up, render "
           "only (no program build, no upload); CPU: same scene, method and settings"
           % (meta["segcast_version"], rows[0]["repeat"] if rows else "-"),
           "- first GPU render's setup (program build + upload): %s ms"
           % num(meta["cold_setup_ms"], "%.0f"),
           "- goal: %s" % meta["goal"], "",
           "| scene | size | method | GPU fps | GPU ms median (min-max) | CPU fps | CPU "
           "| GPU/CPU | PSNR vs CPU dB | max error | counters = CPU | accurate |",
           "|---|---|---|---:|---:|---:|---|---:|---:|---:|---|---|"]
    for r in rows:
        psnr = "inf (exact)" if r["exact"] else num(r["psnr_vs_cpu"], "%.2f")
        out.append("| %s | %dx%d | %s | %s | %.3f (%.3f-%.3f) | %s | %s x%s | %s | %s | %s | %s | %s |" % (
            r["scene"], r["width"], r["height"], r["method"], num(r["gpu_fps"], "%.1f"),
            r["gpu_median_ms"], r["gpu_min_ms"], r["gpu_max_ms"], num(r["cpu_fps"], "%.2f"),
            r["cpu_isa"] or "-", r["cpu_threads"] if r["cpu_threads"] is not None else "-",
            num(r["gpu_over_cpu"], "%.1f"), psnr, num(r["max_error_vs_cpu"], "%.2g"),
            "yes" if r["samples_match_cpu"] else "no", "yes" if r["accurate"] else "NO"))
    return "\n".join(out) + "\n"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bench_json")
    ap.add_argument("outdir")
    ap.add_argument("--device", default="")
    ap.add_argument("--driver", default="")
    ap.add_argument("--cold-setup-ms", type=float, default=None)
    a = ap.parse_args()
    with open(a.bench_json) as f:
        doc = json.load(f)
    rows = rows_of(doc)
    if not rows:
        print("gpu-bench: the bench has no OpenCL row", file=sys.stderr)
        return 1
    goal_rows = [r for r in rows if (r["scene"], r["method"]) == GOAL[:2] and
                 (r["width"], r["height"]) == (512, 512)]
    goal = "%s %s > %.0f fps: " % GOAL
    goal += ("%.1f fps, %s" % (goal_rows[0]["gpu_fps"],
                               "met" if goal_rows[0]["gpu_fps"] > GOAL[2] else "NOT met")
             if goal_rows else "not measured (at the scene's 512x512)")
    meta = {"device": a.device or rows[0]["device"], "driver": a.driver,
            "segcast_version": doc.get("segcast_version"), "cold_setup_ms": a.cold_setup_ms,
            "goal": goal, "min_psnr_db": MIN_PSNR}
    with open(os.path.join(a.outdir, "gpu-bench.json"), "w") as f:
        json.dump(dict(meta, tool="tools/gpu-bench.sh", timing=doc.get("timing"),
                       rows=rows), f, indent=1)
        f.write("\n")
    md = markdown(rows, meta)
    with open(os.path.join(a.outdir, "gpu-bench.md"), "w") as f:
        f.write(md)
    sys.stdout.write(md)
    return 0 if all(r["accurate"] for r in rows) else 4


if __name__ == "__main__":
    sys.exit(main())
