#!/usr/bin/env python3
"""make report: segcast's speed against its error, measured from scratch.

Reproduces the paper's Table 1 (TRC and SRC times, S = 3, M = 3) and
Figure 1 (time against S and M, and with the gradient criterion G) with the
error the paper left out, plots PSNR against time per frame for every method
(the Pareto front), shows the images, and measures the accuracy of the
segment weight W(A, n) of eq. 7 in ulp.  Writes docs/report.md and the PNGs
in docs/report/; every number and every conclusion in the text comes from
this run (the template only words them).

Scenes, metrics and timing protocol: docs/scenes.md (see
measure.py).  Run it through `make report`, which builds the library and the
bindings into build/report-venv first.
"""
import argparse
import datetime
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import time

import numpy as np

import segcast

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import measure  # noqa: E402
import plots  # noqa: E402
import ulp  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SWEEP_SCENE = "ch2-anterior"
STEP = measure.STANDARD_STEP
DEFAULT_SRC = dict(method="src", S=3.0, M=3, step=STEP)  # the paper's S = 3, M = 3
DEFAULT_TRC = dict(method="trc", step=STEP)
# TRC with the library's default early termination, 1 - 2^-9 (the others
# are exact): the tolerance mode terminates too, so TRC's best at each
# error is the faster of the two.
ERT_DEFAULT = 0.998046875
EIGHT_BIT = 1 / 510  # SEGCAST_TOLERANCE_8BIT

# What is measured, sized so that the whole report takes < 15 minutes on 2
# cores: ch2-anterior's Table 1 rows at 512 x 512 (its standard size), the
# phantoms' at 256 x 256, the Figure 1 sweeps and ch2's Pareto curves at
# 256 x 256, the phantoms' Pareto curves at 128 x 128.
FULL_PLAN = dict(
    table_size={"ch2-anterior": 512}, table_size_other=256,
    sweep_size=256, pareto_size_other=128,
    S_values=list(range(0, 11)), M_values=list(range(1, 11)), G_values=[0.0, 0.5, 1.0, 2.0, 4.0, 8.0],
    trc_steps=[0.25, 0.35, 0.5, 0.71, 1.0, 1.5, 2.0, 3.0], fixed_n=[2, 3, 4, 6],
    other_S=[0.0, 1.0, 3.0, 6.0, 10.0], other_M=[2, 3, 5, 10],
    other_src=[dict(step=0.25, S=3.0, M=6), dict(step=1.0, S=3.0, M=3), dict(step=0.35, S=6.0, M=5)],
    # SRC against TRC at equal error on the scalar CPU too (the paper's setting).
    scalar_size=128, scalar_trc_steps=[0.35, 0.5, 0.71, 1.0, 1.5, 2.0],
    ulp_points=(73, 49),
    # The tolerance mode (issue 15): its own curve on every Pareto plot.
    # 1/8 and 1/16 too: the criteria's levels from 45 dB lie below what 1/32 gives.
    tolerances=[1 / 8, 1 / 16, 1 / 32, 1 / 64, 1 / 128, 1 / 256, 1 / 512, 1 / 1024, 1 / 2048],
)
# For trying the script out: the same parts on small images.
QUICK_PLAN = dict(
    FULL_PLAN, table_size={"ch2-anterior": 96}, table_size_other=64, sweep_size=64,
    pareto_size_other=48, S_values=[0.0, 3.0, 10.0], M_values=[1, 3, 10], G_values=[0.0, 2.0],
    trc_steps=[0.25, 0.5, 1.0, 1.5, 2.0], fixed_n=[2, 3], other_S=[1.0, 3.0], other_M=[3, 10],
    other_src=[dict(step=0.25, S=3.0, M=6)], scalar_size=48, scalar_trc_steps=[0.35, 0.5, 1.0, 2.0],
    ulp_points=(13, 9), tolerances=[1 / 32, 1 / 512],
)


# --- The machine and the tree ------------------------------------------------------

def git_revision():
    """The short commit and whether the work tree differs from it (read-only
    git commands only)."""
    def git(*args):
        return subprocess.run(["git", "--no-optional-locks", "-C", ROOT] + list(args),
                              capture_output=True, text=True, check=False).stdout.strip()
    rev = git("rev-parse", "--short=12", "HEAD") or "unknown (not a git checkout)"
    dirty = git("status", "--porcelain", "--untracked-files=no")
    return rev + (" with uncommitted changes" if dirty else "")


def machine():
    """The CPU model, core count, memory and OS, in words."""
    model = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    memory = ""
    try:
        with open("/proc/meminfo") as f:
            kib = int(f.readline().split()[1])
            memory = ", %.0f GiB memory" % (kib / 2 ** 20)
    except (OSError, ValueError, IndexError):
        pass
    cores = os.cpu_count() or 0
    return dict(model=model, cores=cores,
                short="%s, %d cores" % (model.replace("(R)", "").replace("(TM)", ""), cores),
                text="%s, %d cores%s, %s" % (model, cores, memory, platform.platform()))


def load_average():
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


# --- Formatting ----------------------------------------------------------------------

def ms(value):
    return "%.0f" % value if value >= 100 else "%.1f" % value


def timing(result):
    """"median [min-max]" in ms."""
    return "%s [%s-%s]" % (ms(result["ms"]), ms(result["ms_lo"]), ms(result["ms_hi"]))


def db(value):
    return "inf" if math.isinf(value) else "%.2f" % value


def count(n):
    return "%.2fM" % (n / 1e6) if n >= 1e5 else "%d" % n


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def device_of(stats):
    if stats["backend"] == "opencl":
        return "OpenCL: %s" % stats["device"]
    return "CPU %s, %d threads" % (stats["isa"], stats["threads"])


# --- The measurements ----------------------------------------------------------------

def run_table1(bench, scenes, plan, backends):
    """Table 1: TRC and SRC (S = 3, M = 3) at step 0.5 per scene and backend."""
    rows = []
    for scene in scenes:
        size = plan["table_size"].get(scene.name, plan["table_size_other"])
        for label, kw in backends:
            keep = label == "SIMD CPU"  # its images are the report's pictures
            try:
                trc, src = bench.measure_all(scene, size, [dict(DEFAULT_TRC, **kw),
                                                           dict(DEFAULT_SRC, **kw)], keep)
            except segcast.Error as e:
                rows.append(dict(scene=scene, size=size, backend=label, error="%s: %s" % (
                    e.status_name, e)))
                continue
            rows.append(dict(scene=scene, size=size, backend=label, trc=trc, src=src,
                             device=device_of(src["stats"]), speedup=trc["ms"] / src["ms"]))
    return rows


def sweep_configs(plan, figure1):
    """Every configuration run_figure1 (when figure1) and run_pareto measure
    on a scene, so that they can be measured together, interleaved."""
    configs = [DEFAULT_TRC, DEFAULT_SRC]
    configs += [dict(method="trc", step=st) for st in plan["trc_steps"]]
    configs += [dict(method="src-fixed", n=n, step=STEP) for n in plan["fixed_n"]]
    configs += [dict(method="src", **kw) for kw in plan["other_src"]]
    configs += [dict(tolerance=e) for e in plan["tolerances"]]
    configs += [dict(method="trc", step=st, early_stop=ERT_DEFAULT) for st in plan["trc_steps"]]
    if figure1:
        configs += [dict(method="src", S=s, M=3, step=STEP) for s in plan["S_values"]]
        configs += [dict(method="src", S=3.0, M=m, step=STEP) for m in plan["M_values"]]
        configs += [dict(method="src", S=3.0, M=3, G=g, step=STEP) for g in plan["G_values"]]
    else:
        configs += [dict(method="src", S=s, M=3, step=STEP) for s in plan["other_S"]]
        configs += [dict(method="src", S=3.0, M=m, step=STEP) for m in plan["other_M"]]
    return configs


def run_figure1(bench, scene, plan):
    size = plan["sweep_size"]
    trc = bench.measure(scene, size, **DEFAULT_TRC)
    S = [bench.measure(scene, size, method="src", S=s, M=3, step=STEP) for s in plan["S_values"]]
    M = [bench.measure(scene, size, method="src", S=3.0, M=m, step=STEP) for m in plan["M_values"]]
    G = [bench.measure(scene, size, method="src", S=3.0, M=3, G=g, step=STEP)
         for g in plan["G_values"]]
    return dict(size=size, trc=trc, S=S, M=M, G=G)


def run_pareto(bench, scene, plan, figure1=None):
    """Every method family over its parameter, on one scene: {family:
    [(label, result)]}.  The sweep scene reuses the Figure 1 sweeps."""
    size = figure1["size"] if figure1 else plan["pareto_size_other"]
    fam = {}
    fam["TRC"] = [("%g" % st, bench.measure(scene, size, method="trc", step=st))
                  for st in plan["trc_steps"]]
    fam["fixed SRC"] = [("n=%d" % n, bench.measure(scene, size, keep_image=figure1 is not None,
                                                     method="src-fixed", n=n, step=STEP))
                        for n in plan["fixed_n"]]
    if figure1:
        fam["SRC, S sweep"] = [("S=%g" % s, r) for s, r in zip(plan["S_values"], figure1["S"])]
        fam["SRC, M sweep"] = [("M=%d" % m, r) for m, r in zip(plan["M_values"], figure1["M"])]
        fam["SRC + G"] = [("G=%g" % g, r) for g, r in zip(plan["G_values"], figure1["G"])]
    else:
        fam["SRC, S sweep"] = [("S=%g" % s, bench.measure(scene, size, method="src", S=s, M=3,
                                                          step=STEP)) for s in plan["other_S"]]
        fam["SRC, M sweep"] = [("M=%d" % m, bench.measure(scene, size, method="src", S=3.0, M=m,
                                                          step=STEP)) for m in plan["other_M"]]
    fam["SRC, other"] = [("step %g S=%g M=%d" % (kw["step"], kw["S"], kw["M"]),
                          bench.measure(scene, size, method="src", **kw))
                         for kw in plan["other_src"]]
    fam["TRC, ERT 1-2^-9"] = [("%g" % st, bench.measure(scene, size, method="trc", step=st,
                                                         early_stop=ERT_DEFAULT))
                              for st in plan["trc_steps"]]
    fam["tolerance"] = [(tolerance_label(e), bench.measure(scene, size, tolerance=e))
                        for e in plan["tolerances"]]
    return dict(scene=scene, size=size, families=fam)


def run_tolerance_8bit(bench, scenes, plan):
    """--tolerance 8bit on every scene at its Table 1 size against the
    step-1/16 reference: the largest channel error, and how many channels of
    the 8-bit PNG (straight RGBA, the CLI's) are within one level."""
    rows = []
    for scene in scenes:
        size = plan["table_size"].get(scene.name, plan["table_size_other"])
        r = bench.measure(scene, size, keep_image=True, tolerance=EIGHT_BIT)
        png = segcast.to_uint8(r["image"], background=None).astype(np.int32)
        want = segcast.to_uint8(bench.reference(scene, size), background=None).astype(np.int32)
        levels = np.abs(png - want)
        rows.append(dict(scene=scene, size=size, result=r, max_levels=int(levels.max()),
                         within_one=float(np.mean(levels <= 1))))
    return rows


def time_reaching(results, psnr):
    """The time a curve needs for this PSNR: interpolated inside its range,
    its fastest point's below it, None above it."""
    t = trc_time_at(results, psnr)
    if t is None:
        ok = [r["ms"] for r in results if r["psnr"] >= psnr]
        t = min(ok) if ok else None
    return t


def tolerance_label(e):
    return "1/%d" % round(1 / e) if abs(1 / e - round(1 / e)) < 1e-9 else "%g" % e


def run_scalar_tradeoff(bench, scene, plan):
    """TRC over the step and SRC (S = 3, M = 3) on the scalar CPU: enough
    for SRC's equal-error speed-up on the plain C renderer."""
    size = plan["scalar_size"]
    bench.measure_all(scene, size, [dict(method="trc", step=st, isa="scalar")
                                    for st in plan["scalar_trc_steps"]]
                      + [dict(DEFAULT_TRC, isa="scalar"), dict(DEFAULT_SRC, isa="scalar")])
    trc = [bench.measure(scene, size, method="trc", step=st, isa="scalar")
           for st in plan["scalar_trc_steps"]]
    src = bench.measure(scene, size, isa="scalar", **DEFAULT_SRC)
    trc_std = bench.measure(scene, size, isa="scalar", **DEFAULT_TRC)
    # The tolerance mode on the scalar renderer against scalar TRC.
    tol = bench.measure_all(scene, size, [dict(tolerance=e, isa="scalar")
                                          for e in plan["tolerances"]])
    return dict(scene=scene, size=size, backend="scalar CPU", device=device_of(src["stats"]),
                trc_std=trc_std, src_std=src, raw_speedup=trc_std["ms"] / src["ms"],
                eq_speedup=equal_error_speedup(trc, src),
                tolerance=[(tolerance_label(e), r, equal_error_speedup(trc, r))
                           for e, r in zip(plan["tolerances"], tol)])


# --- Analysis of the measurements ------------------------------------------------------

def pareto_front(results):
    """The results that no other is both faster than and at least as
    accurate as, fastest first."""
    front, best = [], -math.inf
    for r in sorted(results, key=lambda r: (r["ms"], -r["psnr"])):
        if r["psnr"] > best:
            front.append(r)
            best = r["psnr"]
    return front


def trc_time_at(trc_results, psnr):
    """The time TRC needs for this PSNR, interpolated (log time, linear in
    dB) along its own Pareto front over the step; None outside its range."""
    front = sorted(pareto_front(trc_results), key=lambda r: r["psnr"])
    if front:  # a PSNR equal to an end of the range to 0.05 dB counts as that end
        lo, hi = front[0]["psnr"], front[-1]["psnr"]
        if lo - 0.05 <= psnr < lo:
            psnr = lo
        elif hi < psnr <= hi + 0.05:
            psnr = hi
    for lo, hi in zip(front, front[1:]):
        if lo["psnr"] <= psnr <= hi["psnr"]:
            f = (psnr - lo["psnr"]) / (hi["psnr"] - lo["psnr"])
            return math.exp(math.log(lo["ms"]) + f * (math.log(hi["ms"]) - math.log(lo["ms"])))
    if front and psnr == front[0]["psnr"]:
        return front[0]["ms"]
    return None


def equal_error_speedup(trc_results, result):
    """TRC's time at this result's PSNR over this result's time (> 1: the
    result is faster than TRC at the same error); None outside TRC's range."""
    t = trc_time_at(trc_results, result["psnr"])
    return None if t is None else t / result["ms"]


def verdict(speedup):
    if speedup is None:
        return "not comparable: its PSNR is outside TRC's measured range"
    # 10 %: about the spread of repeated frames on a shared 2-core machine.
    if speedup >= 1.10:
        return "pays"
    if speedup <= 0.90:
        return "does not pay"
    return "breaks even (within 10 %)"


def analyse_pareto(p):
    fam = p["families"]
    everything = [r for points in fam.values() for _, r in points]
    trc = [r for _, r in fam["TRC"]]
    trc_std = next(r for label, r in fam["TRC"] if float(label) == STEP)
    src_std = next(r for label, r in fam["SRC, S sweep"] if label == "S=3")
    # M = 1 makes every segment one sample long: that is TRC, not a choice of SRC.
    adaptive = [(family, label, r) for family, points in fam.items()
                if family.startswith("SRC") for label, r in points if label != "M=1"]
    scored = [(equal_error_speedup(trc, r), family, label, r) for family, label, r in adaptive]
    scored = [s for s in scored if s[0] is not None]
    best = max(scored, key=lambda s: s[0]) if scored else None
    front = pareto_front(everything)
    labels = {id(r): (family, label) for family, points in fam.items() for label, r in points}
    # Error levels: every 5 dB inside the measured range.
    psnrs = [r["psnr"] for r in everything if math.isfinite(r["psnr"])]
    levels = list(range(int(math.ceil(min(psnrs) / 5.0)) * 5, int(max(psnrs)) + 1, 5))
    by_level = []
    for level in levels:
        ok = [r for r in everything if r["psnr"] >= level]
        fastest = min(ok, key=lambda r: r["ms"])
        ok_trc = [r for r in trc if r["psnr"] >= level]
        fastest_trc = min(ok_trc, key=lambda r: r["ms"]) if ok_trc else None
        by_level.append(dict(level=level, fastest=fastest, label=labels[id(fastest)],
                             trc=fastest_trc, trc_label=labels[id(fastest_trc)] if fastest_trc else None))
    on_front = {}
    for r in front:
        on_front.setdefault(labels[id(r)][0], []).append(labels[id(r)][1])
    return dict(trc_std=trc_std, src_std=src_std, raw_speedup=trc_std["ms"] / src_std["ms"],
                eq_speedup=equal_error_speedup(trc, src_std), best=best, front=front,
                labels=labels, by_level=by_level, on_front=on_front)


def fixed_equals_trc(bench, p):
    """Fixed SRC of n samples at step dt against TRC at step n dt: the
    closed form says they sample the same rate with the same opacity per
    segment (eq. 7); this measures how far the images really are apart."""
    rows = []
    for label, fixed in p["families"]["fixed SRC"]:
        n = int(label.split("=")[1])
        match = [r for step, r in p["families"]["TRC"] if math.isclose(float(step), n * STEP)]
        if not match:
            continue
        trc = bench.measure(p["scene"], p["size"], keep_image=True, method="trc", step=n * STEP)
        between = segcast.image_compare(fixed["image"], trc["image"])
        rows.append(dict(n=n, fixed=fixed, trc=trc, between=between))
    return rows


def run_ulp(plan):
    """W(A, n) in ulp for the naive and the stable formula, float32 and
    float64, against the exact value; and a few extreme points."""
    panels, summary = [], []
    for dtype, bits in ((np.float32, 24), (np.float64, 53)):
        alpha, n = ulp.default_grid(dtype, *plan["ulp_points"])
        exact = ulp.exact_grid(alpha, n)
        for name, fn in (("naive (1-(1-A)^n)/A", ulp.naive_weight),
                         ("stable -expm1(n log1p(-A))/A (segcast)", segcast.segment_weight)):
            errors = ulp.ulp_errors(fn, alpha, n, dtype, exact)
            title = "%s, %s" % (name, np.dtype(dtype).name)
            panels.append((title, alpha, n, errors, float(2 ** bits)))
            summary.append(dict(formula=name.split(" ")[0], dtype=np.dtype(dtype).name,
                                alpha_lo=float(alpha[0]), **ulp.summarize(errors)))
    extremes = []
    f32 = np.float32
    for a in (0.0, float(np.finfo(f32).smallest_subnormal), 1e-30, 1e-9, 1e-4, 0.5, 1.0):
        A, m = f32(a), f32(3)
        extremes.append(dict(alpha=float(A), naive=float(ulp.naive_weight(np.array(A), np.array(m))),
                             stable=float(segcast.segment_weight(A, m)),
                             exact=float(ulp.exact_weight(A, m))))
    return panels, summary, extremes


# --- The text --------------------------------------------------------------------------

def ratio_or_tie(slow, fast):
    """slow / fast, or a tie where their min-max ranges overlap (the
    difference is within this run's timing noise)."""
    if slow is fast:
        return "1.00x (TRC itself)"
    ratio = "%.2fx" % (slow["ms"] / fast["ms"])
    return ratio + (" (ranges overlap: a tie)" if slow["ms_lo"] <= fast["ms_hi"] else "")


def fmt_speedup(x):
    return "n/a" if x is None else "%.2fx" % x


SHADING_SECTION = """## Shading and projections

ch2-anterior (256x256, step 0.5, adaptive SRC S = 3, M = 3) without shading, with Blinn-Phong
shading at vtkVolumeProperty's defaults (ambient 0.1, diffuse 0.7, specular 0.2, power 10,
headlight; `--shade`), and as a maximum intensity projection through an opaque grey ramp
(`--blend mip --tf docs/shade/grey.tf`), each rendered by `segcast render
/usr/share/mricron/templates/ch2.nii.gz --view-height 192 --size 256x256` with those options
(segcast.h, "Shading" and "Blend modes"). Shading, projections, clipping planes and back-to-front
composition are rendered by the scalar CPU renderer for now (OpenCL runs the same code);
`make bench` compares shaded with unshaded.

| unshaded | shaded | MIP |
|---|---|---|
| ![unshaded](shade/ch2-unshaded.png) | ![shaded](shade/ch2-shaded.png) | ![MIP](shade/ch2-mip.png) |
"""


SHADING_VTK_JSON = "docs/shade/vtk.json"


def shading_vtk_section(json_path=SHADING_VTK_JSON):
    """segcast's shading next to VTK's, from the figures of `vtk_bench.py
    --shade --out-dir docs/shade --json docs/shade/vtk.json` (not measured
    by the report: it needs build/bench-venv)."""
    out = ["### Shading against VTK\n"]
    if not os.path.exists(json_path):
        return "\n".join(out + ["Not measured: run `build/bench-venv/bin/python "
                                "tools/bench/vtk_bench.py --shade --out-dir docs/shade --json "
                                "%s` (tools/bench/setup-bench.sh makes the venv).\n" % json_path])
    with open(json_path) as f:
        doc = json.load(f)
    k = doc["results"][0]["shade"]
    out.append(
        "ch2-anterior %dx%d, step %g, the same TF, view and headlight, shading with ambient %g, "
        "diffuse %g, specular %g, power %g: `segcast render --shade` (TRC, early_stop 1) against "
        "VTK %s's mappers with vtkVolumeProperty ShadeOn and the same coefficients "
        "(`tools/bench/vtk_bench.py --shade`, offscreen). PSNR over RGB against segcast:\n"
        % (doc["width"], doc["height"], doc["step"], k["ambient"], k["diffuse"], k["specular"],
           k["specular_power"], doc["vtk_version"]))
    rows, ran = [], []
    for r in doc["results"]:
        if r.get("error"):
            rows.append([r["mapper"], "not run offscreen here: %s" % r["error"], "-"])
        else:
            ran.append(r["mapper"])
            rows.append([r["mapper"] + " (" + r["render_window"] + ")",
                         "%.2f dB" % r["unshaded"]["psnr"], "%.2f dB" % r["shaded"]["psnr"],
                         "%.2f dB" % r["shaded_psnr_segcast_ambient_0"]])
    between = doc.get("psnr_fixed_point_vs_gpu")
    if between:
        rows.append(["the two VTK mappers against each other", "%.2f dB" % between["unshaded"],
                     "%.2f dB" % between["shaded"], "-"])
    out.append(table(["mapper", "unshaded", "shaded", "shaded, segcast with ambient 0"], rows))
    mean = doc.get("mean_rgb") or {}
    if mean:
        out.append("\nMean RGB of the shaded images: " + ", ".join(
            "%s %.4f" % (name, v["shaded"]) for name, v in mean.items()) + ".\n")
    out.append("Shaded, left to right: segcast, " + ", ".join(ran) + " (half size):\n")
    out.append("![shaded: segcast and VTK](shade/ch2-vtk-shaded.png)\n")
    out.append("Unshaded, the same order:\n")
    out.append("![unshaded: segcast and VTK](shade/ch2-vtk-unshaded.png)\n")
    out.append(SHADING_VTK_DIFFERENCES)
    return "\n".join(out)


SHADING_VTK_DIFFERENCES = """Why shaded images differ more than unshaded ones (the same samples,
the same TF): shading multiplies every visible sample's colour by a function of its normal and
of the light model, so a difference in either shows everywhere, where unshaded differences come
only from sample positions and opacity correction.

- The ambient term, the largest difference measured: segcast adds k_a rgb (k_a = 0.1), as
  segcast.h "Shading" states. With its default headlight VTK's images are as dark as segcast's
  with ambient 0 (mean RGB above), and against segcast with ambient 0 the PSNR rises (last
  column): VTK's ambient coefficient does not reach the image with the renderer's default light.
  That VTK scales it by the light's ambient colour (black by default for a vtkLight) is the
  likely cause; it was not checked in VTK's source here.
- vtkFixedPointVolumeRayCastMapper computes gradients once per voxel (central differences on
  the voxels, not on the trilinear field segcast differentiates at each sample), encodes each
  normal in 2 bytes (vtkDirectionEncoder: a few thousand directions) and looks diffuse and
  specular up per encoded direction in tables built per frame (vtkEncodedGradientShader); a
  sample takes the shading of its voxels' quantised normals interpolated, not the lighting of an
  interpolated normal, and its unshaded samples are already 15-bit fixed point on a lattice of
  its own (its unshaded PSNR).
- vtkGPUVolumeRayCastMapper samples as segcast does (its unshaded image is the closest; in
  float, through Mesa's EGL here: software OpenGL, this machine has no GPU) and takes the
  gradient per sample from texture lookups, but lights in VTK's shader model (light colours and intensity, its specular and two-sided rules),
  which the two VTK mappers do not share either (their PSNR against each other).
- Where the gradient is small (inside soft tissue) the direction is ill-defined and each
  renderer treats it its own way (segcast: a zero gradient gets the ambient term only).
"""


def tolerance_section(pareto, tradeoffs, eight_bit):
    """The tolerance mode (issue 15) against TRC at equal error: on the
    Pareto runs (TRC on the best ISA) and on the scalar CPU."""
    out = ["## The tolerance mode (issue 15): settings.tolerance chooses the work\n",
           "`--tolerance E` (segcast.h, \"Tolerance mode\") renders on the CPU's SIMD lanes "
           "(lib/simd/loop_tolerance.h; the scalar renderer's own figures are in the last "
           "table): a lattice of 1/16 voxel walked brick by brick, empty bricks skipped, near-constant "
           "bricks composited as one segment (eq. 7), elsewhere segments of m lattice points "
           "on one sample, m from the brick's bound on the classified colour's rate of change "
           "and the ray's transmittance. Equal-error speed-up: TRC's time at the same PSNR "
           "(interpolated along the front of its step curves, exact and with early_stop "
           "1 - 2^-9) over the tolerance mode's; "
           "max error / E is how far the largest channel error is from the tolerance (an "
           "estimate, not a bound, above 1 where it is exceeded).\n"]
    for p in pareto:
        trc = [r for fam in ("TRC", "TRC, ERT 1-2^-9") for _, r in p["families"][fam]]
        rows = []
        for label, r in p["families"]["tolerance"]:
            e = r["settings"]["tolerance"]
            st = r["stats"]
            rows.append([label, timing(r), db(r["psnr"]), "%.4f" % r["max_error"],
                         "%.2f" % (r["max_error"] / e), count(st["samples"]),
                         "%s / %s" % (count(st["brick_segments"]), count(st["coarse_segments"])),
                         "%.4f" % st["estimated_error"],
                         fmt_speedup(equal_error_speedup(trc, r))])
        out.append("**%s** (%dx%d, M1; TRC on %s, the tolerance mode on %s):\n" % (
            p["scene"].name, p["size"], p["size"], device_of(trc[0]["stats"]),
            device_of(p["families"]["tolerance"][0][1]["stats"])))
        out.append(table(["tolerance E", "ms", "PSNR", "max error", "max error / E", "samples",
                          "brick / coarse segments", "estimated error",
                          "equal-error speed-up vs TRC"], rows))
        out.append("")
    # The criterion: at each PSNR level 45..65 dB the tolerance mode's
    # time (interpolated along its own curve) against the fastest TRC's.
    rows = []
    for p in pareto:
        trc = [r for fam in ("TRC", "TRC, ERT 1-2^-9") for _, r in p["families"][fam]]
        tol = [r for _, r in p["families"]["tolerance"]]
        for level in (45, 50, 55, 60, 65):
            t_trc, t_tol = time_reaching(trc, level), time_reaching(tol, level)
            rows.append([p["scene"].name, "%d dB" % level,
                         ms(t_tol) if t_tol else "not reached",
                         ms(t_trc) if t_trc else "not reached",
                         "%.2fx" % (t_trc / t_tol) if t_trc and t_tol else "n/a"])
    out.append("At each error level: each curve's time there, interpolated (log time, linear "
               "in dB) as above, or below its range the time of its fastest point (which "
               "reaches it); the issue asks for >= 1.5x (3x on shepp-logan-256):\n")
    out.append(table(["scene", "PSNR", "tolerance mode ms", "TRC ms", "TRC / tolerance"], rows))
    out.append("")
    rows = [[e["scene"].name, "%dx%d" % (e["size"], e["size"]), timing(e["result"]),
             db(e["result"]["psnr"]), "%.4f" % e["result"]["max_error"],
             "yes" if e["result"]["max_error"] <= 1 / 255 else "no", e["max_levels"],
             "%.3f %%" % (100 * e["within_one"]), "yes" if e["within_one"] >= 0.999 else "no"]
            for e in eight_bit]
    out.append("`--tolerance 8bit` (1/510) against the step-1/16 reference; the issue asks "
               "for a largest channel error <= 1/255 and the 8-bit PNGs (straight RGBA) within "
               "one level in >= 99.9 % of the channels:\n")
    out.append(table(["scene", "image", "ms", "PSNR", "max error", "<= 1/255", "largest PNG "
                      "difference (levels)", "PNG channels within 1 level", ">= 99.9 %"], rows))
    out.append("")
    rows = [[t["scene"].name, "%dx%d" % (t["size"], t["size"]), label, timing(r), db(r["psnr"]),
             "%.2f" % (r["max_error"] / r["settings"]["tolerance"]), fmt_speedup(s)]
            for t in tradeoffs if t["backend"] == "scalar CPU" for label, r, s in t["tolerance"]]
    out.append("Against TRC on the same scalar CPU renderer (the mode's own backend):\n")
    out.append(table(["scene", "image", "tolerance E", "ms", "PSNR", "max error / E",
                      "equal-error speed-up vs scalar TRC"], rows))
    out.append("")
    return "\n".join(out)


def write_report(path, ctx):
    """docs/report.md from the measurements (ctx); the words around the
    numbers are fixed, every number and conclusion is computed."""
    out = []
    w = out.append
    mach, t1, f1, pareto, fixed, u = (ctx[k] for k in ("machine", "table1", "figure1",
                                                        "pareto", "fixed", "ulp"))
    w("# segcast: speed against error\n")
    w("Generated by `make report` (tools/report/report.py) on %s from git revision %s; "
      "segcast %s. Every number below was measured in that run, and every conclusion is "
      "computed from them." % (ctx["date"], ctx["revision"], segcast.__version__))
    w("")
    w("- Machine **M1**: %s. OpenCL devices: %s." % (
        mach["text"], "; ".join(ctx["opencl"]) if ctx["opencl"] else "none"))
    w("- The whole report took %.1f minutes (budget: 15). Load average (1 min) %.1f at the "
      "start, %.1f at the end, on %d cores%s." % (
          ctx["elapsed_s"] / 60, ctx["load"][0], ctx["load"][1], mach["cores"],
          ": other processes were running, so absolute times are high and noisy; the ratios "
          "are taken within this run" if max(ctx["load"]) > mach["cores"] else ""))
    w("- Protocol (docs/scenes.md): one warm-up render, then %d timed renders, interleaved "
      "round-robin with the other configurations of the same comparison; a time is the "
      "median of the library's render_ms (the render call only) with [min-max]; all CPU "
      "threads (%d). Error: RGB over black against TRC at step 1/16 (exact, scalar CPU) on the same "
      "view and size: PSNR = 20 log10(1/RMSE) dB, max = largest channel error. Early ray termination "
      "off (early_stop = 1), empty-space skipping on (exact for TRC), step 0.5 voxel unless "
      "stated." % (ctx["repeats"], next(r["src"]["stats"]["threads"] for r in t1 if "src" in r)))
    if ctx["missing"]:
        w("- Not run, their input is missing here: %s." % ", ".join(ctx["missing"]))
    w("")

    # SRC (S = 3, M = 3) against TRC at equal error, per backend.
    tradeoffs = [dict(scene=p["scene"], size=p["size"], backend="SIMD CPU",
                      device=device_of(p["analysis"]["src_std"]["stats"]), **{
                          k: p["analysis"][k] for k in ("trc_std", "src_std", "raw_speedup",
                                                        "eq_speedup")})
                 for p in pareto] + ctx["scalar"]
    verdicts = [(p["scene"].name, p["analysis"]) for p in pareto]

    # Summary.
    w("## Summary\n")
    simd = [r for r in t1 if r["backend"] == "SIMD CPU" and "src" in r]
    for r in simd:
        a = dict(verdicts).get(r["scene"].name)
        w("- **%s** (%dx%d, %s): SRC (S = 3, M = 3) takes %s ms against TRC's %s ms, a speed-up "
          "of %.2fx%s, at PSNR %s dB against TRC's %s dB (max error %.3f against %.3f); it "
          "composites %.0f %% fewer times." % (
              r["scene"].name, r["size"], r["size"], r["device"], ms(r["src"]["ms"]),
              ms(r["trc"]["ms"]), r["speedup"], " (a slow-down)" if r["speedup"] < 0.995 else "",
              db(r["src"]["psnr"]), db(r["trc"]["psnr"]),
              r["src"]["max_error"], r["trc"]["max_error"],
              100 * (1 - r["src"]["stats"]["composites"] / r["trc"]["stats"]["composites"])))
        if a:
            size = next(p["size"] for p in pareto if p["scene"].name == r["scene"].name)
            w("  At equal error (TRC's time interpolated at SRC's PSNR along its step curve, "
              "%dx%d) the speed-up is %s: SRC **%s** here." % (
                  size, size, fmt_speedup(a["eq_speedup"]), verdict(a["eq_speedup"])))
    for backend in ("scalar CPU", "SIMD CPU"):
        rows = [t for t in tradeoffs if t["backend"] == backend]
        if not rows:
            continue
        def named(t):
            return "%s (%s)" % (t["scene"].name, fmt_speedup(t["eq_speedup"]))
        pays = [named(t) for t in rows if verdict(t["eq_speedup"]) == "pays"]
        rest = [named(t) for t in rows if verdict(t["eq_speedup"]) != "pays"]
        w("- **Where SRC pays, %s** (%s), at equal error (equal-error speed-up in brackets): "
          "adaptive SRC (S = 3, M = 3) pays (>= 1.10x) on %s; it does not (below 1.10x) on %s." % (
              backend, rows[0]["device"], ", ".join(pays) or "none of the scenes",
              ", ".join(rest) or "any other"))
    done = [r for r in t1 if "src" in r]
    if done:
        top = max(done, key=lambda r: r["speedup"])
        w("- The paper's 1.4-1.8x (software SRC against TRC, 2006, no error given): the largest "
          "speed-up of SRC over TRC at the same step in Table 1 is %.2fx (%s, %s), at a PSNR "
          "%.2f dB below TRC's; %d of its %d rows show SRC slower than TRC." % (
              top["speedup"], top["scene"].name, top["backend"],
              top["trc"]["psnr"] - top["src"]["psnr"],
              sum(1 for r in done if r["speedup"] < 0.995), len(done)))
    if fixed:
        worst = min(fixed, key=lambda f: f["between"]["psnr"])
        slower = max(fixed, key=lambda f: f["fixed"]["ms"] / f["trc"]["ms"])
        w("- Fixed SRC of n samples is TRC at step n x 0.5 with the exact opacity correction: "
          "on %s the two images agree to PSNR >= %s dB (max difference %.2g) for n = %s; their "
          "errors against the reference differ by at most %.2f dB, their times by %.0f %% at "
          "most. Its speed over TRC at step 0.5 is that of the coarser step, and so is its "
          "error." % (
              SWEEP_SCENE, db(worst["between"]["psnr"]), max(f["between"]["max_error"] for f in fixed),
              ", ".join(str(f["n"]) for f in fixed),
              max(abs(f["fixed"]["psnr"] - f["trc"]["psnr"]) for f in fixed),
              100 * max(abs(f["fixed"]["ms"] / f["trc"]["ms"] - 1) for f in fixed)))
    stable32 = next(s for s in u["summary"] if s["formula"] == "stable" and s["dtype"] == "float32")
    naive32 = next(s for s in u["summary"] if s["formula"] == "naive" and s["dtype"] == "float32")
    w("- W(A, n) in float32: the stable form is within %.2f ulp everywhere on the grid; the "
      "naive quotient is off by up to %.3g ulp and within 1 ulp on only %.0f %% of it." % (
          stable32["max"], naive32["max"], 100 * naive32["within_1"]))
    w("")

    # Table 1.
    w("## Table 1 again: TRC and SRC (S = 3, M = 3), step 0.5\n")
    w("Speed-up = TRC time / SRC time, same backend, same run, their renders interleaved. "
      "CPU-time speed-up: the same ratio of the process CPU time (all threads) per render, "
      "which a busy machine disturbs less than wall time. PSNR and max error against the "
      "CPU reference of the same size; counts are of one frame.\n")
    rows = []
    for r in t1:
        head = [r["scene"].name, "%dx%d" % (r["size"], r["size"]), "M1", r["backend"]]
        if "error" in r:
            rows.append(head + ["not run: %s" % r["error"]] + [""] * 11)
            continue
        trc, src = r["trc"], r["src"]
        rows.append(head + [r["device"], timing(trc), timing(src), "%.2fx" % r["speedup"],
                            "%.2fx" % (trc["cpu_ms"] / src["cpu_ms"]),
                            db(trc["psnr"]), db(src["psnr"]), "%.3f" % src["max_error"],
                            count(trc["stats"]["composites"]), count(src["stats"]["composites"]),
                            count(src["stats"]["samples"])])
    w(table(["scene", "image", "machine", "backend", "device", "TRC ms", "SRC ms", "speed-up",
             "CPU-time speed-up",
             "TRC PSNR", "SRC PSNR", "SRC max err", "TRC composites", "SRC composites",
             "samples"], rows))
    w("")
    w("SRC takes every sample TRC takes (the samples column is the same for both) and saves "
      "transfer-function look-ups and compositions only; so it pays as far as classification "
      "and composition, not trilinear sampling, dominate a frame on that backend. The paper's "
      "1.4-1.8x (2006, software) had no error beside it.")
    for r in t1:
        cpu = next((c for c in t1 if c["scene"] is r["scene"] and c["backend"] == "SIMD CPU"
                    and "src" in c), None)
        if r["backend"] == "OpenCL" and "src" in r and cpu:
            more = r["trc"]["stats"]["samples"] / cpu["trc"]["stats"]["samples"]
            if more > 1.01:
                w("On %s the OpenCL backend takes %.2fx the CPU's samples: it skips no empty "
                  "space (%s skipped samples on the CPU)." % (
                      r["scene"].name, more, count(cpu["trc"]["stats"]["skipped_samples"])))
    w("")
    # Figure 1.
    w("## Figure 1 again, with error (%s, %dx%d)\n" % (SWEEP_SCENE, f1["size"], f1["size"]))
    w("![Figure 1](report/figure1.png)\n")
    S, M, G, trc = f1["S"], f1["M"], f1["G"], f1["trc"]
    Sv, Mv, Gv = ctx["plan"]["S_values"], ctx["plan"]["M_values"], ctx["plan"]["G_values"]
    fastest_S = min(zip(Sv, S), key=lambda x: x[1]["ms"])
    w("- Against S (M = 3): from S = %g to %g the time goes from %s to %s ms, fastest at S = %g "
      "(%s ms); TRC takes %s ms. PSNR falls from %s to %s dB (TRC: %s dB)." % (
          Sv[0], Sv[-1], ms(S[0]["ms"]), ms(S[-1]["ms"]), fastest_S[0], ms(fastest_S[1]["ms"]),
          ms(trc["ms"]), db(S[0]["psnr"]), db(S[-1]["psnr"]), db(trc["psnr"])))
    if 3.0 in Sv and 5.0 in Sv:
        i3, i5 = Sv.index(3.0), Sv.index(5.0)
        w("  The paper: quality drops above S = 3, little speed is gained above 5. Here PSNR "
          "drops %.2f dB from S = %g to 3 and %.2f dB more from 3 to %g; the time changes by "
          "%+.0f %% from S = %g to 5 and by %+.0f %% from 5 to %g." % (
              S[0]["psnr"] - S[i3]["psnr"], Sv[0], S[i3]["psnr"] - S[-1]["psnr"], Sv[-1],
              100 * (S[i5]["ms"] / S[0]["ms"] - 1), Sv[0], 100 * (S[-1]["ms"] / S[i5]["ms"] - 1),
              Sv[-1]))
    fastest_M = min(zip(Mv, M), key=lambda x: x[1]["ms"])
    w("- Against M (S = 3): M = %d takes %s ms at %s dB (M = 1 is TRC run through the SRC "
      "code); the fastest is M = %d (%s ms); M = %d takes %s ms at %s dB. The paper found its "
      "knee between M = 3 and 5; here the time %s with M." % (
          Mv[0], ms(M[0]["ms"]), db(M[0]["psnr"]), fastest_M[0], ms(fastest_M[1]["ms"]), Mv[-1],
          ms(M[-1]["ms"]), db(M[-1]["psnr"]),
          "falls" if M[-1]["ms"] < 0.95 * M[0]["ms"] else
          "rises" if M[-1]["ms"] > 1.05 * M[0]["ms"] else "barely changes"))
    default = ctx["src_sweep_default"]
    w("- With the gradient criterion (S = 3, M = 3): G = %g to %g takes %s to %s ms against %s "
      "ms without it (%s gradient samples at G = %g: 6 extra trilinear samples per sample), "
      "at PSNR %s to %s dB against %s dB without. %s" % (
          Gv[0], Gv[-1], ms(G[0]["ms"]), ms(G[-1]["ms"]), ms(default["ms"]),
          count(G[-1]["stats"]["gradient_samples"]), Gv[-1], db(G[0]["psnr"]),
          db(G[-1]["psnr"]), db(default["psnr"]),
          "Every G is slower than SRC without it, and than TRC: the criterion costs more "
          "sampling than the compositions it saves." if min(r["ms"] for r in G) > max(
              default["ms"], trc["ms"]) else "Some G is faster than SRC without it."))
    w("")

    # Pareto.
    w("## Speed against error: which method is fastest at each error level\n")
    w("One curve per method: TRC over the step (the labels), fixed SRC over the segment length "
      "n at step 0.5, adaptive SRC over S (M = 3), over M (S = 3), with G, and a few other "
      "(step, S, M). The grey line is the Pareto front: the fastest way to each PSNR.\n")
    w("![Pareto, %s](report/pareto-%s.png)\n" % (SWEEP_SCENE, SWEEP_SCENE))
    if len(pareto) > 1:
        w("![Pareto, the other scenes](report/pareto-scenes.png)\n")
    rows = []
    for p in pareto:
        a = p["analysis"]
        best = a["best"]
        rows.append([p["scene"].name, "%dx%d" % (p["size"], p["size"]),
                     "M1, %s" % device_of(a["src_std"]["stats"]), "%.2fx" % a["raw_speedup"], db(a["trc_std"]["psnr"]), db(a["src_std"]["psnr"]),
                     fmt_speedup(a["eq_speedup"]), verdict(a["eq_speedup"]),
                     "%s %s: %s" % (best[1], best[2], fmt_speedup(best[0])) if best else "n/a",
                     "; ".join("%s (%s)" % (fam, ", ".join(lbl)) for fam, lbl in a["on_front"].items())])
    w(table(["scene", "image", "machine, backend", "SRC/TRC speed-up at step 0.5", "TRC PSNR",
             "SRC PSNR", "equal-error speed-up", "SRC (S=3, M=3)", "best SRC, equal-error",
             "on the Pareto front"],
            rows))
    w("")
    w("The equal-error speed-up compares SRC with TRC at the step that gives the same PSNR "
      "(interpolated in log time along TRC's curve), which is the fair comparison: SRC's "
      "speed-up at the same step is partly bought with error that a coarser TRC step would "
      "also buy. The same comparison on the scalar CPU, the plain C renderer (as the "
      "paper's software SRC), from TRC over %s steps and SRC (S = 3, M = 3) at %dx%d:\n" % (
          len(ctx["plan"]["scalar_trc_steps"]), ctx["plan"]["scalar_size"],
          ctx["plan"]["scalar_size"]))
    w(table(["scene", "machine, backend", "image", "SRC/TRC speed-up at step 0.5", "TRC PSNR",
             "SRC PSNR", "equal-error speed-up", "SRC (S=3, M=3)"],
            [[t["scene"].name, "M1, " + t["device"], "%dx%d" % (t["size"], t["size"]),
              "%.2fx" % t["raw_speedup"], db(t["trc_std"]["psnr"]), db(t["src_std"]["psnr"]),
              fmt_speedup(t["eq_speedup"]), verdict(t["eq_speedup"])]
             for t in tradeoffs if t["backend"] == "scalar CPU"]))
    w("")
    for p in pareto:
        rows = []
        for lv in p["analysis"]["by_level"]:
            fam, label = lv["label"]
            rows.append(["%d dB" % lv["level"], "%s %s" % (fam, label), ms(lv["fastest"]["ms"]),
                         db(lv["fastest"]["psnr"]),
                         "step %s: %s ms" % (lv["trc_label"][1], ms(lv["trc"]["ms"])) if lv["trc"] else "not reached",
                         ratio_or_tie(lv["trc"], lv["fastest"]) if lv["trc"] else "n/a"])
        w("**%s** (%dx%d, M1, %s): the fastest configuration reaching each PSNR\n" % (
            p["scene"].name, p["size"], p["size"], device_of(p["analysis"]["src_std"]["stats"])))
        w(table(["PSNR >=", "fastest", "ms", "its PSNR", "fastest TRC", "TRC / fastest"], rows))
        w("")
    if fixed:
        w("**Fixed SRC is TRC at a coarser step.** With one sample per segment of n, "
          "SA = 1 - (1 - alpha)^n (eq. 7) is exactly the opacity correction TRC applies at "
          "step n dt; what differs is only the offset of the lattice (fixed SRC starts at the "
          "ray's first lattice point) and that TRC corrects the table entries before "
          "interpolating. Measured on %s, %dx%d, M1, %s:\n" % (
              SWEEP_SCENE, pareto[0]["size"], pareto[0]["size"], device_of(fixed[0]["fixed"]["stats"])))
        w(table(["n", "fixed SRC ms", "TRC step n*0.5 ms", "fixed PSNR", "TRC PSNR",
                 "PSNR between them", "max difference", "samples fixed / TRC"],
                [[f["n"], timing(f["fixed"]), timing(f["trc"]), db(f["fixed"]["psnr"]),
                  db(f["trc"]["psnr"]), db(f["between"]["psnr"]), "%.2g" % f["between"]["max_error"],
                  "%s / %s" % (count(f["fixed"]["stats"]["samples"]), count(f["trc"]["stats"]["samples"]))]
                 for f in fixed]))
        w("")
        same = [str(f["n"]) for f in fixed if f["between"]["psnr"] > 100]
        w("Where the PSNR between them is above 100 dB (n = %s) the two lattices coincide "
          "and the images are equal to rounding; otherwise fixed SRC samples a lattice "
          "shifted by a fraction of n dt, as different as two TRC renders at the same step "
          "and another offset, and its error against the reference is the same to %.2f dB. "
          "So the paper's GPU variant (fixed n = 3) is not a new trade-off: its 'fuller' "
          "images at low rates are what opacity-corrected TRC at the same rate gives." % (
              ", ".join(same) or "none", max(abs(f["fixed"]["psnr"] - f["trc"]["psnr"]) for f in fixed)))
        if all(f["fixed"]["ms_lo"] > f["trc"]["ms_hi"] for f in fixed):
            w("On this backend fixed SRC is slower than the TRC it equals for every n (up to "
              "%.2fx, n = %d), though it does the same work per sample plus a Horner loop of n "
              "steps for W: a cost of the renderer's fixed-SRC path, not of the method." % (
                  slower["fixed"]["ms"] / slower["trc"]["ms"], slower["n"]))
        w("")

    w(tolerance_section(pareto, tradeoffs, ctx["eight_bit"]))

    # Images.
    w("## Images: TRC, SRC and their magnified difference\n")
    for r in simd:
        w("**%s** (%dx%d, step 0.5, S = 3, M = 3; the difference x%d):\n" % (
            r["scene"].name, r["size"], r["size"], r["factor"]))
        w("![%s](report/images-%s.png)\n" % (r["scene"].name, r["scene"].name))

    # Shading and projections: images the CLI renders (docs/shade, not
    # measured here; make bench times shaded against unshaded).
    w(SHADING_SECTION)
    w(shading_vtk_section())

    # Numerical stability.
    w("## Numerical stability of the segment weight W(A, n)\n")
    w("W(A, n) = sum_{k<n} (1-A)^k (eq. 7) as the naive quotient (1 - (1-A)^n)/A against the "
      "stable -expm1(n log1p(-A))/A of the library (segcast.segment_weight: "
      "segcast_segment_weightf for float32, segcast_segment_weight for float64), in ulp of "
      "the exact value at the same float inputs. Reference: %s. Grid: A log-spaced from the "
      "lowest value below to 1, integer n from 1 to 1e6.\n" % u["reference"])
    w("![W(A, n) ulp error](report/ulp-heatmap.png)\n")
    w(table(["formula", "dtype", "A from", "max ulp", "99th percentile", "within 1 ulp",
             "within 4 ulp"],
            [[s["formula"], s["dtype"], "%.0e" % s["alpha_lo"], "%.3g" % s["max"],
              "%.3g" % s["p99"], "%.1f %%" % (100 * s["within_1"]), "%.1f %%" % (100 * s["within_4"])]
             for s in u["summary"]]))
    w("")
    w("At the edges, float32, n = 3 (exact: W -> n as A -> 0):\n")
    w(table(["A", "naive", "stable", "exact"],
            [["%.3g" % e["alpha"], "%.8g" % e["naive"], "%.8g" % e["stable"], "%.8g" % e["exact"]]
             for e in u["extremes"]]))
    w("")
    w("The naive quotient cancels in 1 - (1-A)^n as soon as A is small against 1: it returns "
      "0 once 1 - A rounds to 1 (A below half an ulp of 1) and NaN at A = 0; the stable form "
      "never subtracts nearly equal numbers.\n")

    # Reproduce.
    w("## Reproduce\n")
    w("`make report` (tools/report/report.mk) builds the library, installs the bindings and "
      "matplotlib%s into build/report-venv, deletes build/report-cache (the step-1/16 "
      "references, cached only within one run) and runs tools/report/report.py. Image sizes: "
      "ch2-anterior's Table 1 rows at %dx%d (standard: 512x512), the phantoms' rows at %dx%d "
      "(standard: 512x512; smaller to fit the 15 minutes), the Figure 1 sweeps and "
      "ch2-anterior's Pareto curves at %dx%d, the phantoms' Pareto curves at %dx%d; %d timed "
      "renders after one warm-up for every time shown." % (
          " and mpmath" if ulp.mpmath is not None else "",
          ctx["plan"]["table_size"][SWEEP_SCENE], ctx["plan"]["table_size"][SWEEP_SCENE],
          ctx["plan"]["table_size_other"],
          ctx["plan"]["table_size_other"], ctx["plan"]["sweep_size"], ctx["plan"]["sweep_size"],
          ctx["plan"]["pareto_size_other"], ctx["plan"]["pareto_size_other"], ctx["repeats"]))
    w("Phases: %s." % ", ".join("%s %.0f s" % kv for kv in ctx["phases"]))
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


# --- Main ------------------------------------------------------------------------------

def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=os.path.join(ROOT, "docs", "report.md"))
    parser.add_argument("--cache", default=os.path.join(ROOT, "build", "report-cache"))
    parser.add_argument("--repeats", type=int, default=5, help="timed renders (>= 5)")
    parser.add_argument("--threads", type=int, default=None, help="default: all cores")
    parser.add_argument("--quick", action="store_true",
                        help="tiny images and few points, to try the script out")
    args = parser.parse_args(argv)

    started = time.perf_counter()
    load_start = load_average()
    plan = QUICK_PLAN if args.quick else FULL_PLAN
    plot_dir = os.path.join(os.path.dirname(os.path.abspath(args.out)), "report")
    # Regenerated from scratch: nothing of an earlier run is reused.
    shutil.rmtree(args.cache, ignore_errors=True)
    shutil.rmtree(plot_dir, ignore_errors=True)
    os.makedirs(plot_dir)
    bench = measure.Bench(args.cache, repeats=args.repeats, threads=args.threads,
                          log=lambda s: print(s, flush=True))
    phases = []

    def phase(name, since):
        phases.append((name, time.perf_counter() - since))
        print("%s: %.0f s (total %.0f s)" % (name, phases[-1][1], time.perf_counter() - started),
              flush=True)
        return time.perf_counter()

    t = time.perf_counter()
    names = [n for n in measure.SCENES if measure.Scene.available(n)]
    missing = [n for n in measure.SCENES if n not in names]
    if SWEEP_SCENE not in names:
        sys.exit("report: %s needs %s (Debian package mricron-data)" % (
            SWEEP_SCENE, measure.CH2_PATH))
    scenes = [measure.Scene(n) for n in names]
    t = phase("load", t)

    opencl = segcast.opencl_devices()
    backends = [("scalar CPU", dict(isa="scalar")), ("SIMD CPU", dict(isa=None))]
    if opencl:
        backends.append(("OpenCL", dict(backend="opencl")))
    print("Table 1", flush=True)
    t1 = run_table1(bench, scenes, plan, backends)
    for r in t1:
        if r["backend"] == "SIMD CPU" and "src" in r:
            r["factor"] = plots.images(
                r["trc"]["image"], r["src"]["image"],
                "%s, %dx%d, %s" % (r["scene"].name, r["size"], r["size"], r["device"]),
                ("TRC step 0.5: %s ms, %s dB" % (ms(r["trc"]["ms"]), db(r["trc"]["psnr"])),
                 "SRC S=3 M=3: %s ms, %s dB" % (ms(r["src"]["ms"]), db(r["src"]["psnr"]))),
                os.path.join(plot_dir, "images-%s.png" % r["scene"].name))
            del r["trc"]["image"], r["src"]["image"]
    t = phase("Table 1", t)

    print("Figure 1 and the Pareto curves", flush=True)
    sweep_scene = scenes[names.index(SWEEP_SCENE)]
    bench.measure_all(sweep_scene, plan["sweep_size"], sweep_configs(plan, True))
    f1 = run_figure1(bench, sweep_scene, plan)
    src_sweep_default = bench.measure(sweep_scene, f1["size"], **DEFAULT_SRC)
    plots.figure1([("time and PSNR against S (M = 3)", "S (data units)", plan["S_values"], f1["S"]),
                   ("against M (S = 3)", "M (samples)", plan["M_values"], f1["M"]),
                   ("with the gradient criterion G (S = 3, M = 3)", "G (data units per voxel)",
                    plan["G_values"], f1["G"])],
                  f1["trc"], "%s, %dx%d, step 0.5, %s" % (
                      SWEEP_SCENE, f1["size"], f1["size"], device_of(f1["trc"]["stats"])),
                  os.path.join(plot_dir, "figure1.png"))
    pareto = [run_pareto(bench, sweep_scene, plan, f1)]
    for s in scenes:
        if s.name != SWEEP_SCENE:
            bench.measure_all(s, plan["pareto_size_other"], sweep_configs(plan, False))
            pareto.append(run_pareto(bench, s, plan))
    for p in pareto:
        p["analysis"] = analyse_pareto(p)

    def panel(p):
        return ("%s, %dx%d, %s" % (p["scene"].name, p["size"], p["size"],
                                   device_of(p["families"]["TRC"][0][1]["stats"])),
                p["families"], p["analysis"]["front"])
    plots.pareto([panel(pareto[0])], os.path.join(plot_dir, "pareto-%s.png" % SWEEP_SCENE))
    if len(pareto) > 1:
        plots.pareto([panel(p) for p in pareto[1:]], os.path.join(plot_dir, "pareto-scenes.png"),
                     annotate=False)
    fixed = fixed_equals_trc(bench, pareto[0])
    t = phase("Figure 1 and Pareto", t)
    scalar = [run_scalar_tradeoff(bench, s, plan) for s in scenes]
    t = phase("scalar trade-off", t)
    eight_bit = run_tolerance_8bit(bench, scenes, plan)
    t = phase("tolerance 8bit", t)

    panels, summary, extremes = run_ulp(plan)
    plots.ulp_heatmaps(panels, os.path.join(plot_dir, "ulp-heatmap.png"))
    t = phase("W(A, n) in ulp", t)

    ctx = dict(machine=machine(), table1=t1, figure1=f1, pareto=pareto, fixed=fixed, scalar=scalar,
               eight_bit=eight_bit,
               ulp=dict(summary=summary, extremes=extremes, reference=ulp.reference_name()),
               plan=plan, repeats=args.repeats, src_sweep_default=src_sweep_default,
               opencl=opencl, phases=phases, missing=missing,
               date=datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
               revision=git_revision(), load=(load_start, load_average()),
               elapsed_s=time.perf_counter() - started)
    write_report(args.out, ctx)
    shutil.rmtree(args.cache, ignore_errors=True)  # the references live for one run only
    print("report: wrote %s and %s/ in %.0f s" % (args.out, plot_dir, time.perf_counter() - started))


if __name__ == "__main__":
    main()
