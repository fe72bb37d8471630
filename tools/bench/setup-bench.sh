#!/bin/sh
# setup-bench.sh [VENV] [PYTHON]: what `make bench` needs beyond `make deps`
# (tools/setup-deps.sh): an offscreen OpenGL for VTK from Debian (Mesa's
# EGL, and OSMesa as the fallback VTK's wheels look for), and a venv with
# vtk and numpy from PyPI for tools/bench/vtk_bench.py.
#
# The VTK comparison is one row of the table: when it cannot be set up (no
# network, not root) this says why and exits 0, and `make bench` reports the
# row as not run instead of failing the whole benchmark.
set -u
VENV=${1:-build/bench-venv}
PY=${2:-python3}
PKGS="libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6"

missing=""
for p in $PKGS; do
    st=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null)
    case "$st" in *"install ok installed"*) ;; *) missing="$missing $p" ;; esac
done
if [ -n "$missing" ]; then
    cmd="apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends$missing"
    if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
        echo "setup-bench: $cmd"
        apt-get update -q >/dev/null &&
            DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $missing ||
            echo "setup-bench: apt-get failed; the VTK comparison may not run" >&2
    else
        echo "setup-bench: missing Debian packages:$missing; as root run:" >&2
        echo "  $cmd" >&2
    fi
fi

if ! [ -x "$VENV/bin/python" ]; then
    "$PY" -m venv "$VENV" || { echo "setup-bench: cannot create $VENV" >&2; exit 0; }
fi
if ! "$VENV/bin/python" -c 'import vtk, numpy' >/dev/null 2>&1; then
    "$VENV/bin/python" -m pip install -q --disable-pip-version-check vtk numpy ||
        echo "setup-bench: pip install vtk numpy failed; the VTK comparison will not run" >&2
fi
exit 0
