#!/bin/sh
# gpu-bench.sh -- the one-call GPU benchmark (issue 20; docs/gpu.md).
#
# On a machine with an NVIDIA GPU and its driver and nothing else: installs
# what it needs, builds segcast, registers the driver's OpenCL library with
# the ICD loader if none is, checks that `segcast info` lists the GPU, then
# renders ch2-anterior and ch2better-anterior (docs/scenes.md) with every method
# of `segcast render --method` (TRC, SRC, fixed SRC, ...) on the GPU and on
# the CPU in one `segcast-bench --against-cpu` run (one process, so the
# driver compiles the kernels once), and writes to the output directory
#   gpu-bench.md    the table: GPU fps (median of repeated renders, render
#                   only), CPU fps, PSNR and max error of each GPU image
#                   against the CPU's, whether the work counters match
#   gpu-bench.json  the same figures; bench.json  segcast-bench's own JSON
#   gpu-bench.log   every command's output (info, clinfo, nvidia-smi, build)
# within 5 minutes (each step has its own time limit).
#
# The device tool of this workplace (no network there), from a checkout
# whose build/gpu-bench-debs was filled here by `make gpu-bench-debs`:
#   command:  sh tools/gpu-bench.sh --debs build/gpu-bench-debs
#   carry:    ["build/gpu-bench-debs"]      timeout_s: 420
# ($OUT is the output directory there.)
#
# usage: tools/gpu-bench.sh [--out DIR] [--debs DIR | --no-install]
#                           [--repeat N] [--device STR] [--scenes LIST] [--size WxH]
#        tools/gpu-bench.sh --download-debs DIR
#   --out DIR            results (default $OUT if set, else $B/gpu-bench)
#   --debs DIR           install offline: the .deb files of DIR (from
#                        --download-debs) are unpacked into $B/gpu-bench-root
#                        and used from there (never over /); the scene data
#                        is copied to /usr/share/mricron/templates if missing
#   --no-install         install nothing (the test on machines without a GPU)
#   default              apt-get install the missing packages (root, network)
#   --repeat N           timed renders per row after one warm-up (default 10)
#   --device STR         OpenCL device index or name substring (default:
#                        the first device whose name has NVIDIA)
#   --scenes LIST        scenes of `segcast-bench --list` (default
#                        ch2-anterior,ch2better-anterior); --size WxH: their
#                        image size (default each scene's): for trial runs
#   --download-debs DIR  apt-get download the packages into DIR and exit
# Exit status: 0 done and every GPU image within 100 dB of the CPU's;
# 1 a step failed; 2 usage; 3 no NVIDIA GPU usable through OpenCL (one
# line says why); 4 done, but a GPU image is further from the CPU's.
set -u
B=${B:-build}
START=$(date +%s)
# What `make all` and the scenes need beyond a C compiler: headers and
# libraries, the ICD loader, clinfo (diagnostics), the scene data.  The
# .debs are listed with the runtime libraries they need that a bare system
# may lack (apt-get download resolves nothing).
APT_PKGS="make libpng-dev zlib1g-dev ocl-icd-libopencl1 opencl-c-headers clinfo mricron-data"
DEB_PKGS="make libpng-dev libpng16-16 zlib1g-dev ocl-icd-libopencl1 opencl-c-headers clinfo mricron-data"
TEMPLATES=/usr/share/mricron/templates
scenes=ch2-anterior,ch2better-anterior size=""

say() { echo "gpu-bench: $*"; }
usage() { say "$*" >&2; echo "usage: tools/gpu-bench.sh [--out DIR] [--debs DIR | --no-install] [--repeat N] [--device STR] | --download-debs DIR" >&2; exit 2; }

out=${OUT:-$B/gpu-bench} debs="" install=apt repeat=10 device=""
while [ $# -gt 0 ]; do
    case $1 in
    --out) [ $# -ge 2 ] || usage "--out: missing value"; out=$2; shift ;;
    --debs) [ $# -ge 2 ] || usage "--debs: missing value"; debs=$2; install=debs; shift ;;
    --no-install) install=none ;;
    --repeat) [ $# -ge 2 ] || usage "--repeat: missing value"; repeat=$2; shift
        case $repeat in ''|*[!0-9]*) usage "--repeat $repeat: an integer in 1..64" ;; esac
        [ "$repeat" -ge 1 ] && [ "$repeat" -le 64 ] || usage "--repeat $repeat: an integer in 1..64" ;;
    --device) [ $# -ge 2 ] || usage "--device: missing value"; device=$2; shift ;;
    --scenes) [ $# -ge 2 ] || usage "--scenes: missing value"; scenes=$2; shift ;;
    --size) [ $# -ge 2 ] || usage "--size: missing value"; size=$2; shift ;;
    --download-debs)
        [ $# -ge 2 ] || usage "--download-debs: missing value"
        mkdir -p "$2" && cd "$2" || exit 1
        # shellcheck disable=SC2086
        apt-get download $DEB_PKGS || { say "apt-get download failed" >&2; exit 1; }
        ls -l ./*.deb
        exit 0 ;;
    -h|--help) sed -n '2,/^set -u/p' "$0" | sed 's/^# \{0,1\}//; /^set -u/d'; exit 0 ;;
    *) usage "$1: unknown option" ;;
    esac
    shift
done
[ "$install" = debs ] && [ ! -d "$debs" ] && usage "--debs $debs: no such directory"
mkdir -p "$out" || { say "--out $out: cannot create it" >&2; exit 1; }
# Paths the user gave are the caller's; the rest is run from the checkout.
out=$(cd "$out" && pwd) || exit 1
[ -n "$debs" ] && debs=$(cd "$debs" && pwd)
cd "$(dirname "$0")/.." || exit 1
case $B in /*) BDIR=$B ;; *) BDIR=$(pwd)/$B ;; esac
LOG=$out/gpu-bench.log
: >"$LOG" || exit 1
log() { "$@" >>"$LOG" 2>&1; }
# Runs a step with a time limit, its output in the log.
step() { # seconds command...
    s=$1; shift
    echo "\$ $*" >>"$LOG"
    timeout "$s" "$@" >>"$LOG" 2>&1
}
fail() { say "$*; see $LOG" >&2; exit 1; }
echo "gpu-bench: $(date -u) on $(uname -n), $(uname -sr)" >>"$LOG"

# --- 1. packages -----------------------------------------------------------------
case $install in
apt)
    missing=""
    for p in $APT_PKGS; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' ||
            missing="$missing $p"
    done
    if [ -n "$missing" ]; then
        [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1 ||
            fail "missing packages:$missing (run as root with apt-get, or --debs DIR)"
        say "apt-get install$missing"
        export DEBIAN_FRONTEND=noninteractive
        # shellcheck disable=SC2086
        step 60 apt-get update -q && step 120 apt-get install -y -q --no-install-recommends $missing ||
            fail "apt-get install failed (no network? make gpu-bench-debs here, then --debs)"
    fi ;;
debs)
    ROOT=$BDIR/gpu-bench-root
    rm -rf "$ROOT" && mkdir -p "$ROOT" || fail "cannot create $ROOT"
    n=0
    for f in "$debs"/*.deb; do
        [ -f "$f" ] || continue
        if command -v dpkg-deb >/dev/null 2>&1; then
            dpkg-deb -x "$f" "$ROOT" >>"$LOG" 2>&1
        else # a .deb is an ar archive holding data.tar.*
            (cd "$ROOT" && ar p "$f" "$(ar t "$f" | grep '^data\.tar')" | tar -x -J -f - 2>/dev/null ||
                ar p "$f" "$(ar t "$f" | grep '^data\.tar')" | tar -x -f -) >>"$LOG" 2>&1
        fi || fail "cannot unpack $f"
        n=$((n + 1))
    done
    [ $n -gt 0 ] || fail "--debs $debs: no .deb files (make gpu-bench-debs fills build/gpu-bench-debs)"
    say "unpacked $n packages of $debs into $ROOT"
    for d in "$ROOT"/usr/lib/*-linux-gnu "$ROOT"/usr/lib; do
        [ -d "$d" ] || continue
        LIBRARY_PATH=$d${LIBRARY_PATH:+:$LIBRARY_PATH}
        LD_LIBRARY_PATH=$d${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
    done
    CPATH=$ROOT/usr/include${CPATH:+:$CPATH}
    PATH=$ROOT/usr/bin:$PATH
    export LIBRARY_PATH LD_LIBRARY_PATH CPATH PATH
    # The scenes read their volumes from the system path (tools/scenes/scenes.h).
    for f in ch2.nii.gz ch2better.nii.gz; do
        [ -r "$TEMPLATES/$f" ] || [ ! -r "$ROOT$TEMPLATES/$f" ] && continue
        mkdir -p "$TEMPLATES" && cp "$ROOT$TEMPLATES/$f" "$TEMPLATES/$f" ||
            fail "cannot copy $f into $TEMPLATES (needs root)"
    done ;;
esac

# --- 2. build --------------------------------------------------------------------
for tool in cc make; do
    command -v $tool >/dev/null 2>&1 || fail "no $tool on this machine (a C compiler and make are needed)"
done
jobs=$(nproc 2>/dev/null || echo 2)
step 180 make -j"$jobs" B="$B" all bench-bin || fail "the build failed"
SEGCAST=$B/segcast
BENCH=$B/segcast-bench

# --- 3. the driver's OpenCL library and its ICD file -------------------------------
find_nvidia_opencl() {
    ldconfig -p 2>/dev/null | awk '/libnvidia-opencl\.so\.1 .*x86-64/ { print $NF; exit }' | grep . && return
    for d in /usr/local/nvidia/lib64 /usr/local/nvidia/lib /usr/lib/x86_64-linux-gnu \
             /usr/lib/x86_64-linux-gnu/nvidia/current /usr/lib64 /usr/lib /usr/local/cuda/compat; do
        for f in "$d"/libnvidia-opencl.so.1 "$d"/libnvidia-opencl.so.[0-9]*; do
            [ -e "$f" ] && { echo "$f"; return; }
        done
    done
    timeout 30 find /usr /opt -name 'libnvidia-opencl.so*' 2>/dev/null | head -n 1 | grep .
}
# For the log: what the driver installed where (one run must tell all).
{ echo "\$ driver libraries"
  timeout 20 find /usr/local/nvidia /usr/lib/x86_64-linux-gnu /usr/lib64 /usr/local/cuda/lib64 \
      -maxdepth 3 \( -name 'libnvidia-opencl*' -o -name 'libcuda.so*' -o -name 'libOpenCL*' \) 2>/dev/null
  ls -l /etc/OpenCL/vendors 2>&1; ls -l /dev/nvidia* 2>&1; } >>"$LOG"
gpu_seen=""
command -v nvidia-smi >/dev/null 2>&1 && step 30 nvidia-smi && gpu_seen=yes
[ -e /dev/nvidia0 ] && gpu_seen=yes
nvcl=$(find_nvidia_opencl)
icd=""
if [ -n "$nvcl" ]; then
    echo "driver OpenCL library: $nvcl" >>"$LOG"
    LD_LIBRARY_PATH=$(dirname "$nvcl")${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
    export LD_LIBRARY_PATH
    if grep -ls 'libnvidia-opencl' /etc/OpenCL/vendors/*.icd >/dev/null 2>&1; then
        icd=$(grep -ls 'libnvidia-opencl' /etc/OpenCL/vendors/*.icd | head -n 1)
    elif mkdir -p /etc/OpenCL/vendors 2>/dev/null && echo "$nvcl" >/etc/OpenCL/vendors/nvidia.icd 2>/dev/null; then
        icd=/etc/OpenCL/vendors/nvidia.icd
        say "registered $nvcl in $icd"
    else # not root: a vendors directory of our own (ocl-icd and Khronos loaders read it)
        mkdir -p "$BDIR/gpu-bench-icd" && echo "$nvcl" >"$BDIR/gpu-bench-icd/nvidia.icd"
        OCL_ICD_VENDORS=$BDIR/gpu-bench-icd
        export OCL_ICD_VENDORS
        icd=$OCL_ICD_VENDORS/nvidia.icd
        say "registered $nvcl in $icd (OCL_ICD_VENDORS)"
    fi
    echo "ICD file: $icd" >>"$LOG"
fi
# The ICD loader: the system's, the unpacked one, else the CUDA toolkit's.
if ! ldconfig -p 2>/dev/null | grep -q 'libOpenCL\.so\.1 ' && [ -e /usr/local/cuda/lib64/libOpenCL.so.1 ]; then
    LD_LIBRARY_PATH=${LD_LIBRARY_PATH:+$LD_LIBRARY_PATH:}/usr/local/cuda/lib64
    export LD_LIBRARY_PATH
fi
echo "LD_LIBRARY_PATH=${LD_LIBRARY_PATH-}" >>"$LOG"
command -v clinfo >/dev/null 2>&1 && step 30 clinfo -l

# --- 4. does segcast see the GPU? --------------------------------------------------
info=$(timeout 60 "$SEGCAST" info 2>&1)
printf '$ %s info\n%s\n' "$SEGCAST" "$info" >>"$LOG"
devices=$(printf '%s\n' "$info" | sed -n 's/^opencl device \([0-9]*\): /\1 /p')
if [ -n "$device" ]; then
    index=$(printf '%s\n' "$devices" | grep -i -F -- "$device" | head -n 1 | cut -d' ' -f1)
    case $device in *[!0-9]*) ;; *) index=$device ;; esac
else
    index=$(printf '%s\n' "$devices" | grep -i 'nvidia' | head -n 1 | cut -d' ' -f1)
fi
if [ -z "$index" ]; then
    listed=$(printf '%s\n' "$devices" | cut -d' ' -f2- | paste -s -d ';' -)
    [ -n "$listed" ] || listed=$(printf '%s\n' "$info" | sed -n 's/^opencl devices: 0 (\(.*\))$/\1/p')
    why="nvidia-smi $( [ -n "$gpu_seen" ] && echo 'sees a GPU' || echo 'sees none (or is missing)'), libnvidia-opencl.so.1 $( [ -n "$nvcl" ] && echo "at $nvcl" || echo 'not found')"
    say "no NVIDIA GPU usable through OpenCL: segcast info lists ${listed:-no OpenCL device}; $why"
    exit 3
fi
name=$(printf '%s\n' "$devices" | awk -v i="$index" '$1 == i { $1 = ""; sub(/^ /, ""); print }')
[ -n "$name" ] || fail "--device $device: segcast info lists no device $index"
say "OpenCL device $index: $name"
export SEGCAST_OPENCL_DEVICE=$index

# --- 5. renders -------------------------------------------------------------------
for s in $(echo "$scenes" | tr ',' ' '); do
    "$BENCH" --list | grep -q "^$s " || fail "segcast-bench does not know the scene $s"
    case $s in ch2*) f=$(echo "$s" | sed 's/-.*//').nii.gz
        [ -r "$TEMPLATES/$f" ] || fail "$TEMPLATES/$f is missing (Debian package mricron-data)" ;;
    esac
done
# Every method the renderer offers (segcast render --help: "--method M  a|b|c").
methods=$("$SEGCAST" render --help | sed -n 's/^ *--method M  *\([a-z|-]*\).*/\1/p' | tr '|' ',')
[ -n "$methods" ] || methods=trc,src,src-fixed
# The first GPU render on its own (ch2-anterior, TRC): its setup is the
# driver's program build and the uploads, which the bench's warm-up hides.
cold_ms=""
if [ -r "$TEMPLATES/ch2.nii.gz" ]; then
    cold=$(timeout 150 "$SEGCAST" render "$TEMPLATES/ch2.nii.gz" --backend opencl --method trc \
           --look -y --up +z --view-height 192 --size "${size:-512x512}" --stats \
           -o "$out/ch2-anterior-trc-gpu.png" 2>&1 >/dev/null)
    printf 'first GPU render: %s\n' "$cold" >>"$LOG"
    cold_ms=$(printf '%s\n' "$cold" | sed -n 's/.*"setup_ms": \([0-9.]*\).*/\1/p' | tail -n 1)
    [ -n "$cold_ms" ] || fail "the first GPU render failed: $(printf '%s' "$cold" | tail -n 1)"
    say "first GPU render: setup (program build + upload) ${cold_ms} ms"
fi
left=$((300 - ($(date +%s) - START)))
[ $left -gt 30 ] || fail "no time left for the bench (${left} s of the 5 minutes)"
say "segcast-bench --scene $scenes --method $methods --backend cpu,opencl --isa scalar,auto --repeat $repeat${size:+ --size $size} (limit ${left} s)"
step "$left" "$BENCH" --scene "$scenes" --method "$methods" --backend cpu,opencl \
    --isa scalar,auto --against-cpu --repeat "$repeat" ${size:+--size "$size"} --json "$out/bench.json" ||
    fail "segcast-bench failed or ran out of time"

# --- 6. tables -----------------------------------------------------------------------
driver=$(nvidia-smi --query-gpu=name,driver_version --format=csv,noheader 2>/dev/null | head -n 1)
python3 tools/gpu-bench-report.py "$out/bench.json" "$out" --device "$name" \
    --driver "${driver:-unknown}" ${cold_ms:+--cold-setup-ms "$cold_ms"}
rc=$?
say "done in $(($(date +%s) - START)) s: $out/gpu-bench.md, $out/gpu-bench.json"
[ $rc -eq 0 ] || { [ $rc -eq 4 ] && say "a GPU image is further than 100 dB from the CPU's (table)"; }
exit $rc
