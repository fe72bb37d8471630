#!/bin/sh
# setup-venv.sh VENV [PYTHON]: the Python environment of the tests, under
# build/: cffi, numpy and pytest from PyPI, then the segcast bindings.
set -eu
VENV=$1
PY=${2:-python3}
[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
"$VENV/bin/python" -m pip install -q --disable-pip-version-check \
    "cffi>=1.15" "numpy>=1.24" "pytest>=7"
"$VENV/bin/python" -m pip install -q --disable-pip-version-check ./bindings/python
