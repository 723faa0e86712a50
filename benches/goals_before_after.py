#!/usr/bin/env python3
"""Issue 10's goal problems, each flown by an old binary on its own tree's file and by this
tree's binary on this tree's file, interleaved over repetitions so that machine load hits them
alike; prints the Markdown table of results/BENCHMARKS.md's first section.

    git archive <old commit> problems | tar -x -C /tmp/old_tree   # and build its binary
    python3 benches/goals_before_after.py /tmp/old_ascent /tmp/old_tree

REPS (default 7) sets the repetitions; ALL=1 runs every shipped optimization, not only the goal
problems. A file the old tree does not have is run "after" only.
"""
import json, os, statistics, subprocess, sys, tempfile
from pathlib import Path

here = Path(__file__).resolve().parent.parent
old_bin, old_tree = sys.argv[1], Path(sys.argv[2])
new_bin = str(here / "target/release/ascent")
reps = int(os.environ.get("REPS", "7"))
names = ["delta_iii_dp", "minotaur_v_mto_dp", "orbit_raise_dp", "orbit_raise_polynomial",
         "delta_iii", "flat_earth_linear_tangent_law", "minotaur_v_mto"]
if os.environ.get("ALL"):
    # Every shipped optimization.
    names = sorted(str(p.relative_to(here / "problems"))[:-5]
                   for p in (here / "problems").rglob("*.toml")
                   if "\n[optimize]" in "\n" + p.read_text())
cases = []
for n in names:
    old = old_tree / "problems" / f"{n}.toml"
    if old.exists():
        cases.append((n, "before", old_bin, old))
    cases.append((n, "after", new_bin, here / "problems" / f"{n}.toml"))
runs = {}
with tempfile.TemporaryDirectory() as tmp:
    for _ in range(reps):
        for (n, label, exe, f) in cases:
            for threads in (1, 2):
                out = Path(tmp) / f"{n}_{label}_{threads}"
                env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
                subprocess.run([exe, "optimize", str(f), "--out", str(out), "--quiet"],
                               env=env, capture_output=True)
                o = json.loads((out / "summary.json").read_text())["optimization"]
                runs.setdefault((n, label, threads), []).append(o)
print("| problem | | status | iterations | flights | wall, 1 thread | wall, 2 threads: min, median, max | speed-up | per flight, 2 threads |")
print("|---|---|---|---:|---:|---:|---:|---:|---:|")
for (n, label, _, _) in cases:
    one, two = runs[(n, label, 1)], runs[(n, label, 2)]
    w1 = statistics.median(o["wall_time_s"] for o in one)
    w2s = sorted(o["wall_time_s"] for o in two)
    w2 = statistics.median(w2s)
    o = two[0]
    print(f"| {n} | {label} | {o['status']} | {o['iterations']} | {o['function_evaluations']:,} "
          f"| {w1:.3f} s | {w2s[0]:.3f}, **{w2:.3f}**, {w2s[-1]:.3f} s | {w1 / w2:.2f} "
          f"| {1000 * w2 / o['function_evaluations']:.3f} ms |")
