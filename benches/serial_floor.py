#!/usr/bin/env python3
"""Where each shipped optimization's time goes on 1 thread (`optimization.timing` of
summary.json, the fastest of REPS runs, default 5), and the serial floor: the share no second
thread can take (setup, the QPs, the output flight and the rest). "bound" is the speed-up on 2
threads if everything else were shared perfectly, 1 / (floor + (1 - floor) / 2); "bound, trials
a chain" counts the line search's trials as serial too (a trial's own flight is one thread's, and
a neighbour flown beside it is a derivative's), 1 / (floor + evaluations + derivatives / 2).
Prints the Markdown table of results/BENCHMARKS.md.

    python3 benches/serial_floor.py
"""
import json, os, subprocess, tempfile
from pathlib import Path

here = Path(__file__).resolve().parent.parent
exe = str(here / "target/release/ascent")
reps = int(os.environ.get("REPS", "5"))
files = sorted(p for p in (here / "problems").rglob("*.toml")
               if "\n[optimize]" in "\n" + p.read_text())
parts = ["setup_s", "evaluations_s", "derivatives_s", "qp_s", "final_flight_s", "other_s"]
print("| problem | iterations | flights | wall, 1 thread | setup | evaluations | derivatives "
      "| QP | output flight | other | serial floor | bound | bound, trials a chain |")
print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
with tempfile.TemporaryDirectory() as tmp:
    for f in files:
        best = None
        for _ in range(reps):
            out = Path(tmp) / "out"
            env = dict(os.environ, RAYON_NUM_THREADS="1")
            subprocess.run([exe, "optimize", str(f), "--out", str(out), "--quiet"],
                           env=env, capture_output=True)
            o = json.loads((out / "summary.json").read_text())["optimization"]
            if best is None or o["wall_time_s"] < best["wall_time_s"]:
                best = o
        w, t = best["wall_time_s"], best["timing"]
        share = {k: t[k] / w for k in parts}
        floor = sum(share[k] for k in ["setup_s", "qp_s", "final_flight_s", "other_s"])
        name = str(f.relative_to(here / "problems"))[:-5]
        cells = " | ".join(f"{100 * share[k]:.0f} %" for k in parts)
        print(f"| {name} | {best['iterations']} | {best['function_evaluations']:,} | {w:.3f} s "
              f"| {cells} | {100 * floor:.0f} % | {1 / (floor + (1 - floor) / 2):.2f} "
              f"| {1 / (floor + share['evaluations_s'] + share['derivatives_s'] / 2):.2f} |")
