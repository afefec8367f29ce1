#!/usr/bin/env python3
"""Two `conduit` binaries' kernels side by side: alternating runs, medians.

Usage: bench_pair.py OLD NEW ROUNDS ["ARGS;ARGS;..."]

Each round runs every configuration (`conduit --json bench ARGS --rounds 1`) with both binaries,
the order swapped every round, and prints each configuration's median MLUPS and NEW / OLD. Without
the fourth argument, the configurations of docs/performance.md ("What the build compiles").
"""
import json, subprocess, sys, statistics
A, B, rounds = sys.argv[1], sys.argv[2], int(sys.argv[3])
configs = sys.argv[4].split(";") if len(sys.argv) > 4 else [
    "--n 1024", "--n 1024 --streaming two-lattice", "--n 1024 --operator trt",
    "--n 1024 --operator kbc", "--n 1024 --operator entropic", "--n 1024 --operator entropic --equilibrium product",
    "--n 2048 --precision f32", "--n 2048 --precision f32 --storage f16", "--n 1024 --storage f32",
    "--n 256", "--n 256 --operator kbc", "--n 1024 --kernel scalar",
    "--lattice d3q19 --n 128", "--lattice d3q19 --n 128 --operator entropic", "--lattice d3q27 --n 96", "--lattice d3q19 --n 24",
]
res = {c: {A: [], B: []} for c in configs}
for r in range(rounds):
    for c in configs:
        for exe in ((A, B) if r % 2 == 0 else (B, A)):
            out = subprocess.run([exe, "--json", "bench", *c.split(), "--rounds", "1"], capture_output=True, text=True)
            d = json.loads(out.stdout.strip().splitlines()[-1])
            res[c][exe].append(d["mlups"])
print(f"{'config':58s} {'base':>8s} {'new':>8s} {'new/base':>8s}")
for c in configs:
    a, b = statistics.median(res[c][A]), statistics.median(res[c][B])
    print(f"{c:58s} {a:8.1f} {b:8.1f} {b/a:8.3f}")
