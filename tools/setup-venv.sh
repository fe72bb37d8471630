#!/bin/sh
# setup-venv.sh VENV [PYTHON]: the Python environment of the tests, under
# build/: cffi, numpy, pytest and the build tools from PyPI, then the
# segcast bindings, compiled against include/segcast.h and linked with this
# tree's build/libsegcast.a (built here first if missing).  Rerun it (make
# venv does) whenever the library changes: the bindings contain it.
set -eu
VENV=$1
PY=${2:-python3}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PIP="$VENV/bin/python -m pip -q --disable-pip-version-check"
[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
$PIP install "cffi>=1.15" "numpy>=1.24" "pytest>=7" "setuptools>=61" wheel
# Test-only: the writers whose files the orientation tests read (tests/cli).
$PIP install "nibabel>=5" "pynrrd>=1" "SimpleITK>=2.2"
# The [dask] extra and its tests: segcast.dask runs on dask.array and
# dask.distributed; the tests read zarr stores, as its users do.
$PIP install "dask[array]>=2024.1" "distributed>=2024.1" "zarr>=2.16"
[ -f "$ROOT/build/libsegcast.a" ] || ${MAKE:-make} -C "$ROOT" lib
# No build isolation: the venv's setuptools and cffi build it, offline.
SEGCAST_ROOT=$ROOT $PIP install --no-build-isolation --force-reinstall --no-deps \
    "$ROOT/bindings/python"
