#!/usr/bin/env python3
"""What the machine itself lets 2 threads gain: each repetition runs a shipped optimization on
1 thread alone, then two copies of it at once (each on 1 thread, separate processes, nothing
shared but the machine), and takes the ratio of the pair's mean solver time (`wall_time_s`) to
the lone run's. A ratio of 1 means two flights at once run as fast as one; above 1, the cores
slow each other (shared cache and memory, the host), and no schedule reaches 2 / ratio.
Prints per file the median ratio with its quartiles and that ceiling.

    N=11 python3 benches/machine_pairs.py [BINARY] [problems/x.toml ...]
"""
import json, os, statistics, subprocess, sys, tempfile
from pathlib import Path

here = Path(__file__).resolve().parent.parent
exe = sys.argv[1] if len(sys.argv) > 1 else str(here / "target/release/ascent")
files = sys.argv[2:] or [str(here / "problems" / f) for f in
                         ("delta_iii.toml", "leo_meo_electric.toml", "orbit_raise_dp.toml")]
n = int(os.environ.get("N", "11"))
env = dict(os.environ, RAYON_NUM_THREADS="1")


def start(out):
    return subprocess.Popen([exe, "optimize", f, "--quiet", "--out", str(out)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def wall(out):
    return json.loads((out / "summary.json").read_text())["optimization"]["wall_time_s"]


print("| problem | pair / alone, median | quartiles | ceiling |")
print("|---|---:|---:|---:|")
with tempfile.TemporaryDirectory() as tmp:
    a, b = Path(tmp) / "a", Path(tmp) / "b"
    for f in files:
        ratios = []
        for _ in range(n):
            start(a).wait()
            alone = wall(a)
            pa, pb = start(a), start(b)
            pa.wait(), pb.wait()
            ratios.append((wall(a) + wall(b)) / 2 / alone)
        q = statistics.quantiles(ratios, n=4)
        m = statistics.median(ratios)
        name = str(Path(f).resolve().relative_to(here / "problems"))[:-5]
        print(f"| {name} | {m:.3f} | [{q[0]:.3f}, {q[2]:.3f}] | {2 / m:.2f} |", flush=True)
