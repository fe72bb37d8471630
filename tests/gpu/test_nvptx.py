"""The nvptx check (tests/gpu/check_nvptx.sh, `make check-nvptx`) fails when
a kernel stops compiling for NVIDIA GPUs: kernels broken on purpose are
given to it through $SEGCAST_CL_DIR, the directory the library reads its
kernels from at run time.  `make check` runs the check itself on cl/."""
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
B = Path(os.environ.get("B", str(ROOT / "build")))
SCRIPT = ROOT / "tests" / "gpu" / "check_nvptx.sh"
HELPER = B / "tests" / "gpu" / "cl_programs"


def clang_has_nvptx():
    try:
        out = subprocess.run(["clang", "-print-targets"], stdout=subprocess.PIPE,
                             stderr=subprocess.DEVNULL, timeout=60).stdout.decode()
    except OSError:
        return False
    return any(line.split()[:1] == ["nvptx64"] for line in out.splitlines())


needs_nvptx = pytest.mark.skipif(not clang_has_nvptx(),
                                 reason="clang lacks the nvptx64 target")


def programs():
    """What the library compiles: (sources, option sets)."""
    if not HELPER.exists():
        pytest.fail("%s is missing: run make tests first" % HELPER)
    lines = subprocess.run([str(HELPER)], stdout=subprocess.PIPE,
                           check=True).stdout.decode().splitlines()
    sources = [l.split("\t")[1] for l in lines if l.startswith("source\t")]
    options = [l.split("\t", 1)[1] for l in lines if l.startswith("options\t")]
    return sources, options


def run_check(tmp_path, cl_dir, **env):
    """Runs the check on kernels in cl_dir, its output under tmp_path/build."""
    build = tmp_path / "build"
    (build / "tests" / "gpu").mkdir(parents=True)
    shutil.copy(HELPER, build / "tests" / "gpu" / "cl_programs")
    e = dict(os.environ, B=str(build), SEGCAST_CL_DIR=str(cl_dir), **env)
    p = subprocess.run(["sh", str(SCRIPT)], cwd=str(ROOT), env=e, timeout=300,
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    return p.returncode, p.stdout.decode(errors="replace")


def kernel_copy(tmp_path):
    d = tmp_path / "cl"
    d.mkdir()
    for name in programs()[0]:
        shutil.copy(ROOT / "cl" / name, d / name)
    # The kernels include lib/kernel/*.h from beside the folder.
    shutil.copytree(ROOT / "lib" / "kernel", tmp_path / "lib" / "kernel")
    return d


@needs_nvptx
def test_a_syntax_error_fails_the_check_and_names_the_line(tmp_path):
    d = kernel_copy(tmp_path)
    first = programs()[0][0]
    lines = (d / first).read_text().splitlines()
    lines.append("__kernel void sc_broken(__global float *o) { o[0] = 1.0f }")
    (d / first).write_text("\n".join(lines) + "\n")
    rc, out = run_check(tmp_path, d, SEGCAST_PTXAS="none")
    assert rc == 1, out
    # clang's message points into the file, not into the concatenation.
    assert "%s/%s:%d:" % (d, first, len(lines)) in out, out
    assert out.rstrip().splitlines()[-1].startswith("check-nvptx: FAILED: "), out


@needs_nvptx
def test_a_break_in_the_float_kernel_fails_exactly_the_float_sets(tmp_path):
    """Devices without doubles build other option sets; a break that only
    they see fails only their sets."""
    d = kernel_copy(tmp_path)
    first = programs()[0][0]
    with open(d / first, "a") as f:
        f.write("#if !SC_FP64\n__kernel void sc_broken(__global float *o)"
                " { o[0] = sc_no_such_function(o[0]); }\n#endif\n")
    rc, out = run_check(tmp_path, d, SEGCAST_PTXAS="none")
    assert rc == 1, out
    float_sets = [o for o in programs()[1] if "-DSC_FP64=0" in o]
    failed = [l for l in out.splitlines() if l.startswith("check-nvptx: FAILED: set ")]
    assert float_sets and len(failed) == len(float_sets), out
    assert all("-DSC_FP64=0" in l for l in failed), out
    assert "sc_no_such_function" in out


@needs_nvptx
def test_a_kernel_file_missing_from_the_directory_fails(tmp_path):
    d = kernel_copy(tmp_path)
    last = programs()[0][-1]
    (d / last).unlink()
    rc, out = run_check(tmp_path, d)
    assert rc == 1, out
    assert "%s/%s: no such kernel file" % (d, last) in out, out


def test_without_the_nvptx_target_it_says_skipped_in_one_line(tmp_path):
    fake = tmp_path / "clang"
    fake.write_text("#!/bin/sh\necho '  Registered Targets:'\necho '    x86-64 - 64-bit X86'\n")
    fake.chmod(0o755)
    rc, out = run_check(tmp_path, ROOT / "cl", SEGCAST_NVPTX_CLANG=str(fake))
    assert rc == 0, out
    assert out.splitlines() == ["check-nvptx: skipped: %s has no nvptx64 target; the "
                                "kernels were not compiled for nvptx64" % fake], out
