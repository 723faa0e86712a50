#!/usr/bin/env python3
"""Each shipped optimization's speed-up from 1 to 2 threads, taken pair by pair: each repetition
runs the file on 1 and on 2 threads back to back (in alternating order), so that the machine's
drift over the minutes of a run hits both alike, and the ratio of their solver times
(`wall_time_s`) is taken per pair. Prints the Markdown table of results/BENCHMARKS.md: per file,
the median ratio with its quartiles, and the median solver times on 1 and on 2 threads.

    N=21 python3 benches/speedups.py [BINARY] [problems/x.toml ...]
"""
import json, os, statistics, subprocess, sys, tempfile
from pathlib import Path

here = Path(__file__).resolve().parent.parent
exe = sys.argv[1] if len(sys.argv) > 1 else str(here / "target/release/ascent")
files = [Path(f) for f in sys.argv[2:]] or sorted(
    p for p in (here / "problems").rglob("*.toml") if "\n[optimize]" in "\n" + p.read_text())
n = int(os.environ.get("N", "21"))
print("| problem | speed-up, median | quartiles | 1 thread | 2 threads |")
print("|---|---:|---:|---:|---:|")
with tempfile.TemporaryDirectory() as tmp:
    for f in files:
        walls = {1: [], 2: []}
        for k in range(n):
            for t in ((1, 2) if k % 2 == 0 else (2, 1)):
                out = Path(tmp) / str(t)
                env = dict(os.environ, RAYON_NUM_THREADS=str(t))
                subprocess.run([exe, "optimize", str(f), "--quiet", "--out", str(out)],
                               env=env, capture_output=True)
                o = json.loads((out / "summary.json").read_text())["optimization"]
                walls[t].append(o["wall_time_s"])
        r = sorted(a / b for a, b in zip(walls[1], walls[2]))
        q = statistics.quantiles(r, n=4)
        name = str(f.resolve().relative_to(here / "problems"))[:-5]
        print(f"| {name} | {statistics.median(r):.2f} | [{q[0]:.2f}, {q[2]:.2f}] "
              f"| {1000 * statistics.median(walls[1]):.1f} ms | {1000 * statistics.median(walls[2]):.1f} ms |",
              flush=True)
