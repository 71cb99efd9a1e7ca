"""Fit two parameters of the seed circuit to target metrics with scipy.optimize.

The targets are the metrics of the circuit at known parameter values (RV.Emax = 0.55 mmHg/ml,
pulmonary.R = 0.2 mmHg s/ml), so the fit has a right answer to find. Residuals are relative;
the Jacobian's finite differences are run together by Model.evaluate (one row per parameter,
in parallel), the residual itself by Model.run.

    python examples/python/fit_scipy.py
"""

import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

import circuitc

ROOT = Path(__file__).resolve().parents[2]
NAMES = ["RV.Emax", "pulmonary.R"]
TRUE = np.array([0.55, 0.2])
START = np.array([1.2, 0.08])
METRICS = ["RVSP", "PASP", "PADP", "RVEF", "mPAP"]


def main():
    model = circuitc.load(ROOT / "models" / "heart_lung.yaml")
    truth = model.run(set=dict(zip(NAMES, TRUE)), waveforms=False).metrics
    target = np.array([truth[m] for m in METRICS])
    print("targets: " + ", ".join(f"{m} = {v:.3f} {model.run(waveforms=False).units[m]}" for m, v in zip(METRICS, target)))

    def residuals(x):
        Y, status = model.evaluate(NAMES, [x], metrics=METRICS)
        if status[0]:
            return np.full(len(METRICS), 1e3)  # a failed run: far from any target
        return Y[0] / target - 1

    def jacobian(x, step=1e-3):
        # Forward differences, all parameters at once.
        h = step * np.abs(x)
        rows = np.vstack([x] + [x + np.eye(len(x))[i] * h[i] for i in range(len(x))])
        Y, status = model.evaluate(NAMES, rows, metrics=METRICS)
        r = Y / target - 1
        return ((r[1:] - r[0]) / h[:, None]).T

    t = time.perf_counter()
    fit = least_squares(residuals, START, jac=jacobian, bounds=([0.1, 0.01], [3.0, 1.0]), xtol=1e-10, ftol=1e-10)
    elapsed = time.perf_counter() - t
    print(f"least_squares: {fit.nfev} residuals, {fit.njev} Jacobians in {elapsed:.1f} s; {fit.message}")
    for n, s, v, want in zip(NAMES, START, fit.x, TRUE):
        print(f"  {n:<12} start {s:.4f}  fitted {v:.5f}  true {want:.5f}")
    # The metrics are read at periodic steady state (tolerance 1e-5), so the fit recovers the
    # true values to about that accuracy.
    err = np.abs(fit.x / TRUE - 1).max()
    print(f"largest relative error {err:.1e}")
    sys.exit(0 if err < 1e-3 else 1)


if __name__ == "__main__":
    main()
