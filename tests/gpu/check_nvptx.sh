#!/bin/sh
# check_nvptx.sh -- compiles the OpenCL kernels for NVIDIA GPUs (nvptx64)
# with Debian's clang, exactly as lib/opencl.c builds them at run time, and
# reports each kernel's register and local-memory use.
#
# What is compiled comes from the library itself ($B/tests/gpu/cl_programs):
# its kernel files in program order, concatenated as clCreateProgramWithSource
# joins them (with #line markers, so that errors name the file), once per
# clBuildProgram option set it can pass (every voxel type, with and without
# doubles, -cl-single-precision-constant where it uses it).  So new kernel
# files and new option sets are checked without editing this script.
#
#   clang -x cl -target nvptx64-nvidia-nvcl -Xclang -finclude-default-header
#         OPTIONS -S -o set-N.ptx program.cl
# clang optimises OpenCL by default (-O2), as drivers do.  With libclc
# (Debian libclc-14: the OpenCL builtins as nvptx bitcode) the PTX is
# complete, and ptxas from the CUDA toolkit, where installed, gives the
# registers, stack and spills of the per-pixel kernels (the ones GPUs run)
# for --gpu-name $SEGCAST_NVPTX_ARCH (default sm_90, H100).  Without libclc
# the builtins stay external calls: still a full compile, no ptxas.
#
# Per function, from the PTX: "PTX vregs" is the number of virtual registers
# declared (.reg), an upper bound ptxas allocates down from, "local B" the
# .local depot (stack) in bytes.
#
# Environment: B (build directory, default build), SEGCAST_CL_DIR (kernel
# files, default cl; the library reads the same), SEGCAST_NVPTX_CLANG
# (default clang), SEGCAST_LIBCLC and SEGCAST_PTXAS (a path, or "none"),
# SEGCAST_NVPTX_ARCH, JOBS (parallel compiles, default: the cores).
# Output under $B/nvptx/: program.cl, set-N.ptx, set-N.log, report.txt.
# Exit status: 0 compiled (or skipped: clang or its nvptx64 target is
# missing, one line says so), 1 a kernel did not compile, 2 set-up error.
B=${B:-build}
DIR=${SEGCAST_CL_DIR:-cl}
# The kernels include the shared headers lib/kernel/*.h, beside cl/ (the
# library inlines them when it embeds the sources, tools/embed_cl.c).
KERNEL_INCLUDE=$DIR/../lib
CLANG=${SEGCAST_NVPTX_CLANG:-clang}
ARCH=${SEGCAST_NVPTX_ARCH:-sm_90}
OUTDIR=$B/nvptx
HELPER=$B/tests/gpu/cl_programs

# --- one option set (run in parallel through xargs) -------------------------
if [ "${1-}" = --one ]; then
    n=$2
    opts=$(sed -n "${n}p" "$OUTDIR/options.txt")
    # The options are the library's, split at blanks as a driver splits them.
    if [ "$(sed -n "${n}p" "$OUTDIR/depth.txt")" = ir ]; then
        # shellcheck disable=SC2086
        "$CLANG" -x cl -target nvptx64-nvidia-nvcl -Xclang -finclude-default-header \
            -I "$KERNEL_INCLUDE" $opts -O0 -emit-llvm -c -o /dev/null "$OUTDIR/program.cl" \
            >"$OUTDIR/set-$n.log" 2>&1
        echo $? >"$OUTDIR/set-$n.rc"
        exit 0
    fi
    # shellcheck disable=SC2086
    "$CLANG" -x cl -target nvptx64-nvidia-nvcl -Xclang -finclude-default-header \
        -I "$KERNEL_INCLUDE" $LIBCLC_FLAGS $opts -S -o "$OUTDIR/set-$n.ptx" "$OUTDIR/program.cl" \
        >"$OUTDIR/set-$n.log" 2>&1
    rc=$?
    echo $rc >"$OUTDIR/set-$n.rc"
    [ $rc -eq 0 ] || exit 0
    if [ -n "$PTXAS_BIN" ]; then
        entries=""
        for k in $PIXEL_KERNELS; do
            grep -q "^\.entry $k(" "$OUTDIR/set-$n.ptx" && entries="$entries${entries:+,}$k"
        done
        [ -n "$entries" ] && "$PTXAS_BIN" -v --gpu-name "$ARCH" --entry "$entries" \
            -o /dev/null "$OUTDIR/set-$n.ptx" >"$OUTDIR/set-$n.ptxas" 2>&1
        echo $? >"$OUTDIR/set-$n.ptxas-rc"
    fi
    exit 0
fi

say() { echo "check-nvptx: $*"; }

if ! command -v "$CLANG" >/dev/null 2>&1; then
    say "skipped: no $CLANG (Debian package clang); the kernels were not compiled for nvptx64"
    exit 0
fi
if ! "$CLANG" -print-targets 2>/dev/null | grep -q '^ *nvptx64 '; then
    say "skipped: $CLANG has no nvptx64 target; the kernels were not compiled for nvptx64"
    exit 0
fi
if [ ! -x "$HELPER" ]; then
    say "error: $HELPER is missing (make $HELPER)" >&2
    exit 2
fi
rm -rf "$OUTDIR" && mkdir -p "$OUTDIR" || exit 2
"$HELPER" >"$OUTDIR/programs.txt" || { say "error: $HELPER failed" >&2; exit 2; }
sed -n 's/^options	//p' "$OUTDIR/programs.txt" >"$OUTDIR/options.txt"
sources=$(sed -n 's/^source	//p' "$OUTDIR/programs.txt")
PIXEL_KERNELS=$(sed -n 's/^kernel	\(.*\)	pixel$/\1/p' "$OUTDIR/programs.txt")
nsets=$(wc -l <"$OUTDIR/options.txt")
if [ -z "$sources" ] || [ "$nsets" -eq 0 ]; then
    say "error: the library names no kernel source or no option set" >&2
    exit 2
fi
: >"$OUTDIR/program.cl"
for s in $sources; do
    if [ ! -r "$DIR/$s" ]; then
        say "FAILED: $DIR/$s: no such kernel file (the library reads it from there)"
        exit 1
    fi
    printf '#line 1 "%s"\n' "$DIR/$s" >>"$OUTDIR/program.cl"
    cat "$DIR/$s" >>"$OUTDIR/program.cl"
done

LIBCLC=${SEGCAST_LIBCLC:-/usr/lib/clc/nvptx64--nvidiacl.bc}
LIBCLC_FLAGS=""
if [ "$LIBCLC" != none ] && [ -r "$LIBCLC" ]; then
    # libclc's triple is spelled nvptx64-unknown-nvidiacl: the same target,
    # hence -Wno-linker-warnings.
    LIBCLC_FLAGS="-Xclang -mlink-builtin-bitcode -Xclang $LIBCLC -Wno-linker-warnings"
else
    LIBCLC=none
fi
PTXAS_BIN=""
if [ "$LIBCLC" != none ] && [ "${SEGCAST_PTXAS-}" != none ]; then
    PTXAS_BIN=${SEGCAST_PTXAS:-$(command -v ptxas || echo /usr/local/cuda/bin/ptxas)}
    [ -x "$PTXAS_BIN" ] || PTXAS_BIN=""
fi
# How deep each set goes.  The voxel type changes only the voxel loads, so
# the first set of each class of sets that differ in the SC_VOXEL*
# definitions alone goes to PTX and ptxas ("ptx"); the others through the
# front end to LLVM IR ("ir": every error of the OpenCL C source, a tenth
# of the time).  SEGCAST_NVPTX_FULL=1: every set to PTX and ptxas.
sed 's/-DSC_VOXEL[A-Z_]*=[^ ]*//g' "$OUTDIR/options.txt" |
    awk -v full="${SEGCAST_NVPTX_FULL:-0}" '{ print (full == 1 || !seen[$0]++) ? "ptx" : "ir" }' \
    >"$OUTDIR/depth.txt"
export B CLANG ARCH OUTDIR LIBCLC_FLAGS PTXAS_BIN PIXEL_KERNELS
JOBS=${JOBS:-$(nproc 2>/dev/null || echo 2)}

start=$(date +%s.%N)
seq 1 "$nsets" | xargs -P "$JOBS" -n 1 sh "$0" --one
end=$(date +%s.%N)

# --- the report ---------------------------------------------------------------
REPORT=$OUTDIR/report.txt
{
    ver=$("$CLANG" --version | head -n 1)
    echo "nvptx64 compile of $(echo $sources | sed "s|\([^ ]*\)|$DIR/\1|g"): $ver, libclc: $LIBCLC"
    if [ -n "$PTXAS_BIN" ]; then
        echo "ptxas: $("$PTXAS_BIN" --version | tail -n 1), --gpu-name $ARCH, per-pixel kernels"
    elif [ "$LIBCLC" = none ]; then
        echo "ptxas: not run (no libclc: the PTX calls the builtins externally)"
    else
        echo "ptxas: not run (none on PATH or in /usr/local/cuda/bin: the CUDA toolkit has it)"
    fi
    n=0
    while IFS= read -r opts; do
        n=$((n + 1))
        depth=$(sed -n "${n}p" "$OUTDIR/depth.txt")
        [ "$depth" = ir ] && depth="front end to LLVM IR"
        echo "set $n ($depth): $opts"
    done <"$OUTDIR/options.txt"
    printf '%-4s %-20s %-6s %9s %8s %10s %8s %14s\n' set function kind "PTX vregs" \
        "local B" "$ARCH regs" "stack B" "spill st/ld B"
    n=0
    while [ $n -lt "$nsets" ]; do
        n=$((n + 1))
        [ "$(cat "$OUTDIR/set-$n.rc" 2>/dev/null)" = 0 ] && [ -f "$OUTDIR/set-$n.ptx" ] || continue
        awk -v set=$n -v ptxas="$OUTDIR/set-$n.ptxas" '
            # ptxas -v: "Compiling entry function 'X'", then its properties.
            BEGIN {
                while ((getline line < ptxas) > 0) {
                    if (match(line, /Compiling entry function .[A-Za-z0-9_]+/)) {
                        f = substr(line, RSTART + 25, RLENGTH - 25); sub(/^./, "", f)
                    } else if (f != "" && line ~ /bytes stack frame/) {
                        split(line, w, " "); stack[f] = w[1]; spill[f] = w[5] "/" w[9]
                    } else if (f != "" && match(line, /Used [0-9]+ registers/)) {
                        split(substr(line, RSTART, RLENGTH), w, " "); regs[f] = w[2]; f = ""
                    }
                }
            }
            /^(\.visible |\.weak )?\.(entry|func)/ {
                kind = ($0 ~ /\.entry/) ? "entry" : "func"
                name = $0; sub(/^[^.]*\.(entry|func)[ \t]*/, "", name)
                sub(/^\([^)]*\)[ \t]*/, "", name); sub(/[( \t].*$/, "", name)
                body = 0; vregs = 0; local = 0
            }
            /^\{/ { body = 1 }
            body && /^[ \t]*\.reg / {
                if (match($0, /<[0-9]+>/)) vregs += substr($0, RSTART + 1, RLENGTH - 2)
                else vregs += 1
            }
            body && /^[ \t]*\.local .*__local_depot/ {
                if (match($0, /\[[0-9]+\]/)) local += substr($0, RSTART + 1, RLENGTH - 2)
            }
            body && /^\}/ {
                r = (name in regs) ? regs[name] : "-"
                s = (name in stack) ? stack[name] : "-"
                p = (name in spill) ? spill[name] : "-"
                printf "%-4s %-20s %-6s %9d %8d %10s %8s %14s\n", set, name, kind, vregs, local, r, s, p
                body = 0
            }' "$OUTDIR/set-$n.ptx"
    done
} >"$REPORT"

failed=0 warnings=0
n=0
while [ $n -lt "$nsets" ]; do
    n=$((n + 1))
    w=$(grep -c 'warning:' "$OUTDIR/set-$n.log")
    warnings=$((warnings + w))
    if [ "$(cat "$OUTDIR/set-$n.rc" 2>/dev/null)" != 0 ]; then
        failed=$((failed + 1))
        cat "$OUTDIR/set-$n.log"
        say "FAILED: set $n ($(sed -n "${n}p" "$OUTDIR/options.txt")): clang errors above"
    elif [ "$w" -gt 0 ]; then
        cat "$OUTDIR/set-$n.log"
    fi
    if [ -f "$OUTDIR/set-$n.ptxas-rc" ] && [ "$(cat "$OUTDIR/set-$n.ptxas-rc")" != 0 ]; then
        failed=$((failed + 1))
        cat "$OUTDIR/set-$n.ptxas"
        say "FAILED: set $n: ptxas rejected the PTX (above)"
    fi
done
cat "$REPORT"
secs=$(echo "$start $end" | awk '{printf "%.1f", $2 - $1}')
ptx_sets=$(grep -c '^ptx$' "$OUTDIR/depth.txt")
if [ $failed -gt 0 ]; then
    say "FAILED: $failed of $nsets option sets did not compile for nvptx64 ($secs s); see $OUTDIR"
    exit 1
fi
gpu=$(awk 'NR > 1 && $3 == "entry" && $6 != "-" {
               r = $6 + 0; if (lo == "" || r < lo) lo = r; if (r > hi) hi = r
               split($8, s, "/"); sp += s[1] + s[2]; if ($7 + 0 > st) st = $7 + 0 }
           END { if (lo != "") printf "; %s per-pixel kernels: %d-%d registers, %d spill bytes, stack <= %d B", arch, lo, hi, sp, st }' \
           arch="$ARCH" "$REPORT")
say "ok: $nsets option sets of $(echo $sources | wc -w) kernel files compiled for nvptx64 ($ptx_sets to PTX), $warnings warnings, $secs s$gpu"
