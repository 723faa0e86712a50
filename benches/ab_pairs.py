#!/usr/bin/env python3
"""Two binaries on the same problem files, paired: each repetition runs both (in alternating
order) on 2 and on 1 thread, and the ratio of their solver times (`wall_time_s`) is taken pair
by pair, so that the machine's drift over the minutes of a run (20 % here) cancels. Prints, per
file, the median ratio new / old on 2 threads with its quartiles, the median on 1 thread, and
each binary's median speed-up from 1 to 2 threads.

    N=11 python3 benches/ab_pairs.py OLD_BINARY NEW_BINARY problems/*.toml ...
"""
import json, os, statistics, subprocess, sys, tempfile
from pathlib import Path

old, new, files = sys.argv[1], sys.argv[2], sys.argv[3:]
n = int(os.environ.get("N", "11"))
bins = [("old", old), ("new", new)]
with tempfile.TemporaryDirectory() as tmp:
    for f in files:
        res = {}
        for k in range(n):
            for t in (2, 1):
                for name, exe in (bins if k % 2 == 0 else bins[::-1]):
                    out = Path(tmp) / f"{name}{t}"
                    env = dict(os.environ, RAYON_NUM_THREADS=str(t))
                    subprocess.run([exe, "optimize", f, "--quiet", "--out", str(out)],
                                   env=env, capture_output=True)
                    o = json.loads((out / "summary.json").read_text())["optimization"]
                    res.setdefault((name, t), []).append(o["wall_time_s"])
        r2 = sorted(a / b for a, b in zip(res[("new", 2)], res[("old", 2)]))
        r1 = [a / b for a, b in zip(res[("new", 1)], res[("old", 1)])]
        speedup = lambda name: statistics.median(
            a / b for a, b in zip(res[(name, 1)], res[(name, 2)]))
        print(f"{f}: 2 threads new/old {statistics.median(r2):.3f} "
              f"[{r2[len(r2) // 4]:.3f}, {r2[3 * len(r2) // 4]:.3f}], "
              f"1 thread {statistics.median(r1):.3f}, "
              f"speed-up old {speedup('old'):.2f} new {speedup('new'):.2f}", flush=True)
