#!/usr/bin/env python3
"""paired.py -- this build's TRC against a baseline build's, in alternating
rounds (make bench; Python standard library only).

The goal "TRC with the default early termination >= 2.5x today's exact TRC"
compares two binaries, which segcast-bench alone cannot time side by side.
Each round runs, one after the other on the headline scene ch2-anterior:
this build's TRC with the default early_stop and with early_stop = 1 (the
exact mode), and the baseline build's TRC (its default, early_stop = 1).
Every run is segcast-bench (this build) or `segcast bench` (the baseline,
whose user tool still had the benchmark) with the same threads, repeat and reference
cache, so each reports the median of its renders after a warm-up and the
error against the same reference; a round alternates the builds so that a
load that changes during the run (a shared machine) weighs on all of them.
The JSON has one result per configuration: the median of its round medians,
the min and max over all rounds, and the error of its first round.

usage: paired.py --bench BIN --baseline BIN --baseline-name REV [--rounds N]
                 [--threads N] [--repeat N] [--cache-dir DIR] --json OUT

--bench is this build's segcast-bench; --baseline the baseline's segcast,
run as `segcast bench`.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile


def bench(command, args, extra):
    """One bench run of TRC on ch2-anterior: its results (one per early_stop).
    command: the program and its first words ([segcast-bench] or [segcast, "bench"])."""
    fd, out = tempfile.mkstemp(suffix=".json")
    os.close(fd)
    cmd = command + ["--scene", "ch2-anterior", "--method", "trc", "--step", "0.5",
           "--threads", str(args.threads), "--repeat", str(args.repeat),
           "--cache-dir", args.cache_dir, "--json", out] + extra
    try:
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        with open(out) as f:
            return json.load(f)["results"]
    finally:
        os.unlink(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bench", required=True, help="this build's segcast-bench")
    ap.add_argument("--baseline", required=True, help="the baseline's segcast (has `bench`)")
    ap.add_argument("--baseline-name", required=True, help="the baseline's git revision")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--cache-dir", default="build/bench-cache")
    ap.add_argument("--json", required=True)
    args = ap.parse_args()

    runs = {}  # (build, early_stop) -> the round results
    for _ in range(max(1, args.rounds)):
        for r in bench([args.bench], args, ["--early-stop", "default,1"]):
            runs.setdefault(("this build", r["parameters"]["early_stop"]), []).append(r)
        for r in bench([args.baseline, "bench"], args, []):
            # The baseline knows no early_stop option: its default was 1.
            runs.setdefault((f"baseline {args.baseline_name}", 1.0), []).append(r)

    results = []
    for (build, early_stop), rounds in runs.items():
        first = dict(rounds[0])
        first["parameters"] = dict(first["parameters"], early_stop=early_stop)
        first.update(
            build=build, paired_rounds=len(rounds),
            median_ms=statistics.median(r["median_ms"] for r in rounds),
            min_ms=min(r["min_ms"] for r in rounds), max_ms=max(r["max_ms"] for r in rounds),
            round_medians_ms=[r["median_ms"] for r in rounds])
        first["msamples_per_s"] = first["samples"] / (first["median_ms"] * 1e3)
        results.append(first)
    with open(args.json + ".tmp", "w") as f:
        json.dump({"tool": "paired.py", "results": results}, f, indent=1)
        f.write("\n")
    os.replace(args.json + ".tmp", args.json)
    for r in results:
        print(f"paired: {r['build']} TRC early_stop {r['parameters']['early_stop']:g} "
              f"({r['isa']}): {r['median_ms']:.1f} ms (rounds {r['round_medians_ms']}), "
              f"PSNR {r['psnr']} dB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
