#!/usr/bin/env python3
"""Side-by-side metric table of JSON outputs (python_reference.py or `circuitc run --json`).

    python3 compare.py REF.json OTHER.json [MORE.json ...]

Prints each metric for every file and, for every file after the first, the relative
difference |x - ref| / |ref|; the last line gives the largest one per file.
"""
import json
import sys

from python_reference import METRIC_ORDER


def load(path):
    with open(path) as f:
        return json.load(f)["metrics"]


def main(paths):
    runs = [load(p) for p in paths]
    ref = runs[0]
    names = [p.rsplit("/", 1)[-1] for p in paths]
    print("| metric | " + " | ".join(names) + " | " + " | ".join(f"rel.diff {n}" for n in names[1:]) + " |")
    print("|---" * (2 * len(runs)) + "|")
    worst = [(0.0, "")] * len(runs)
    for m in METRIC_ORDER:
        row = [f"{r[m]:.4f}" for r in runs]
        diffs = []
        for i, r in enumerate(runs[1:], 1):
            d = abs(r[m] - ref[m]) / abs(ref[m])
            diffs.append(f"{d:.1e}")
            if d > worst[i][0]:
                worst[i] = (d, m)
        print(f"| {m} | " + " | ".join(row) + " | " + " | ".join(diffs) + " |")
    for i in range(1, len(runs)):
        print(f"max rel. diff {names[i]} vs {names[0]}: {worst[i][0]:.2e} ({worst[i][1]})")


if __name__ == "__main__":
    main(sys.argv[1:])
