# Type stub of the public API (the implementation is circuitc/__init__.py over the native
# module circuitc._native).
import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

class CircuitError(Exception):
    """Bad input or a failed run, with the command line's message."""

    locations: List[Tuple[str, int, int]]
    """(file, line, column) of every place the message points at (1-based)."""

class Result:
    metrics: Dict[str, float]
    units: Dict[str, str]
    converged: Optional[bool]
    cycles: int
    mode: str
    residual: float
    solver: Dict[str, float]
    warnings: List[str]
    model: Dict[str, Any]
    @property
    def waveforms(self) -> Any: ...

class Model:
    @property
    def name(self) -> str: ...
    last_outputs: List[str]
    last_messages: List[Optional[str]]
    def parameters(self) -> Any: ...
    def states(self) -> List[Tuple[str, float]]: ...
    def run(
        self, set: Optional[Mapping[str, Union[str, float]]] = ..., cycles: Optional[int] = ..., waveforms: bool = ...
    ) -> Result: ...
    def evaluate(
        self,
        names: Sequence[str],
        X: npt.ArrayLike,
        metrics: Optional[Sequence[str]] = ...,
        cycles: Optional[int] = ...,
        threads: Optional[int] = ...,
        set: Optional[Mapping[str, Union[str, float]]] = ...,
        warm_from: Optional[npt.ArrayLike] = ...,
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.int8]]: ...
    def metric_names(self, metrics: Optional[Sequence[str]] = ...) -> List[str]: ...

class StudyResult:
    kind: str
    results: Dict[str, Any]
    tables: Dict[str, Any]
    out: Optional[str]

def saltelli_warm_from(rows: int, dims: int, second_order: bool = ...) -> npt.NDArray[np.int64]: ...
def load(path_or_text: Union[str, os.PathLike[str]], format: Optional[str] = ...) -> Model: ...
def run_study(
    path: Union[str, os.PathLike[str]],
    study: Optional[str] = ...,
    samples: Optional[int] = ...,
    out: Optional[Union[str, os.PathLike[str]]] = ...,
    cycles: Optional[int] = ...,
    threads: Optional[int] = ...,
) -> StudyResult: ...
def read_batch(path: Union[str, os.PathLike[str]]) -> Any: ...
