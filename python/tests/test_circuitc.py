"""The Python package against the command line and against itself through other paths."""

import json
import math
import os
import subprocess
import threading
import time

import numpy as np
import pytest

import circuitc
from conftest import RC

SEED = "models/heart_lung.yaml"


def cli_json(bin, root, *args):
    p = subprocess.run([bin, "run", *args, "--json"], cwd=root, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def test_seed_metrics_equal_the_cli(circuitc_bin, root):
    # Independent reference: the command-line program's own run, read from its JSON.
    want = cli_json(circuitc_bin, root, SEED)
    got = circuitc.load(root / SEED).run()
    assert got.converged is True and want["converged"] is True
    assert got.cycles == want["cycles"]
    assert list(got.metrics) == list(want["metrics"])
    for k, v in want["metrics"].items():
        assert got.metrics[k] == v, k
    assert got.solver["steps"] == want["solver"]["steps"]
    assert got.units["LVEF"] == "%" and got.units["CO"] == "l/min" and got.units["LVEDV"] == "ml"


def test_overrides_and_fixed_cycles_equal_the_cli(circuitc_bin, root):
    want = cli_json(circuitc_bin, root, SEED, "--cycles", "11", "--set", "RV.Emax=0.4 mmHg/ml", "--set", "T=0.9 s")
    got = circuitc.load(str(root / SEED)).run(set={"RV.Emax": "0.4 mmHg/ml", "T": "0.9 s"}, cycles=11)
    assert got.cycles == 11 and got.mode == "fixed_cycles"
    assert got.metrics == want["metrics"]


def test_waveforms_are_the_final_cycle_of_the_cli(circuitc_bin, root, tmp_path):
    out = tmp_path / "seed"
    p = subprocess.run([circuitc_bin, "run", SEED, "--cycles", "3", "--out", str(out)], cwd=root, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    pd = pytest.importorskip("pandas")
    want = pd.read_csv(out / "waveforms.csv")
    got = circuitc.load(root / SEED).run(cycles=3).waveforms
    assert list(got.columns) == list(want.columns)
    assert len(got) == len(want)
    # The CSV holds shortest round-trip text: the same doubles.
    np.testing.assert_array_equal(got.to_numpy(), want.to_numpy())
    # The final cycle of a 0.8 s period, sampled every 0.5 ms.
    assert got["t"].iloc[0] == pytest.approx(1.6) and got["t"].iloc[-1] == pytest.approx(2.4)


def test_steady_state_of_the_rc_circuit_is_analytic():
    r = circuitc.load(RC).run()
    assert r.converged
    # mean P = R * mean Q = 2 * 10 mmHg.
    assert r.metrics["mAP"] == pytest.approx(20.0, rel=1e-6)


def test_parameters_and_states():
    m = circuitc.load(RC)
    p = m.parameters()
    rows = {k: (p.loc[k, "value"], p.loc[k, "unit"]) for k in p.index} if hasattr(p, "loc") else p
    assert rows["R1.R"][0] == 2.0 and rows["C1.C"][0] == 0.5 and rows["T"][0] == 1.0
    assert "mmHg" in rows["R1.R"][1]
    # A global parameter carries the unit it was written in, as internal units.
    assert rows["T"][1] == "s"
    # One state, the compliance's pressure, from its `init`.
    assert m.states() == [("C1.P", 20.0)]


def test_evaluate_equals_run_row_by_row(root):
    m = circuitc.load(root / SEED)
    names = ["RV.Emax", "pulmonary.C", "T"]
    rng = np.random.default_rng(7)
    X = np.column_stack([rng.uniform(0.3, 1.5, 6), rng.uniform(1.0, 8.0, 6), rng.uniform(0.7, 1.0, 6)])
    Y, status = m.evaluate(names, X, metrics=["LVEF", "RVEF", "mPAP", "CO"], cycles=11)
    assert Y.shape == (6, 4) and list(status) == [0] * 6
    for i, row in enumerate(X):
        r = m.run(set=dict(zip(names, row)), cycles=11, waveforms=False)
        for j, k in enumerate(["LVEF", "RVEF", "mPAP", "CO"]):
            assert Y[i, j] == r.metrics[k], (i, k)
    # Every metric by default, in the run's order.
    Y, _ = m.evaluate(names, X[:1], cycles=11)
    assert m.last_outputs == list(m.run(cycles=11, waveforms=False).metrics)


def test_saltelli_warm_starts_equal_the_cli_sobol_rows(root, tmp_path):
    # The CLI's sobol study starts each AB_i row from its A row's orbit; evaluate with
    # saltelli_warm_from must give the same rows bit for bit (and cold starts must not).
    circuitc.run_study(root / "models/lung_resection.yaml", study="sobol", samples=4, out=tmp_path)
    rows = circuitc.read_batch(tmp_path / "sobol")
    names = ["pulmonary.C", "pulmonary.Za", "pulmonary.R", "RV.Emax", "RV.Emin"]
    metrics = ["LVEF", "RVEF", "PASP", "LVEDV"]
    X = np.column_stack([np.asarray(rows[k]) for k in names])
    want = np.column_stack([np.asarray(rows[k]) for k in metrics])
    solver = {"simulation.rtol": "1e-4", "simulation.atol": "1e-6", "simulation.steady_tol": "1e-4"}
    warm = circuitc.saltelli_warm_from(len(X), len(names), second_order=False)
    assert len(X) == 4 * 7 and list(warm[:7]) == [-1, 0, 0, 0, 0, 0, -1]
    # Each warm row differs from its anchor in one column (SALib's and circuitc's row order).
    for i, a in enumerate(warm):
        if a >= 0:
            assert (X[i] != X[a]).sum() == 1, i
    m = circuitc.load(root / "models/lung_resection.yaml")
    Y, status = m.evaluate(names, X, metrics=metrics, set=solver, warm_from=warm, threads=2)
    assert list(status) == [0] * len(X)
    np.testing.assert_array_equal(Y, want)
    cold, _ = m.evaluate(names, X, metrics=metrics, set=solver)
    assert not np.array_equal(cold, want)
    np.testing.assert_allclose(cold, want, rtol=2e-3)


def test_warm_from_is_checked():
    m = circuitc.load(RC)
    X = np.array([[2.0], [3.0], [4.0]])
    for bad, says in [([-1, 0], "2 entries for 3 rows"), ([-1, 0, 1], "itself starts warm"), ([-1, 5, 0], "X has 3 rows"), ([-2, 0, 0], "expected -1")]:
        with pytest.raises(circuitc.CircuitError, match=says):
            m.evaluate(["R1.R"], X, warm_from=np.array(bad))
    with pytest.raises(ValueError, match="integer"):
        m.evaluate(["R1.R"], X, warm_from=np.array([0.5, 0, 0]))
    with pytest.raises(ValueError, match="Saltelli blocks"):
        circuitc.saltelli_warm_from(10, 3)
    assert list(circuitc.saltelli_warm_from(8, 3)) == [-1, 0, 0, 0, 7, 7, 7, -1]


def test_failed_rows_are_nan_with_a_status():
    m = circuitc.load(RC)
    # A negative resistance is refused by the model: that row fails, the others run.
    X = np.array([[2.0], [-1.0], [3.0]])
    Y, status = m.evaluate(["R1.R"], X)
    assert list(status) == [0, 1, 0]
    assert np.isnan(Y[1]).all() and not np.isnan(Y[[0, 2]]).any()
    assert m.last_messages[1] and m.last_messages[0] is None
    assert Y[0, m.last_outputs.index("mAP")] == pytest.approx(20.0, rel=1e-6)
    assert Y[2, m.last_outputs.index("mAP")] == pytest.approx(30.0, rel=1e-6)


def test_errors_are_located(tmp_path):
    bad = RC.replace("kind: resistor", "kind: resistr")
    with pytest.raises(circuitc.CircuitError) as e:
        circuitc.load(bad)
    assert "<string>.yaml:7:14" in str(e.value) and "did you mean `resistor`" in str(e.value)
    assert e.value.locations == [("<string>.yaml", 7, 14)]

    f = tmp_path / "bad.yaml"
    f.write_text(bad)
    with pytest.raises(circuitc.CircuitError) as e:
        circuitc.load(f)
    assert f"{f}:7:14" in str(e.value) and e.value.locations[0] == (str(f), 7, 14)

    m = circuitc.load(RC)
    with pytest.raises(circuitc.CircuitError) as e:
        m.run(set={"R1.Rr": 2})
    assert "unknown" in str(e.value) and "<--set>:1:1" in str(e.value)
    with pytest.raises(circuitc.CircuitError) as e:
        m.evaluate(["R1.R", "C1.CC"], np.ones((1, 2)))
    assert "unknown parameter `C1.CC`" in str(e.value) and e.value.locations == [("<names>", 1, 7)]
    with pytest.raises(circuitc.CircuitError) as e:
        m.evaluate(["R1.R"], np.ones((1, 1)), metrics=["mAPP"])
    assert "unknown metric `mAPP`" in str(e.value) and "did you mean `mAP`" in str(e.value)
    with pytest.raises(circuitc.CircuitError) as e:
        circuitc.load(tmp_path / "missing.yaml")
    assert "missing.yaml" in str(e.value)


def test_gil_is_released_during_evaluate(root):
    m = circuitc.load(root / SEED)
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=tick)
    t.start()
    try:
        X = np.tile([[0.8, 3.6258]], (40, 1))
        start = time.perf_counter()
        m.evaluate(["RV.Emax", "pulmonary.C"], X, metrics=["LVEF"], threads=1)
        end = time.perf_counter()
    finally:
        stop.set()
        t.join()
    assert end - start > 0.2, "evaluate too quick to tell"
    inside = [x for x in ticks if start + 0.05 < x < end - 0.05]
    # With the GIL held the thread could not run at all inside the window; released, it
    # ticks about once a millisecond (at least a tenth of that on a loaded machine).
    assert len(inside) > 0.1 * (end - start - 0.1) / 0.001, (len(inside), end - start)


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs /proc")
def test_no_leak_over_ten_thousand_runs():
    m = circuitc.load(RC.replace("output_step: 0.01 s", "output_step: 0.05 s"))
    for i in range(500):
        m.run(set={"R1.R": 1.0 + (i % 7) * 0.1}, cycles=1).waveforms
    before = rss_bytes()
    for i in range(10_000):
        r = m.run(set={"R1.R": 1.0 + (i % 7) * 0.1}, cycles=1)
        r.waveforms
    Y, _ = m.evaluate(["R1.R"], np.linspace(1, 2, 2000).reshape(-1, 1), cycles=1)
    grown = rss_bytes() - before
    # One run's waveforms and result are ~2 kB of doubles plus Python objects; keeping each
    # run's would grow RSS by well over 20 MB over 10,000 runs.
    assert grown < 20e6, grown


def test_run_study_equals_the_cli(circuitc_bin, root, tmp_path):
    study = tmp_path / "sweep.yaml"
    study.write_text(RC + "studies:\n  resistance:\n    sweep: {R1.R: {from: 1, to: 3, step: 0.5}}\n")
    out = tmp_path / "out"
    p = subprocess.run([circuitc_bin, "run", str(study), "--out", str(out)], cwd=root, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    want = json.loads((out / "results.json").read_text())
    got = circuitc.run_study(study)
    assert got.kind == "points"
    assert got.results == want
    t = got.tables["resistance"]
    mean = t["mAP"].to_numpy() if hasattr(t, "to_numpy") else [r["mAP"] for r in t]
    np.testing.assert_allclose(mean, 10 * np.array([1, 1.5, 2, 2.5, 3]), rtol=1e-6)


def test_batch_study_equals_the_cli(circuitc_bin, root, tmp_path):
    out = tmp_path / "cli"
    p = subprocess.run(
        [circuitc_bin, "run", "models/lung_resection.yaml", "--study", "local", "--out", str(out), "--json", "--cycles", "3"],
        cwd=root,
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, p.stderr
    # The CLI prints local.json's document: its header, then the kind's result; so does Python.
    want = json.loads(p.stdout)
    assert (want["schema_version"], want["study"], want["kind"]) == (1, "local", "local")
    assert json.loads((out / "local" / "local.json").read_text()) == want
    got = circuitc.run_study(root / "models/lung_resection.yaml", study="local", cycles=3)
    assert got.kind == "local"
    assert got.results == want
    assert "local_sensitivity" in got.tables
    with pytest.raises(circuitc.CircuitError) as e:
        circuitc.run_study(root / "models/lung_resection.yaml", study="lcoal")
    assert "did you mean `local`" in str(e.value)


def test_numpy_tables_without_pandas(monkeypatch):
    monkeypatch.setattr(circuitc, "_pd", None)
    r = circuitc.load(RC).run(cycles=2)
    w = r.waveforms
    assert isinstance(w, dict) and list(w) == ["t", "P[a]", "C1.P", "Q[Q]", "Q[R1]"]
    # The final (second) cycle of a 1 s period on a 0.01 s grid, both ends included.
    assert w["t"][0] == pytest.approx(1.0) and w["t"][-1] == pytest.approx(2.0) and len(w["t"]) == 101
    # Q = 10 + 5 sin(2 pi t / T), sampled.
    np.testing.assert_allclose(w["Q[Q]"], 10 + 5 * np.sin(2 * np.pi * w["t"]), atol=1e-9)
    assert circuitc.load(RC).parameters()["R1.R"] == (2.0, "mmHg*s/ml")


@pytest.mark.parametrize("case", ["steadyFlow_RC_R", "steadyFlow_R_R"])
def test_svzerod_files_load(root, case):
    # svZeroDSolver's steadyFlow_RC_R and steadyFlow_R_R cases (CGS): Q = 5 ml/s through a
    # vessel (R = 100, with C = 1e-4 in the first) into R = 100 and Pd = 100 dyn/cm^2; once the
    # capacitor is charged the outlet is at 600 and the inlet at 1100 dyn/cm^2 (the cases' own
    # analytical solution). The second has no states at all.
    r = circuitc.load(root / f"tests/svzerod/cases/{case}.json").run()
    w = r.waveforms
    columns = list(w.columns) if hasattr(w, "columns") else list(w)
    final = {c: float(np.asarray(w[c])[-1]) for c in columns if c.startswith("P[")}
    mmhg = 1333.22387415
    for want in (1100 / mmhg, 600 / mmhg):
        assert any(abs(v - want) < 1e-9 * mmhg for v in final.values()), (want, final)


def test_library_models_load_by_name(circuitc_bin, root):
    want = cli_json(circuitc_bin, root, "library:regazzoni2022")
    got = circuitc.load("library:regazzoni2022").run()
    for k, v in want["metrics"].items():
        assert got.metrics[k] == pytest.approx(v, rel=1e-12, abs=1e-12), k
    with pytest.raises(circuitc.CircuitError, match="no model `regazoni2022`"):
        circuitc.load("library:regazoni2022")
