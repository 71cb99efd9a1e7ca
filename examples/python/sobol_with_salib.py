"""Sobol indices of the lung-resection model with SALib on circuitc's Model.evaluate, next to
`circuitc run models/lung_resection.yaml --study sobol --samples N` (its own design and
estimators), each index with its confidence interval.

    python examples/python/sobol_with_salib.py            # N = 256: 256 x 7 = 1,792 runs each
    python examples/python/sobol_with_salib.py --samples 1024

The two designs differ (SALib's Sobol' sequence and circuitc's scrambled one), so the indices
are two estimates of the same quantities: the script reports, for each metric and parameter,
whether the two intervals overlap, and exits 1 if any first-order or total index disagrees
beyond them.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from SALib.analyze import sobol as sobol_analyze
from SALib.sample import sobol as sobol_sample

import circuitc

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "models" / "lung_resection.yaml"
# The study's `sobol:` settings (models/lung_resection.yaml): parameters, ranges, metrics and
# solver overrides.
PARAMS = {
    "pulmonary.C": [0.667, 13.333],
    "pulmonary.Za": [7.5e-4, 4.5e-2],
    "pulmonary.R": [0.0375, 0.375],
    "RV.Emax": [0.2, 2],
    "RV.Emin": [0.01, 0.16],
}
METRICS = ["LVSP", "LVEDV", "LVESV", "LVSV", "LVEF", "RVSP", "PASP", "PADP", "RVEDV", "RVESV", "RVSV", "RVEF"]
SOLVER = {"simulation.rtol": "1e-4", "simulation.atol": "1e-6", "simulation.steady_tol": "1e-4"}


def cli_bin():
    for p in [os.environ.get("CIRCUITC_BIN"), ROOT / "target/release/circuitc", ROOT / "target/debug/circuitc"]:
        if p and Path(p).exists():
            return str(p)
    sys.exit("build the command line first: cargo build --release -p circuitc")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=256, help="base sample count N (a power of two)")
    args = ap.parse_args()
    n = args.samples
    problem = {"num_vars": len(PARAMS), "names": list(PARAMS), "bounds": list(PARAMS.values())}

    # SALib: Saltelli's scheme, N (D + 2) rows, run by circuitc in parallel; each AB_i row
    # starts from its A row's orbit (one parameter away), as circuitc's own study does.
    X = sobol_sample.sample(problem, n, calc_second_order=False, seed=1)
    model = circuitc.load(STUDY)
    t = time.perf_counter()
    warm = circuitc.saltelli_warm_from(len(X), len(PARAMS), second_order=False)
    Y, status = model.evaluate(problem["names"], X, metrics=METRICS, set=SOLVER, warm_from=warm)
    print(f"SALib design: {len(X)} runs in {time.perf_counter() - t:.1f} s, {int(status.sum())} failed")
    if status.any():
        # SALib's estimators need every row; a failed row (none in these ranges) would be
        # dropped with its whole Saltelli block.
        sys.exit("some rows failed: " + "; ".join(m for m in model.last_messages if m)[:500])
    salib = {m: sobol_analyze.analyze(problem, Y[:, j], calc_second_order=False, seed=1) for j, m in enumerate(METRICS)}

    # circuitc's own Sobol study at the same N.
    with tempfile.TemporaryDirectory() as out:
        t = time.perf_counter()
        p = subprocess.run(
            [cli_bin(), "run", str(STUDY), "--study", "sobol", "--samples", str(n), "--out", out, "--json"],
            capture_output=True,
            text=True,
        )
        if p.returncode != 0:
            sys.exit(p.stderr)
        print(f"circuitc --study sobol: {time.perf_counter() - t:.1f} s")
        cli = json.loads(p.stdout)

    bad = 0
    print(f"\nN = {n}; S1 and ST as SALib [95 % interval] | circuitc [interval]")
    for m in METRICS:
        ix = cli["indices"][m]
        for i, name in enumerate(problem["names"]):
            line = []
            for key in ("S1", "ST"):
                s = salib[m][key][i]
                c = salib[m][f"{key}_conf"][i]
                # circuitc's `_conf` is the interval's half-width, as SALib's.
                v, cc = ix[name][key], ix[name][f"{key}_conf"]
                lo, hi = v - cc, v + cc
                overlap = max(s - c, lo) <= min(s + c, hi)
                bad += not overlap
                line.append(f"{key} {s:6.3f} [{s - c:6.3f}, {s + c:6.3f}] | {v:6.3f} [{lo:6.3f}, {hi:6.3f}]{'' if overlap else ' DISAGREE'}")
            print(f"  {m:<6} {name:<13} " + "   ".join(line))
    print(f"\n{bad} of {2 * len(METRICS) * len(PARAMS)} intervals do not overlap")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
