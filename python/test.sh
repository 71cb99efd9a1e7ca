#!/usr/bin/env bash
# Build and install the Python package into the repository's .venv (made by setup.sh), then
# run its tests. The build is a release build of the extension (maturin through pip).
set -euo pipefail
cd "$(dirname "$0")/.."
py=.venv/bin/python
# maturin (the build backend) runs from the venv without build isolation.
export PATH="$PWD/.venv/bin:$PATH"
[ -x "$py" ] || { echo "no .venv: run ./setup.sh first"; exit 1; }
started=$(date +%s)
"$py" -m pip install -q --disable-pip-version-check --no-build-isolation --force-reinstall --no-deps ./python
echo "python/test.sh: package built and installed in $(( $(date +%s) - started )) s"
# From python/tests, so that `import circuitc` is the installed package.
cd python/tests && "../../$py" -m pytest -q "$@"
