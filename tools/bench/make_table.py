#!/usr/bin/env python3
"""make_table.py -- merges the JSON files of one `make bench` run (segcast
bench, tools/bench/vtk_bench.py) into build/bench/bench.json and the markdown
table build/bench/bench.md, with the date, the CPU model and the git revision,
and the project's speed goals worked out from the figures of this one run
(ratios measured on one machine in one run, docs/scenes.md).  Python standard
library only.

usage: make_table.py --json OUT.json --md OUT.md [--note TEXT ...] IN.json...
"""
import argparse
import datetime
import json
import math
import os
import platform
import subprocess
import sys

SIMD_ISAS = ("sse2", "avx2", "avx512")
HEADLINE = "ch2-anterior"
DEFAULT_EARLY_STOP = 1.0 - 2.0 ** -9  # SEGCAST_DEFAULT_EARLY_STOP


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def git_revision():
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def fmt(v, digits=2):
    if v is None:
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return f"{v:.{digits}f}"


def params_text(r):
    p = r.get("parameters") or {}
    if "tolerance" in p:  # the tolerance mode chose its own step and termination
        return (f"tolerance {p['tolerance']:.6g} (step {p.get('chosen_step', 0):g}, "
                f"termination {p.get('termination', 0):.3g}, estimated error "
                f"{p.get('estimated_error', 0):.3g})")
    text = f"step {p.get('step', '-')}"
    if "S" in p:
        text += f" S={p['S']:g} M={p['M']}"
    if "n" in p:
        text += f" n={p['n']}"
    if "early_stop" in p and p.get("blend", "composite") == "composite":
        text += " ERT exact" if p["early_stop"] >= 1.0 else f" ERT {p['early_stop']:.9g}"
    if p.get("shade"):
        text += (f" shaded {p.get('ambient'):g}/{p.get('diffuse'):g}/{p.get('specular'):g}/"
                 f"{p.get('specular_power'):g}")
    if p.get("blend", "composite") != "composite":
        text += f" {p['blend']}"
    if p.get("back_to_front"):
        text += " back-to-front"
    if p.get("empty_space_skipping") is False:
        text += " no-skip"
    if r.get("build"):
        text += f" ({r['build']}, {r.get('paired_rounds')} alternating rounds)"
    return text


def engine_text(r):
    if r.get("backend") == "cpu":
        return f"cpu {r.get('isa')}"
    if r.get("backend") == "opencl":
        return "opencl " + (r.get("device") or "").split(":")[-1].strip()[:40]
    return f"{r.get('backend')} {r.get('render_window', '')}".strip()


def table(results):
    lines = ["| scene | size | method | parameters | backend | threads | median ms | min-max ms "
             "| setup ms | Msamples/s | ns/ray | samples | TF lookups | composites | PSNR dB | RMSE "
             "| max error |",
             "|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in results:
        def count(key):
            return str(r[key]) if r.get(key) is not None else "-"
        lines.append(
            f"| {r['scene']} | {r['width']}x{r['height']} | {r['method']} | {params_text(r)} "
            f"| {engine_text(r)} | {r.get('threads') or '-'} | {fmt(r['median_ms'])} "
            f"| {fmt(r['min_ms'])}-{fmt(r['max_ms'])} | {fmt(r.get('setup_ms'), 3)} "
            f"| {fmt(r.get('msamples_per_s'), 1)} | {fmt(r.get('ns_per_ray'), 1)} "
            f"| {count('samples')} | {count('tf_lookups')} | {count('composites')} "
            f"| {fmt(r.get('psnr'))} | {fmt(r.get('rmse'), 5)} | {fmt(r.get('max_error'), 4)} |")
    return lines


def pick(results, **want):
    out = []
    for r in results:
        p = r.get("parameters") or {}
        if all((p.get(k[2:]) if k.startswith("p_") else r.get(k)) == v for k, v in want.items()):
            out.append(r)
    return out


def is_plain(r):
    """A row with the default modes: unshaded front-to-back composite."""
    p = r.get("parameters") or {}
    return (not p.get("shade") and p.get("blend", "composite") == "composite"
            and not p.get("back_to_front"))


def modes(results):
    """Shading, MIP skipping and back to front, each against its pair of the
    same run (tools/bench/bench.mk runs them one after the other)."""
    ch2 = [r for r in results if r["scene"] == HEADLINE and r.get("width") == 512
           and (r.get("parameters") or {}).get("step") == 0.5 and r.get("backend") == "cpu"
           and not r.get("build")]

    def row(source, method, shade=None):
        return next((r for r in ch2 if r.get("source") == source and r["method"] == method
                     and (shade is None or bool((r.get("parameters") or {}).get("shade")) == shade)),
                    None)

    lines = []
    for method in ("trc", "src"):
        # One run, --shading off,on: the two rows' frames alternate, so
        # round r of each ran under the same load; the cost is the median of
        # the per-round ratios (the ratio of the medians beside it).
        on, off = row("ch2-shade.json", method, True), row("ch2-shade.json", method, False)
        if on and off:
            pairs = list(zip(on.get("round_ms") or [], off.get("round_ms") or []))
            ratios = sorted(a / b for a, b in pairs if b > 0)
            paired = (ratios[len(ratios) // 2] if len(ratios) % 2
                      else (ratios[len(ratios) // 2 - 1] + ratios[len(ratios) // 2]) / 2) \
                if ratios else on["median_ms"] / off["median_ms"]
            lines.append(f"- shading costs {paired:.2f} x unshaded, the median of {len(ratios)} "
                         f"paired rounds' ratios ({method.upper()}: shaded "
                         f"{fmt(on['median_ms'])} ms on {on['isa']}, unshaded "
                         f"{fmt(off['median_ms'])} ms on {off['isa']}, ratio of the medians "
                         f"{on['median_ms'] / off['median_ms']:.2f}; unshaded PSNR "
                         f"{fmt(off.get('psnr'))} dB; {on.get('gradient_samples')} gradient "
                         f"samples of {on.get('samples')})")
    skip, noskip = row("ch2-mip.json", "trc"), row("ch2-mip-noskip.json", "trc")
    if skip and noskip:
        lines.append(f"- MIP: skipping {fmt(skip['median_ms'])} ms vs --no-skip "
                     f"{fmt(noskip['median_ms'])} ms ({noskip['median_ms'] / skip['median_ms']:.2f}x, "
                     f"{skip.get('skipped_samples')} samples skipped; {skip['isa']})")
    fixed_mip = row("ch2-mip.json", "src-fixed")
    if fixed_mip:
        lines.append(f"- MIP with fixed SRC: {fmt(fixed_mip['median_ms'])} ms on "
                     f"{fixed_mip['isa']} (no skipping)")
    for method in ("trc", "src", "src-fixed"):
        btf, ftb = row("ch2-btf.json", method), row("ch2-ftb.json", method)
        if btf and ftb:
            lines.append(f"- back to front costs {btf['median_ms'] / ftb['median_ms']:.2f} x front "
                         f"to back, both early_stop 1 ({method.upper()}: {fmt(btf['median_ms'])} ms "
                         f"on {btf['isa']} vs {fmt(ftb['median_ms'])} ms on {ftb['isa']}; PSNR "
                         f"{fmt(btf.get('psnr'))} vs {fmt(ftb.get('psnr'))} dB)")
    return lines


def goals(results):
    """The goals of the issue, from this run's figures; None where a figure is missing."""
    lines = []
    def early_stop(r):
        return (r.get("parameters") or {}).get("early_stop", DEFAULT_EARLY_STOP)

    # The goals are about the default modes; shaded, MIP and back-to-front
    # rows have their own lines (modes()).
    at_512 = [r for r in results if r["scene"] == HEADLINE and r.get("width") == 512
              and not r.get("build") and is_plain(r)]
    ch2 = [r for r in at_512 if (r.get("parameters") or {}).get("step") == 0.5]

    def one(method, isa=None, backend="cpu", exact=False, rows_from=None):
        """The fastest row; TRC and SRC rows with the default early_stop
        (exact: with early_stop 1)."""
        rows = [r for r in (ch2 if rows_from is None else rows_from)
                if r["method"] == method and r.get("backend") == backend
                and (isa is None or r.get("isa") == isa)
                and (method in ("sample", "vtk-fixed-point")
                     or (early_stop(r) >= 1.0) == exact)]
        return min(rows, key=lambda r: r["median_ms"]) if rows else None

    simd_trc = [one("trc", isa) for isa in SIMD_ISAS]
    simd_trc = [r for r in simd_trc if r]
    best_trc = min(simd_trc, key=lambda r: r["median_ms"]) if simd_trc else one("trc")
    best_isa = best_trc.get("isa") if best_trc else None
    scalar_trc = one("trc", "scalar")
    src_best = one("src", best_isa) if best_isa else None
    sample_best = one("sample", best_isa) if best_isa else None
    vtk = one("vtk-fixed-point", backend="vtk")

    def verdict(ok):
        return "met" if ok else "NOT met"

    lines.append(f"Headline scene {HEADLINE}, 512x512, step 0.5; best ISA here: {best_isa or '-'}; "
                 f"TRC and SRC rows with the default early termination (early_stop 1 - 2^-9) "
                 f"unless \"exact\".")
    # Issue 11's two ratios in one line (each also has its row below).
    vtk_pair = vtk.get("paired_segcast_trc") if vtk else None
    paired = [r for r in results if r.get("build") and r["scene"] == HEADLINE]
    base = next((r for r in paired if r["build"].startswith("baseline")), None)
    this_default = next((r for r in paired if not r["build"].startswith("baseline")
                         and early_stop(r) < 1.0), None)
    vtk_ratio = (f"{vtk['median_ms'] / vtk_pair['median_ms']:.2f}x faster than VTK's "
                 f"fixed-point mapper" if vtk_pair else "VTK not run")
    base_ratio = (f"{base['median_ms'] / this_default['median_ms']:.2f}x faster than "
                  f"{base['build']}'s exact TRC" if base and this_default
                  else "baseline not run")
    lines.append("")
    lines.append(f"TRC with the default early termination, step 0.5, {best_isa or '-'}: "
                 f"{vtk_ratio} (goal 4x), {base_ratio} (goal 2.5x); each ratio from renders "
                 f"alternating with the other renderer's.")
    lines.append("")
    lines.append("| goal | figure | result |")
    lines.append("|---|---|---|")
    # Issue 11: the float32 fast path.
    if vtk and vtk.get("paired_segcast_trc"):
        p = vtk["paired_segcast_trc"]
        speed = vtk["median_ms"] / p["median_ms"]
        lines.append(f"| TRC (default early termination) >= 4x VTK, both at step 0.5 | "
                     f"{speed:.2f}x ({fmt(p['median_ms'])} vs {fmt(vtk['median_ms'])} ms, "
                     f"alternating runs; PSNR {fmt(p.get('psnr'))} vs {fmt(vtk.get('psnr'))} dB) "
                     f"| {verdict(speed >= 4.0)} |")
    else:
        lines.append("| TRC (default early termination) >= 4x VTK, both at step 0.5 | VTK not "
                     "run | - |")
    this_exact = next((r for r in paired if not r["build"].startswith("baseline")
                       and early_stop(r) >= 1.0), None)
    if base and this_default:
        speed = base["median_ms"] / this_default["median_ms"]
        text = (f"{speed:.2f}x ({fmt(this_default['median_ms'])} ms, PSNR "
                f"{fmt(this_default.get('psnr'))} dB vs {base['build']} "
                f"{fmt(base['median_ms'])} ms, PSNR {fmt(base.get('psnr'))} dB")
        if this_exact:
            text += (f"; this build exact: {fmt(this_exact['median_ms'])} ms, "
                     f"{base['median_ms'] / this_exact['median_ms']:.2f}x")
        lines.append(f"| TRC (default early termination) >= 2.5x today's exact TRC | {text}; "
                     f"alternating runs) | {verdict(speed >= 2.5)} |")
    else:
        lines.append("| TRC (default early termination) >= 2.5x today's exact TRC | baseline "
                     "not run | - |")
    trc_fast = one("trc", best_isa) if best_isa else None
    if trc_fast and sample_best and trc_fast.get("msamples_per_s") and sample_best.get("msamples_per_s"):
        share = trc_fast["msamples_per_s"] / sample_best["msamples_per_s"]
        lines.append(f"| TRC samples/s >= 55 % of pure sampling (float lanes, {best_isa}) | "
                     f"{100 * share:.0f} % ({fmt(trc_fast['msamples_per_s'], 1)} vs "
                     f"{fmt(sample_best['msamples_per_s'], 1)} Msamples/s, rows interleaved) | "
                     f"{verdict(share >= 0.55)} |")
    else:
        lines.append("| TRC samples/s >= 55 % of pure sampling | missing | - |")
    step50 = [r for r in at_512 if (r.get("parameters") or {}).get("step") == 50]
    trc50 = one("trc", best_isa, rows_from=step50) if best_isa else None
    if trc50 and trc50.get("ns_per_ray"):
        lines.append(f"| TRC at step 50 <= 30 ns per ray ({best_isa}) | "
                     f"{fmt(trc50['ns_per_ray'], 1)} ns ({fmt(trc50['median_ms'])} ms for "
                     f"{trc50.get('rays')} rays, {trc50.get('samples')} samples) | "
                     f"{verdict(trc50['ns_per_ray'] <= 30.0)} |")
    else:
        lines.append("| TRC at step 50 <= 30 ns per ray | missing | - |")
    trc_exact = one("trc", best_isa, exact=True) if best_isa else None
    if trc_fast and trc_exact and trc_fast.get("max_error") is not None:
        lines.append(f"| default early termination: error within 2^-9 of the exact mode | "
                     f"max error {fmt(trc_fast['max_error'], 4)} vs exact "
                     f"{fmt(trc_exact.get('max_error'), 4)} (PSNR {fmt(trc_fast.get('psnr'))} "
                     f"vs {fmt(trc_exact.get('psnr'))} dB); "
                     f"{fmt(trc_fast['median_ms'])} vs {fmt(trc_exact['median_ms'])} ms | "
                     f"(tests/c/test_render.c checks the bound) |")
    for method, name in (("src", "adaptive SRC (S=3, M=3)"), ("src-fixed", "fixed SRC (n=3)")):
        r = one(method, best_isa) if best_isa else None
        if r and trc_fast:
            lines.append(f"| {name} over TRC, same step, default early termination, "
                         f"{best_isa} | {trc_fast['median_ms'] / r['median_ms']:.2f}x "
                         f"({fmt(r['median_ms'])} vs {fmt(trc_fast['median_ms'])} ms), PSNR "
                         f"{fmt(r.get('psnr'))} vs {fmt(trc_fast.get('psnr'))} dB | "
                         f"(for information) |")
    if vtk and best_trc and vtk.get("psnr") is not None and vtk.get("paired_segcast_trc_steps"):
        # At equal error: of segcast's TRC runs timed in rounds alternating
        # with VTK (the same load for both), the fastest whose PSNR against
        # the reference is at least VTK's.
        fair = [p for p in vtk["paired_segcast_trc_steps"]
                if p.get("psnr") is not None and p["psnr"] >= vtk["psnr"]]
        if fair:
            p = min(fair, key=lambda r: r["median_ms"])
            speed = vtk["median_ms"] / p["median_ms"]
            lines.append(f"| TRC >= 3x faster than VTK at equal or lower error | {speed:.2f}x "
                         f"(TRC step {p['step']:g}: {fmt(p['median_ms'])} ms, PSNR "
                         f"{fmt(p['psnr'])} dB vs VTK step 0.5: {fmt(vtk['median_ms'])} ms, "
                         f"{fmt(vtk['psnr'])} dB; alternating runs) | {verdict(speed >= 3.0)} |")
        else:
            lines.append("| TRC >= 3x faster than VTK at equal or lower error | no TRC step "
                         "reached VTK's error | NOT met |")
    if vtk and best_trc:
        # The TRC timed in rounds alternating with VTK, when there is one:
        # the same load for both.
        paired = vtk.get("paired_segcast_trc")
        trc_ms = paired["median_ms"] if paired else best_trc["median_ms"]
        speed = vtk["median_ms"] / trc_ms
        err_ok = (best_trc.get("psnr") is None and vtk.get("psnr") is not None) or (
            best_trc.get("psnr") is not None and vtk.get("psnr") is not None
            and best_trc["psnr"] >= vtk["psnr"])
        lines.append(f"| TRC at the same step (0.5) against VTK | {speed:.2f}x "
                     f"({fmt(trc_ms)} vs {fmt(vtk['median_ms'])} ms"
                     f"{', alternating runs' if paired else ''}), PSNR "
                     f"{fmt(best_trc.get('psnr'))} vs {fmt(vtk.get('psnr'))} dB "
                     f"| (same step, for information) |")
    else:
        lines.append("| TRC >= 3x faster than VTK at equal or lower error | VTK not run | - |")
    if scalar_trc and best_trc and best_isa in SIMD_ISAS:
        speed = scalar_trc["median_ms"] / best_trc["median_ms"]
        lines.append(f"| SIMD >= 4x scalar for TRC | {speed:.2f}x ({best_isa} "
                     f"{fmt(best_trc['median_ms'])} vs scalar {fmt(scalar_trc['median_ms'])} ms) "
                     f"| {verdict(speed >= 4.0)} |")
    else:
        lines.append("| SIMD >= 4x scalar for TRC | no SIMD TRC figure | - |")
    if src_best and best_trc:
        speed = best_trc["median_ms"] / src_best["median_ms"]
        psnr = src_best.get("psnr")
        lines.append(f"| SRC (S=3, M=3) >= 1.4x TRC, PSNR >= 40 dB vs reference | {speed:.2f}x, "
                     f"PSNR {fmt(psnr)} dB | {verdict(speed >= 1.4 and psnr is not None and psnr >= 40)} |")
    else:
        lines.append("| SRC (S=3, M=3) >= 1.4x TRC, PSNR >= 40 dB vs reference | missing | - |")
    if sample_best and best_trc and best_trc.get("samples") and sample_best.get("samples"):
        # Per sample: TRC's time includes classification and composition, so
        # this bounds its sampling stage from above.
        trc_ns = best_trc["median_ms"] * 1e6 / best_trc["samples"]
        sample_ns = sample_best["median_ms"] * 1e6 / sample_best["samples"]
        ratio = trc_ns / sample_ns
        lines.append(f"| sampling within 1.5x of the microbenchmark | TRC {trc_ns:.2f} ns/sample "
                     f"vs pure sampling {sample_ns:.2f} ns/sample: {ratio:.2f}x | {verdict(ratio <= 1.5)} |")
    else:
        lines.append("| sampling within 1.5x of the microbenchmark | missing | - |")
    return lines


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", required=True)
    ap.add_argument("--md", required=True)
    ap.add_argument("--note", action="append", default=[])
    ap.add_argument("inputs", nargs="*")
    args = ap.parse_args()

    results, versions = [], {}
    for path in args.inputs:
        if not os.path.exists(path):
            args.note.append(f"{os.path.basename(path)}: not produced in this run")
            continue
        with open(path) as f:
            doc = json.load(f)
        if "segcast_version" in doc:
            versions["segcast"] = doc["segcast_version"]
        for r in doc.get("results", []):
            if r.get("vtk_version"):
                versions["vtk"] = r["vtk_version"]
            r["source"] = os.path.basename(path)
            results.append(r)

    meta = {
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "cpu": cpu_model(), "cores": os.cpu_count(), "git_revision": git_revision(),
        "versions": versions, "notes": args.note,
    }
    with open(args.json + ".tmp", "w") as f:
        json.dump({"meta": meta, "results": results}, f, indent=1)
        f.write("\n")
    os.replace(args.json + ".tmp", args.json)

    md = ["# segcast benchmark", "",
          f"- date: {meta['date']}",
          f"- CPU: {meta['cpu']} ({meta['cores']} cores online)",
          f"- git revision: {meta['git_revision']}",
          f"- versions: " + ", ".join(f"{k} {v}" for k, v in sorted(versions.items())),
          "- timing: median and min-max of the timed renders after one warm-up, render call "
          "only (segcast stats.render_ms; VTK Render()); errors on RGB over black against the "
          "scene's reference, segcast TRC at step 1/16 (docs/scenes.md)",
          "- the method `sample` is the sampling microbenchmark: TRC's rays and lattice, "
          "trilinear sampling only (its error columns are empty)", ""]
    md += [f"- note: {n}" for n in args.note]
    loads = {}
    for r in results:
        if r.get("load_ms") is not None:
            loads.setdefault(r["scene"], r["load_ms"])
    md += ["", "## Goals", ""] + goals(results)
    mode_lines = modes(results)
    if mode_lines:
        md += ["", "## Shading, MIP, back to front (ch2-anterior 512x512, step 0.5)", ""] + mode_lines
    md += ["", "## All figures", ""] + table(results)
    md += ["", "Scene load (reading or generating the volume, TF, camera), not in any frame "
           "time: " + ", ".join(f"{k} {v:.0f} ms" for k, v in loads.items()) + "."]
    with open(args.md + ".tmp", "w") as f:
        f.write("\n".join(md) + "\n")
    os.replace(args.md + ".tmp", args.md)
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    sys.exit(main())
