#!/usr/bin/env python3
# Usage (from the repository root): python3 bench/seed_pair.py BIN_A BIN_B [RUNS]
# Interleaved timing of two circuitc binaries on the seed run: wall and CPU (user+sys) per run.
import os, resource, statistics, subprocess, sys, time
bins = sys.argv[1:3]
n = int(sys.argv[3]) if len(sys.argv) > 3 else 15
args = ["run", "models/heart_lung.yaml"]
res = {b: ([], []) for b in bins}
for i in range(n):
    for b in bins:
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([b] + args, check=True, stdout=subprocess.DEVNULL)
        t1 = time.perf_counter()
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        res[b][0].append(t1 - t0)
        res[b][1].append((r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime))
for b in bins:
    w, c = res[b]
    print(f"{b}: wall median {statistics.median(w)*1000:.1f} ms (min {min(w)*1000:.1f}), CPU median {statistics.median(c)*1000:.1f} ms (min {min(c)*1000:.1f}), n={n}")
