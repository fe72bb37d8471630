"""The ABI gate (tests/abi/abi_gate.py, make check-abi) and what it protects.

* It passes on this build, and fails on copies of the library broken the
  ways a careless change would break it: a member of the 0.1 settings
  layout retyped or two swapped, a public function no longer exported.
  With the soname bumped, the same break passes: deliberately.
* A program built with the 0.1 header (tests/abi/segcast-0.1.h) and linked
  against the 0.1 symbol set (a stub with soname libsegcast.so.0 exporting
  the baseline's symbols @SEGCAST_0, as the 0.1 library did) runs against
  this library and writes exactly what the same program built with the
  current header writes (statistics, image bits), except that its
  defaults are 0.1's (early_stop 1: the image it rendered before).
  Without the compat entry points it would not (a negative control).

The broken copies are linked from the objects of the plain build
($B/lib), with one file recompiled or another linker script.
"""
import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("B", "build"))
if not BUILD.is_absolute():
    BUILD = ROOT / BUILD
LIBRARY = BUILD / "libsegcast.so.0"
ABI = ROOT / "tests" / "abi"
GATE = ABI / "abi_gate.py"
CC = os.environ.get("CC", "cc")
LIB_CFLAGS = ["-std=c99", "-O2", "-g", "-fPIC", "-fvisibility=hidden", "-ffp-contract=off",
              "-D_POSIX_C_SOURCE=200809L", "-I" + str(ROOT / "include"),
              "-I" + str(ROOT / "lib")]


def sanitized():
    out = subprocess.run(["nm", "-D", str(LIBRARY)], capture_output=True, text=True).stdout
    return "__asan_init" in out


pytestmark = [
    pytest.mark.skipif(not LIBRARY.exists(), reason="library not built (make lib)"),
    pytest.mark.skipif(LIBRARY.exists() and sanitized(),
                       reason="sanitizer build: its objects need the sanitizer runtime; "
                              "the plain build runs these"),
]


def need(tool):
    if shutil.which(tool) is None:
        pytest.fail("%s is not installed (tools/setup-deps.sh installs abigail-tools)" % tool)


def gate(library):
    need("abidiff")
    return subprocess.run(["python3", str(GATE), str(library), str(ROOT / "include")],
                          capture_output=True, text=True)


def objects(without=()):
    objs = sorted(BUILD.glob("lib/*.o")) + sorted(BUILD.glob("lib/simd/*.o"))
    # Only the objects of sources that exist (and the embedded kernels): a
    # build tree keeps the objects of files since removed or renamed.
    objs = [o for o in objs if o.name not in without and
            (o.name == "cl_embedded.o" or
             (ROOT / o.relative_to(BUILD)).with_suffix(".c").exists())]
    assert any(o.name == "render.o" for o in objs), "no library objects in %s/lib" % BUILD
    return [str(o) for o in objs]


def link(out, objs, script, soname="libsegcast.so.0"):
    subprocess.run([CC, "-shared", "-Wl,-soname," + soname, "-Wl,--version-script=" + str(script),
                    "-Wl,--no-undefined", *objs, "-o", str(out), "-lm", "-lpthread", "-ldl"],
                   check=True)
    return out


def compat_with(tmp_path, old, new):
    """lib/compat_0_1.c with one edit, compiled: the path of its object."""
    text = (ROOT / "lib" / "compat_0_1.c").read_text()
    assert text.count(old) == 1, old
    src = tmp_path / "compat_0_1.c"
    src.write_text(text.replace(old, new))
    obj = tmp_path / "compat_0_1.o"
    subprocess.run([CC, *LIB_CFLAGS, "-c", str(src), "-o", str(obj)], check=True)
    return str(obj)


def test_gate_passes_on_this_build():
    r = gate(LIBRARY)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "compatible with 0.1" in r.stdout


@pytest.mark.parametrize("old,new,what", [
    ("    uint32_t max_length;\n    double gradient_similarity;",
     "    uint64_t max_length;\n    double gradient_similarity;", "max_length"),
    ("    uint32_t threads;\n    uint32_t tile_size;",
     "    uint32_t tile_size;\n    uint32_t threads;", "threads"),
    ("    uint64_t composites;\n    uint64_t terminated_rays;",
     "    uint64_t terminated_rays;\n    uint64_t composites;", "composites"),
])
def test_gate_fails_on_a_broken_0_1_layout(tmp_path, old, new, what):
    objs = objects(without={"compat_0_1.o"}) + [compat_with(tmp_path, old, new)]
    broken = link(tmp_path / "libsegcast.so.0", objs, ROOT / "lib" / "segcast.map")
    r = gate(broken)
    assert r.returncode != 0, r.stdout
    assert "INCOMPATIBLE" in r.stdout and what in r.stdout, r.stdout


def hiding(tmp_path, name):
    """The library's linker script with one public function made local."""
    text = (ROOT / "lib" / "segcast.map").read_text()
    script = tmp_path / "hiding.map"
    script.write_text(re.sub(r"local:\n", "local:\n    %s;\n" % name, text, count=1))
    return script


def test_gate_fails_on_a_removed_function(tmp_path):
    broken = link(tmp_path / "libsegcast.so.0", objects(), hiding(tmp_path, "segcast_tf_retain"))
    r = gate(broken)
    assert r.returncode != 0, r.stdout
    assert "segcast_tf_retain" in r.stdout and "Removed" in r.stdout, r.stdout


def test_a_deliberate_soname_bump_passes(tmp_path):
    broken = link(tmp_path / "libsegcast.so.1", objects(), hiding(tmp_path, "segcast_tf_retain"),
                  soname="libsegcast.so.1")
    r = gate(broken)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "major bump" in r.stdout


# --- A 0.1 program against this library ----------------------------------------

def stub_0_1(tmp_path):
    """A link-time stand-in for the 0.1 library: its soname and its symbols,
    every one at SEGCAST_0, as listed by the baseline."""
    root = ET.parse(ABI / "libsegcast-0.1.abi").getroot()
    names = [e.get("name") for e in root.iter("elf-symbol")]
    assert "segcast_render" in names
    d = tmp_path / "stub"
    d.mkdir()
    (d / "stub.c").write_text("".join("void %s(void) {}\n" % n for n in names))
    (d / "stub.map").write_text("SEGCAST_0 { global: *; };\n")
    subprocess.run([CC, "-shared", "-fPIC", str(d / "stub.c"), "-Wl,--version-script=" +
                    str(d / "stub.map"), "-Wl,-soname,libsegcast.so.0", "-o",
                    str(d / "libsegcast.so")], check=True)
    return d


def build_client(tmp_path, name, header, include, libdir):
    exe = tmp_path / name
    subprocess.run([CC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-I" + str(include),
                    '-DSEGCAST_HEADER="%s"' % header, str(ABI / "client.c"),
                    "-L" + str(libdir), "-lsegcast", "-o", str(exe)], check=True)
    return exe


def run_client(exe, libdir, out):
    env = dict(os.environ, LD_LIBRARY_PATH=str(libdir))
    return subprocess.run([str(exe), str(out)], env=env, capture_output=True, text=True,
                          timeout=120)


def bound_versions(exe):
    out = subprocess.run(["objdump", "-T", str(exe)], capture_output=True, text=True,
                         check=True).stdout
    return {n: v for v, n in re.findall(r"\((SEGCAST_[0-9.]+)\)\s+(segcast_\w+)", out)}


@pytest.fixture(scope="module")
def clients(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("clients")
    old = build_client(tmp, "client-0.1", "segcast-0.1.h", ABI, stub_0_1(tmp))
    new = build_client(tmp, "client-new", "segcast.h", ROOT / "include", BUILD)
    return tmp, old, new


def test_the_0_1_program_binds_to_the_0_1_symbols(clients):
    _, old, new = clients
    assert bound_versions(old)["segcast_render"] == "SEGCAST_0"
    assert bound_versions(old)["segcast_settings_default"] == "SEGCAST_0"
    assert bound_versions(new)["segcast_render"] == "SEGCAST_0.2"
    assert bound_versions(new)["segcast_volume_create"] == "SEGCAST_0"


def test_a_0_1_program_renders_the_same_bits(clients):
    tmp, old, new = clients
    a, b = tmp / "old.out", tmp / "new.out"
    r = run_client(old, BUILD, a)
    assert r.returncode == 0, r.stderr
    r = run_client(new, BUILD, b)
    assert r.returncode == 0, r.stderr
    old_defaults, old_rest = a.read_bytes().split(b"\n", 1)
    new_defaults, new_rest = b.read_bytes().split(b"\n", 1)
    assert old_rest == new_rest
    # The defaults are the header's: 0.1 had early_stop 1, 0.2 1 - 2^-9.
    assert old_defaults == b"method 1 step 0.5 S 3 M 3 G -1 n 3 rep 0 stop 1"
    assert new_defaults == b"method 1 step 0.5 S 3 M 3 G -1 n 3 rep 0 stop 0.998046875"


def test_without_the_compat_entry_points_it_would_break(clients, tmp_path):
    """The negative control: the new structs behind the old symbols (no
    compat file, one version node) make the 0.1 program fail or differ."""
    _, old, new = clients
    script = tmp_path / "one-node.map"
    script.write_text("SEGCAST_0 { global: segcast_*; local: *; };\n")
    naive = tmp_path / "naive"
    naive.mkdir()
    link(naive / "libsegcast.so.0", objects(without={"compat_0_1.o", "compat_0_2.o", "compat_0_3.o"}), script)
    good, bad = tmp_path / "good.out", tmp_path / "bad.out"
    assert run_client(new, BUILD, good).returncode == 0
    r = run_client(old, naive, bad)
    assert r.returncode != 0 or bad.read_bytes() != good.read_bytes()


def test_gate_fails_on_a_new_function_in_the_0_1_node(tmp_path):
    text = (ROOT / "lib" / "segcast.map").read_text()
    assert text.count("    segcast_volume_orientation;\n") == 1
    script = tmp_path / "forgot.map"
    script.write_text(text.replace("    segcast_volume_orientation;\n", ""))
    broken = link(tmp_path / "libsegcast.so.0", objects(), script)
    r = gate(broken)
    assert r.returncode != 0, r.stdout
    assert "segcast_volume_orientation@SEGCAST_0: added to the node 0.1" in r.stdout, r.stdout
