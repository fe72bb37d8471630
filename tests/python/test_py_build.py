"""The bindings are generated from include/segcast.h and linked with this
tree's library: every function and constant of the header is reachable,
and the installed module was built from the current header and library."""
import hashlib
import importlib.util
import os
import re

import pytest

import segcast
from segcast import ffi, lib

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
HEADER = os.path.join(ROOT, "include", "segcast.h")


def header_text():
    with open(HEADER) as f:
        return f.read()


def load_builder():
    # segcast_build.py builds the FFI at import (and needs the library); we
    # only want its cdef generator, so execute the file up to that point.
    path = os.path.join(ROOT, "bindings", "python", "segcast_build.py")
    with open(path) as f:
        source = f.read().split("\nffibuilder = ")[0]
    module = {"__file__": path, "__name__": "segcast_build_test"}
    exec(compile(source, path, "exec"), module)
    return module


def test_every_function_of_the_header_is_bound():
    text = re.sub(r"/\*.*?\*/", "", stable_part(header_text()), flags=re.S)
    functions = set(re.findall(r"\b(segcast_\w+)\s*\(", text))
    assert len(functions) >= 38
    for name in sorted(functions):
        assert callable(getattr(lib, name)), name


def stable_part(text):
    """The header without its SEGCAST_EXPERIMENTAL section, which the
    bindings do not declare (outside the ABI promise)."""
    start = text.index("#if defined(SEGCAST_EXPERIMENTAL)")
    end = text.index("#endif /* SEGCAST_EXPERIMENTAL */")
    return text[:start] + text[end:]


def test_every_constant_of_the_header_is_bound():
    text = stable_part(header_text())
    for name, body in re.findall(r"^#define (SEGCAST_[A-Z_]+)[ \t]+(.+)$", text, flags=re.M):
        # The visibility marker, and initialisers ({ ... }) are not values.
        if name in ("SEGCAST_API",) or body.startswith("{"):
            continue
        value = getattr(lib, name)
        if body.startswith('"'):
            assert ffi.string(value).decode() == body.strip('"')
    assert lib.SEGCAST_MAX_DIM == 1 << 16 and lib.SEGCAST_MAX_VOXELS == 1 << 34
    assert lib.SEGCAST_MIN_STEP == 1.0 / 1024.0 and lib.SEGCAST_MAX_THREADS == 256
    # Enums and structs come from the header too (checked by the compiler).
    assert lib.SEGCAST_ERROR_NOT_FOUND == 8 and lib.SEGCAST_SRC_FIXED == 2
    assert lib.SEGCAST_ERROR_CANCELLED == 9
    assert ffi.sizeof("segcast_settings") > 100 and ffi.sizeof("segcast_stats") > 128


def test_cdef_is_generated_from_the_header():
    builder = load_builder()
    cdef = builder["cdef_from_header"](header_text())
    assert "#" not in cdef.replace("#define", "")   # no preprocessor left
    assert "SEGCAST_API" not in cdef and 'extern "C"' not in cdef
    assert "#define SEGCAST_MAX_DIM ..." in cdef
    assert "static const double SEGCAST_MIN_STEP;" in cdef
    # cffi parses it as it stands: a new declaration in the header shows up.
    cffi = pytest.importorskip("cffi")
    extra = header_text().replace("#ifdef __cplusplus\n}",
                                  "SEGCAST_API int segcast_test_probe(double x);\n"
                                  "#ifdef __cplusplus\n}", 1)
    generated = builder["cdef_from_header"](extra)
    assert "\nint segcast_test_probe(double x);" in generated
    cffi.FFI().cdef(generated)
    # The experimental section stays out (the module is not compiled with
    # SEGCAST_EXPERIMENTAL), and so does the stats initialiser.
    marker = "#define SEGCAST_H_EXPERIMENTAL\n"
    assert marker in header_text()
    extra = header_text().replace(marker, marker + "int segcast_experimental_probe(void);\n")
    generated = builder["cdef_from_header"](extra)
    assert "segcast_experimental_probe" not in generated
    assert "SEGCAST_STATS_INIT" not in generated and "SEGCAST_H_EXPERIMENTAL" not in generated
    assert "typedef int (*segcast_progress_fn)(void *user, double fraction);" in generated


def test_built_from_this_trees_library_and_header():
    info = segcast._libpath
    assert info is not None
    assert os.path.samefile(info.HEADER, HEADER)
    with open(info.HEADER, "rb") as f:
        assert hashlib.sha256(f.read()).hexdigest() == info.HEADER_SHA256, (
            "include/segcast.h changed after the bindings were built: run `make venv`")
    library = os.path.join(ROOT, "build", "libsegcast.a")
    if not os.path.samefile(info.LIBRARY, library):
        pytest.skip("bindings built from another tree: %s" % info.LIBRARY)
    with open(library, "rb") as f:
        assert hashlib.sha256(f.read()).hexdigest() == info.LIBRARY_SHA256, (
            "build/libsegcast.a changed after the bindings were built: run `make venv`")


def test_extension_links_the_library_statically():
    # No run-time search for libsegcast: the extension has no DT_NEEDED on it.
    path = importlib.util.find_spec("segcast._segcast").origin
    with open(path, "rb") as f:
        assert b"libsegcast.so" not in f.read()
