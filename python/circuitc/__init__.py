"""circuitc from Python: declarative 0D cardiovascular circuits, compiled and integrated with
SUNDIALS CVODE at native speed.

    import circuitc
    model = circuitc.load("models/heart_lung.yaml")
    result = model.run(set={"RV.Emax": "0.4 mmHg/ml", "T": 0.9})
    result.metrics["LVEF"], result.units["LVEF"]
    result.waveforms                      # the final cycle (a pandas DataFrame)
    Y, status = model.evaluate(["RV.Emax", "pulmonary.C"], X, metrics=["LVEF", "mPAP"])

Errors in a circuit, a study or a parameter override raise `CircuitError` with the command
line's message (file:line:column, what was expected, a suggestion).
"""

from __future__ import annotations

import json
import os
import tempfile
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import CircuitError

__all__ = ["CircuitError", "Model", "Result", "StudyResult", "load", "read_batch", "run_study", "saltelli_warm_from", "__version__"]
__version__: str = _native.__version__

try:  # pandas is optional: without it, tables are dicts of NumPy arrays.
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised only where pandas is absent
    _pd = None


def _table(columns: Sequence[str], data: np.ndarray) -> Any:
    """A DataFrame of `data` (rows x columns), or a dict of columns without pandas."""
    if _pd is not None:
        return _pd.DataFrame(data, columns=list(columns))
    return {c: data[:, i].copy() for i, c in enumerate(columns)}


def _value_text(v: Union[str, float, int]) -> str:
    # repr keeps every digit of a float; a string ("0.4 mmHg/ml") is an expression with units.
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        raise TypeError("a parameter value is a number or a string such as '0.4 mmHg/ml', not a bool")
    return repr(float(v))


class Result:
    """One run: `.metrics` (name -> value), `.units` (name -> unit), `.waveforms` (the final
    cycle: time `t`, node pressures `P[node]`, states, flows `Q[...]`), `.converged` (None for
    a transient), `.cycles`, `.mode`, `.solver` (steps, rhs_evals, jac_evals, elapsed_s) and
    `.warnings` (an unphysical orbit, such as a negative chamber volume); `.model` says which
    waveform columns are each chamber's volume and pressure (for PV loops)."""

    def __init__(self, raw: Dict[str, Any]):
        self.metrics: Dict[str, float] = dict(raw["metrics"])
        self.units: Dict[str, str] = dict(raw["units"])
        self.converged: Optional[bool] = raw["converged"]
        self.cycles: int = raw["cycles"]
        self.mode: str = raw["mode"]
        self.residual: float = raw["residual"]
        self.solver: Dict[str, float] = dict(raw["solver"])
        self.warnings: List[str] = list(raw["warnings"])
        # metrics.json's `model`: {"chambers": {"LV": {"volume": "LV.V", "pressure": "P[lv]"}},
        # "pressures": {...}, "roles": {...}, "period": ...}
        self.model: Dict[str, Any] = json.loads(raw["model"]) if raw.get("model") else {}
        self._columns: Optional[List[str]] = raw.get("columns")
        self._rows: int = raw.get("rows", 0)
        self._data: Optional[bytes] = raw.get("data")
        self._waveforms: Any = None

    @property
    def waveforms(self) -> Any:
        """The final cycle's waveforms: a pandas DataFrame, or a dict of NumPy arrays
        without pandas; None for a run made with `waveforms=False`."""
        if self._data is None:
            return None
        if self._waveforms is None:
            a = np.frombuffer(self._data, dtype="<f8").reshape(self._rows, len(self._columns))
            self._waveforms = _table(self._columns, a)
        return self._waveforms

    def __repr__(self) -> str:
        state = {True: "converged", False: "NOT converged", None: "transient"}[self.converged]
        return f"<circuitc.Result {self.cycles} cycles, {state}, {len(self.metrics)} metrics>"


class Model:
    """A compiled circuit, ready to run many times. Made by `circuitc.load`."""

    def __init__(self, native: Any):
        self._m = native

    @property
    def name(self) -> str:
        """The circuit's name."""
        return self._m.name

    def parameters(self) -> Any:
        """Every parameter `run(set=...)` and `evaluate` accept: path (`T`, `RV.Emax`), value
        as written (before transforms) and unit (empty for globals and dimensionless ones).
        A DataFrame indexed by path, or a dict path -> (value, unit) without pandas."""
        rows = self._m.parameters()
        if _pd is not None:
            return _pd.DataFrame(rows, columns=["path", "value", "unit"]).set_index("path")
        return {p: (v, u) for p, v, u in rows}

    def states(self) -> List[Tuple[str, float]]:
        """The state vector in the solver's order: (name, initial value)."""
        return self._m.states()

    def run(self, set: Optional[Mapping[str, Union[str, float]]] = None, cycles: Optional[int] = None, waveforms: bool = True) -> Result:
        """Simulate to periodic steady state (or exactly `cycles` cycles from the initial
        state, as `circuitc run --cycles N`). `set` overrides parameters as `--set` does:
        numbers in the parameter's own unit, or strings with units (`"0.4 mmHg/ml"`). A run
        that does not reach steady state returns with `converged` False; bad input or a
        solver failure raises `CircuitError`."""
        sets = [f"{k}={_value_text(v)}" for k, v in (set or {}).items()]
        return Result(self._m.run(sets, cycles, waveforms))

    def evaluate(
        self,
        names: Sequence[str],
        X: Any,
        metrics: Optional[Sequence[str]] = None,
        cycles: Optional[int] = None,
        threads: Optional[int] = None,
        set: Optional[Mapping[str, Union[str, float]]] = None,
        warm_from: Optional[Any] = None,
    ) -> Tuple[np.ndarray, np.ndarray]:
        """Run every row of `X` (n x len(names), values in each parameter's own unit) in
        parallel on all cores (or `threads`), with the GIL released. Returns `(Y, status)`:
        Y is (n x m) with one column per metric (`metrics`, default every metric of the
        model, in `self.metric_names(metrics)` order), NaN for a failed row; status is an
        (n,) int8 array, 0 for a row that ran and 1 for one that failed (solver failure, no
        steady state, or an unphysical orbit), as the batch studies count them. The reasons
        are in `self.last_messages`. `set` applies to every row, as in `run` (fixed parameters,
        or solver settings such as `{"simulation.rtol": 1e-4}`, as a study's `solver:`).
        This is what SALib's `analyze` and scipy's optimisers are fed.

        `warm_from` (n integers) starts row i from the periodic orbit of row `warm_from[i]`
        instead of the usual start (-1: a cold start), which saves cycles when the rows differ
        in one parameter: `saltelli_warm_from` gives it for a SALib Saltelli design, as the
        command line's sobol study does. Only rows that start cold can be started from."""
        names = list(names)
        sets = [f"{k}={_value_text(v)}" for k, v in (set or {}).items()]
        a = np.ascontiguousarray(np.asarray(X, dtype="<f8"))
        if a.ndim == 1 and len(names) == 1:
            a = a.reshape(-1, 1)
        if a.ndim != 2 or a.shape[1] != len(names):
            raise ValueError(f"X must be an (n, {len(names)}) array, one column per name; got shape {a.shape}")
        warm = None
        if warm_from is not None:
            w = np.asarray(warm_from)
            if w.ndim != 1 or not np.issubdtype(w.dtype, np.integer):
                raise ValueError(f"warm_from must be a 1-d integer array (one row index or -1 per row); got {w.dtype} of shape {w.shape}")
            warm = [int(v) for v in w]
        data, outputs, messages = self._m.evaluate(names, a.tobytes(), None if metrics is None else list(metrics), cycles, threads, sets, warm)
        Y = np.frombuffer(data, dtype="<f8").reshape(a.shape[0], len(outputs)).copy()
        status = np.array([0 if m is None else 1 for m in messages], dtype=np.int8)
        self.last_outputs: List[str] = list(outputs)
        self.last_messages: List[Optional[str]] = list(messages)
        return Y, status

    def metric_names(self, metrics: Optional[Sequence[str]] = None) -> List[str]:
        """The columns `evaluate` returns for `metrics` (default: every metric of the model)."""
        if metrics is not None:
            return list(metrics)
        return list(self.run(waveforms=False).metrics)

    def __repr__(self) -> str:
        return f"<circuitc.Model {self.name!r} from {self._m.source}>"


def saltelli_warm_from(rows: int, dims: int, second_order: bool = True) -> np.ndarray:
    """`warm_from` for the rows of a Saltelli design in SALib's order (per base sample: A,
    AB_1..AB_d, then BA_1..BA_d when `second_order`, then B): each AB_i row starts from its A
    row and each BA_i from its B row, which differ from it in one parameter; A and B rows start
    cold (-1). `rows` is the design's row count, `dims` its parameter count."""
    per = 2 * dims + 2 if second_order else dims + 2
    if rows % per != 0:
        raise ValueError(f"{rows} rows is not a whole number of Saltelli blocks of {per} rows (dims={dims}, second_order={second_order})")
    r = np.arange(rows)
    k = r % per
    first = r - k
    return np.where(k == 0, -1, np.where(k <= dims, first, np.where(k == per - 1, -1, first + per - 1))).astype(np.int64)


def load(path_or_text: Union[str, "os.PathLike[str]"], format: Optional[str] = None) -> Model:
    """Load a circuit: a file path (YAML, `.cir`, svZeroDSolver `.json`; a study file gives
    its circuit), a model of the library (`"library:regazzoni2022"`) or the text of a circuit (YAML, or the `.cir` language with
    `format="cir"`; a text starting with `circuit ` is taken for `.cir`)."""
    s = os.fspath(path_or_text)
    if s.startswith("library:") and "\n" not in s:
        # A model of the library (`circuitc library` lists them).
        return Model(_native.load(s, True))
    if isinstance(path_or_text, os.PathLike) or ("\n" not in s and os.path.exists(s)):
        return Model(_native.load(s, True))
    if "\n" not in s and (s.endswith((".yaml", ".yml", ".cir", ".json"))):
        # Meant as a path: the loader's located "cannot read" error.
        return Model(_native.load(s, True))
    if format is None:
        first = next((l.strip() for l in s.splitlines() if l.strip() and not l.strip().startswith("#")), "")
        format = "cir" if first.startswith("circuit ") else "yaml"
    if format not in ("yaml", "cir"):
        raise ValueError(f"format must be 'yaml' or 'cir', not {format!r}")
    return Model(_native.load(s, False, f"<string>.{format}"))


class StudyResult:
    """What `circuitc run STUDY --study NAME` gives. `.kind` is "points" (sweeps, grids,
    scenarios, attributions: `.results` is the results.json document, `.tables` one
    DataFrame per study, a row per point) or a batch kind ("sobol", "search", "local", "fit":
    `.results` is its summary file's document (sobol.json, ...: schema_version, study, kind and
    the kind's result), as `circuitc run --json` prints it, or `{schema_version, study,
    complete: False, summary}` for a batch not complete in `out`; `.tables` the CSV files the
    batch wrote, by file name, and `rows`: every sample, as `read_batch`)."""

    def __init__(self, kind: str, results: Dict[str, Any], tables: Dict[str, Any], out: Optional[str]):
        self.kind = kind
        self.results = results
        self.tables = tables
        self.out = out

    def __repr__(self) -> str:
        return f"<circuitc.StudyResult {self.kind}: {', '.join(self.tables) or 'no tables'}>"


def _points_tables(doc: Dict[str, Any]) -> Dict[str, Any]:
    tables = {}
    for name, s in (doc.get("studies") or {}).items():
        rows = []
        for p in s.get("points") or []:
            row: Dict[str, Any] = {"label": p.get("label")}
            for k, v in (p.get("values") or {}).items():
                row[k] = v
            for k, v in (p.get("metrics") or {}).items():
                row[k] = v
            for k, v in (p.get("change_pct") or {}).items():
                row[f"d{k}_pct"] = v
            row["status"] = p.get("status")
            row["message"] = p.get("message")
            rows.append(row)
        if rows:
            tables[name] = _pd.DataFrame(rows) if _pd is not None else rows
    return tables


def run_study(
    path: Union[str, "os.PathLike[str]"],
    study: Optional[str] = None,
    samples: Optional[int] = None,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    cycles: Optional[int] = None,
    threads: Optional[int] = None,
) -> StudyResult:
    """Run a study file as `circuitc run PATH [--study NAME] [--samples N] [--out OUT]`:
    without `study`, every points study; with it, that study (a batch study only then). A
    batch study's files go to `out/<study>/` (default: a temporary directory, removed after
    its tables are read)."""
    if out is None:
        with tempfile.TemporaryDirectory(prefix="circuitc-") as tmp:
            return _run_study(os.fspath(path), study, samples, tmp, cycles, threads, keep=False)
    return _run_study(os.fspath(path), study, samples, os.fspath(out), cycles, threads, keep=True)


def _run_study(path: str, study: Optional[str], samples: Optional[int], out: str, cycles: Optional[int], threads: Optional[int], keep: bool) -> StudyResult:
    kind, text = _native.run_study(path, out, study, samples, cycles, threads)
    doc = json.loads(text)
    if kind == "points":
        return StudyResult(kind, doc, _points_tables(doc), None)
    d = os.path.join(out, study)
    tables: Dict[str, Any] = {}
    if doc.get("complete", True):
        tables["rows"] = read_batch(d)
    for f in sorted(os.listdir(d)) if os.path.isdir(d) else []:
        if f.endswith(".csv"):
            p = os.path.join(d, f)
            tables[f[:-4]] = _pd.read_csv(p) if _pd is not None else np.genfromtxt(p, delimiter=",", names=True, dtype=None, encoding="utf-8")
    return StudyResult(kind, doc, tables, d if keep else None)


def read_batch(path: Union[str, "os.PathLike[str]"]) -> Any:
    """Every row of a complete batch directory (`OUT/<study>/` of a search, local or Sobol
    study; its Parquet chunks, read without pyarrow): `row`, the sampled inputs, the outputs
    (NaN for a failed row), how each row was computed (`cycles`, CVODE `steps` and the
    periodic `residual`; absent from directories written before they were recorded),
    `status` ("ok" or "failed") and `message`. A DataFrame, or a
    dict of NumPy arrays without pandas."""
    names, data, rows, failed = _native.read_batch(os.fspath(path))
    a = np.frombuffer(data, dtype="<f8").reshape(rows, len(names))
    t = _table(names, a)
    status = np.array(["ok"] * rows, dtype=object)
    message = np.array([""] * rows, dtype=object)
    first = int(a[0, 0]) if rows else 0
    for row, msg in failed:
        status[row - first] = "failed"
        message[row - first] = msg
    t["status"] = status
    t["message"] = message
    return t
