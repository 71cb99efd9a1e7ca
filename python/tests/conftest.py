import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# A flow Q(t) = 10 + 5 sin(2 pi t / T) ml/s into a compliance drained by a resistor: cheap to
# run, and at periodic steady state its mean pressure is R * mean Q = 10 R mmHg.
RC = """name: rc
parameters: {T: 1 s}
nodes: [a]
elements:
  Q: {kind: flow_source, from: ground, to: a, Q: "10 + 5*sin(2*pi*t/T)"}
  C1: {kind: compliance, node: a, C: 0.5, init: {P: 20}}
  R1: {kind: resistor, from: a, to: ground, R: 2}
simulation: {period: T, steady_tol: 1e-8, max_cycles: 400, output_step: 0.01 s, rtol: 1e-8, atol: 1e-10}
metrics: {pressures: [a]}
"""


def cli() -> str:
    """The command-line program to compare with: $CIRCUITC_BIN, else the workspace's debug
    build (what `cargo test --workspace`, run before these tests, has just built), else the
    release one, else one built now."""
    if os.environ.get("CIRCUITC_BIN"):
        return os.environ["CIRCUITC_BIN"]
    for profile in ("debug", "release"):
        p = ROOT / "target" / profile / "circuitc"
        if p.exists():
            return str(p)
    if shutil.which("cargo") is None:
        pytest.skip("no circuitc binary and no cargo to build one")
    subprocess.run(["cargo", "build", "-q", "-p", "circuitc"], cwd=ROOT, check=True)
    return str(ROOT / "target" / "debug" / "circuitc")


@pytest.fixture(scope="session")
def circuitc_bin() -> str:
    return cli()


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT
