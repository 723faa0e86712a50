#!/usr/bin/env python3
"""Every shipped optimization with 1 and 2 rayon threads, interleaved over binaries and
repetitions so that machine load hits them alike; prints the medians of `wall_time_s` as the
Markdown table of results/BENCHMARKS.md.

    python3 benches/interleaved_optimize.py after=target/release/ascent before=/tmp/old/ascent

Each NAME=BINARY runs the problems/ files it can load (a file with keys it does not know is
skipped for it). REPS (default 3) sets the repetitions.
"""
import json, os, statistics, subprocess, sys, tempfile
from pathlib import Path

root = Path(__file__).resolve().parent.parent / "problems"
files = sorted(p for p in list(root.glob("*.toml")) + list(root.glob("templates/*.toml"))
               if "[optimize" in p.read_text())
bins = dict(a.split("=", 1) for a in sys.argv[1:]) or {"ascent": "target/release/ascent"}
reps = int(os.environ.get("REPS", "3"))
runs = {}
with tempfile.TemporaryDirectory() as tmp:
    for _ in range(reps):
        for f in files:
            for name, exe in bins.items():
                for threads in (1, 2):
                    out = Path(tmp) / f"{name}_{f.stem}_{threads}"
                    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
                    subprocess.run([exe, "optimize", str(f), "--out", str(out), "--quiet"],
                                   env=env, capture_output=True)
                    try:
                        o = json.loads((out / "summary.json").read_text())["optimization"]
                    except (OSError, KeyError, ValueError):
                        continue
                    runs.setdefault((f, name, threads), []).append(o)
print("| problem | | status | iterations | flights | KKT | wall, 1 thread | wall, 2 threads | speed-up | per flight, 2 threads |")
print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|")
for f in files:
    first = True
    for name in bins:
        one, two = runs.get((f, name, 1)), runs.get((f, name, 2))
        if not one or not two:
            continue
        w1 = statistics.median(o["wall_time_s"] for o in one)
        w2 = statistics.median(o["wall_time_s"] for o in two)
        o = two[0]
        label = str(f.relative_to(root).with_suffix("")) if first else ""
        first = False
        print(f"| {label} | {name} | {o['status']} | {o['iterations']} | {o['function_evaluations']:,} "
              f"| {o['kkt_optimality']:.1e} | {w1:.3f} s | {w2:.3f} s | {w1 / w2:.2f} "
              f"| {1000 * w2 / o['function_evaluations']:.3f} ms |")
