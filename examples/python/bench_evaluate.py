"""Per-sample cost of Model.evaluate against the command line's batch engine, on the same rows.

The command line runs `models/lung_resection.yaml --study sobol --samples N` (N (5 + 2) rows)
and reports its rate; the rows it ran are read back from its chunks (circuitc.read_batch) and
run again through Model.evaluate with the study's solver settings and its warm starts (each
AB_i row from its A row's orbit, `circuitc.saltelli_warm_from`), which must give the same
outputs row for row. Both on the same thread count, interleaved, REPEAT times each; medians.

    python examples/python/bench_evaluate.py [N] [REPEAT] [THREADS]     # defaults 64 5 1

Printed: wall time per row (the CLI's as its batch reports it) and CPU time per row (the CLI
process's whole user+sys time, start-up and file writing included), which a loaded machine
disturbs less.
"""

import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import circuitc
from sobol_with_salib import METRICS, PARAMS, SOLVER, STUDY, cli_bin


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def cli_run(bin, n, threads, out):
    """Seconds per row: (the batch's own wall time, the whole process's CPU time)."""
    cpu = children_cpu()
    p = subprocess.run(
        [bin, "run", str(STUDY), "--study", "sobol", "--samples", str(n), "--out", out, "--threads", str(threads), "--overwrite"],
        capture_output=True,
        text=True,
    )
    if p.returncode != 0:
        sys.exit(p.stderr)
    # "sobol: R rows, R run now, ..., X simulations/s; results in ..." (the batch's own time).
    rate = float(re.search(r"([0-9.]+) simulations/s", p.stderr).group(1))
    rows = n * (len(PARAMS) + 2)
    return 1.0 / rate, (children_cpu() - cpu) / rows


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 64
    repeat = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    threads = int(sys.argv[3]) if len(sys.argv) > 3 else 1
    bin = cli_bin()
    model = circuitc.load(STUDY)
    names = list(PARAMS)
    cli_s, py_s, cli_cpu, py_cpu = [], [], [], []
    with tempfile.TemporaryDirectory() as out:
        wall, cpu = cli_run(bin, n, threads, out)
        cli_s.append(wall)
        cli_cpu.append(cpu)
        rows = circuitc.read_batch(Path(out) / "sobol")
        X = np.column_stack([np.asarray(rows[k]) for k in names])
        want = np.column_stack([np.asarray(rows[m]) for m in METRICS])
        warm = circuitc.saltelli_warm_from(len(X), len(names), second_order=False)
        Y, status = model.evaluate(names, X, metrics=METRICS, set=SOLVER, threads=threads, warm_from=warm)
        same = np.array_equal(Y, want, equal_nan=True)
        print(f"{len(X)} rows; evaluate equal to the CLI's chunks row for row: {same}")
        for _ in range(repeat):
            t, c = time.perf_counter(), time.process_time()
            model.evaluate(names, X, metrics=METRICS, set=SOLVER, threads=threads, warm_from=warm)
            py_s.append((time.perf_counter() - t) / len(X))
            py_cpu.append((time.process_time() - c) / len(X))
            wall, cpu = cli_run(bin, n, threads, out)
            cli_s.append(wall)
            cli_cpu.append(cpu)
    c, p = statistics.median(cli_s), statistics.median(py_s)
    cc, pc = statistics.median(cli_cpu), statistics.median(py_cpu)
    print(f"per sample on {threads} thread(s), median of {len(cli_s)} CLI and {len(py_s)} evaluate runs (wall; CPU):")
    print(f"  CLI batch engine   {c * 1e3:8.3f} ms   {cc * 1e3:8.3f} ms CPU (the whole process)")
    print(f"  Model.evaluate     {p * 1e3:8.3f} ms   {pc * 1e3:8.3f} ms CPU   ({100 * (p / c - 1):+.1f} % wall, {100 * (pc / cc - 1):+.1f} % CPU)")
    sys.exit(0 if same else 1)


if __name__ == "__main__":
    main()
