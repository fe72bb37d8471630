"""The exported ABI of build/libsegcast.so.0 is exactly the committed list.

tests/abi/symbols.txt holds one exported function per line, sorted, as
`nm -D` names it: name@@VERSION for the version a program links against
now, name@VERSION for an older version kept for old programs
(lib/segcast.map, lib/compat_0_1.c).  The names with @@ are exactly the
SEGCAST_API functions of include/segcast.h.  A change to the public
functions must change the header, this list and the library together; a
symbol that leaks out of the library (a helper without `static`, an
sc_* internal, an experimental function) fails here.
"""
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("B", "build"))
if not BUILD.is_absolute():
    BUILD = ROOT / BUILD
LIBRARY = BUILD / "libsegcast.so.0"
SYMBOLS = ROOT / "tests" / "abi" / "symbols.txt"
HEADER = ROOT / "include" / "segcast.h"
MAP = ROOT / "lib" / "segcast.map"

# nm symbol types of code: text, weak, indirect functions.
FUNCTION_TYPES = set("TtWwi")


def committed_list():
    return SYMBOLS.read_text().splitlines()


def exported_symbols():
    """(name@[@]version, type) of every defined dynamic symbol."""
    if shutil.which("nm") is None:
        pytest.fail("nm (binutils) is not installed")
    assert LIBRARY.exists(), f"{LIBRARY} is not built (make lib)"
    out = subprocess.run(["nm", "-D", "--defined-only", str(LIBRARY)],
                         check=True, capture_output=True, text=True).stdout
    symbols = []
    for line in out.splitlines():
        fields = line.split()
        if len(fields) < 3:
            continue
        kind, name = fields[-2], fields[-1]
        symbols.append((name, kind))
    return symbols


def version_nodes():
    """The version node names of the linker script (SEGCAST_0, SEGCAST_0.2), which nm
    lists as absolute symbols."""
    return set(re.findall(r"^\s*([\w.]+)\s*\{", MAP.read_text(), re.M))


def test_list_is_sorted_unique_segcast_names():
    names = committed_list()
    assert names, "tests/abi/symbols.txt is empty"
    assert names == sorted(set(names)), "symbols.txt must be sorted, one name each"
    bad = [n for n in names if not re.fullmatch(r"segcast_[a-z0-9_]+@@?SEGCAST_[0-9.]+", n)]
    assert not bad, f"not segcast_*@[@]SEGCAST_* names: {bad}"
    current = {n.split("@")[0] for n in names if "@@" in n}
    orphans = [n for n in names if "@@" not in n and n.split("@")[0] not in current]
    assert not orphans, f"old versions without a current one: {orphans}"


def test_list_matches_the_header():
    text = HEADER.read_text()
    declared = set(re.findall(r"SEGCAST_API[^;(]*?\b(segcast_\w+)\s*\(", text))
    listed = {n.split("@")[0] for n in committed_list() if "@@" in n}
    assert declared - listed == set(), f"declared, not listed: {sorted(declared - listed)}"
    assert listed - declared == set(), f"listed, not declared: {sorted(listed - declared)}"


def test_exported_functions_equal_the_list():
    functions = sorted(n for n, k in exported_symbols() if k in FUNCTION_TYPES)
    listed = committed_list()
    missing = sorted(set(listed) - set(functions))
    extra = sorted(set(functions) - set(listed))
    assert not missing, f"listed but not exported: {missing}"
    assert not extra, f"exported but not listed: {extra}"


def test_nothing_else_is_exported():
    nodes = version_nodes()
    leaked = [(n, k) for n, k in exported_symbols()
              if not (n.startswith("segcast_") and k in FUNCTION_TYPES)
              and not (k == "A" and n.split("@")[0] in nodes)]
    assert not leaked, f"exported symbols that are not segcast_* functions: {leaked}"
