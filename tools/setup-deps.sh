#!/bin/sh
# Installs the Debian packages segcast needs to build, test and demo, when
# they are missing.  As root with apt-get it installs them; otherwise it
# prints the exact command to run and fails.
set -u
# libclc-14: the OpenCL builtins as nvptx bitcode, so that make check-nvptx
# makes complete PTX (ptxas can count registers) at half the compile time.
# abigail-tools: abidw and abidiff for make check-abi (the ABI gate).
PKGS="gcc make pkg-config libpng-dev zlib1g-dev ocl-icd-libopencl1 ocl-icd-opencl-dev
opencl-headers pocl-opencl-icd clinfo mricron-data groff-base mandoc clang
libclang-rt-14-dev libclc-14 valgrind abigail-tools libbz2-dev teem-apps"
# libbz2-dev: NRRD's bzip2 encoding; teem-apps: `unu`, a writer of test files.
# A Python that can make a venv (Debian's python3 needs python3-venv).
if ! command -v python3 >/dev/null 2>&1; then
    PKGS="$PKGS python3 python3-venv"
else
    python3 -c 'import ensurepip, venv' >/dev/null 2>&1 || PKGS="$PKGS python3-venv"
    # The bindings compile a cffi extension (API mode): they need Python.h.
    python3 -c 'import os, sysconfig; raise SystemExit(not os.path.exists(os.path.join(
        sysconfig.get_paths()["include"], "Python.h")))' >/dev/null 2>&1 || PKGS="$PKGS python3-dev"
fi
if ! command -v python3 >/dev/null 2>&1; then
    PKGS="$PKGS python3-dev"
fi

missing=""
for p in $PKGS; do
    st=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null)
    case "$st" in *"install ok installed"*) ;; *) missing="$missing $p" ;; esac
done
[ -z "$missing" ] && exit 0

echo "setup-deps: missing Debian packages:$missing"
cmd="apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends$missing"
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "setup-deps: $cmd"
    apt-get update -q >/dev/null && \
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $missing
    rc=$?
    [ $rc -eq 0 ] && exit 0
    echo "setup-deps: apt-get failed (status $rc)" >&2
    exit 1
fi
echo "setup-deps: run as root:" >&2
echo "  $cmd" >&2
exit 1
