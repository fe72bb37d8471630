"""cffi build script of the segcast bindings (API mode, out of line).

The cdef is generated from include/segcast.h itself by ``cdef_from_header``:
comments and preprocessor lines are dropped, the ``#ifdef __cplusplus``
blocks and the ``SEGCAST_EXPERIMENTAL`` section (outside the ABI promise,
not declared by the header the module is compiled against) are skipped, the
``SEGCAST_API`` marker is removed, and each object-like ``#define`` with a
constant value becomes a declaration whose value the C compiler supplies (``#define NAME ...`` for integer constants, ``static const double``
or ``static const char *const`` for the others).  Since the module is then
compiled against the same header, any difference between the two (a field,
an enum value, a signature) is a build or import error, never silent memory
corruption.

The library is linked statically from build/libsegcast.a, so the installed
extension contains exactly the library it was built with and needs no search
path at run time.  The tree is found from $SEGCAST_ROOT, else two folders up
from this file (bindings/python/ -> the repository root).
"""
import hashlib
import os
import re

from cffi import FFI

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.environ.get("SEGCAST_ROOT") or os.path.join(HERE, "..", ".."))
HEADER = os.path.join(ROOT, "include", "segcast.h")
LIBRARY = os.path.join(ROOT, "build", "libsegcast.a")

_DEFINE = re.compile(r"^#\s*define\s+([A-Za-z_]\w*)(\(?)\s*(.*)$", re.S)
_FLOAT = re.compile(r"\d\.\d*|\d[eE][-+]?\d")


def _logical_lines(text):
    """The header without comments, with backslash continuations joined."""
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    text = re.sub(r"//[^\n]*", "", text)
    return text.replace("\\\n", " ").split("\n")


def cdef_from_header(text):
    """Turns the text of segcast.h into a cdef for cffi's API mode."""
    out, constants, skip_depth, depth = [], [], None, 0
    for line in _logical_lines(text):
        stripped = line.strip()
        if stripped.startswith("#"):
            directive = stripped[1:].strip()
            if directive.startswith("if"):
                depth += 1
                # C++ only (the extern "C" braces), and the experimental
                # section, which the module's compilation does not enable.
                if skip_depth is None and ("__cplusplus" in directive
                                           or "SEGCAST_EXPERIMENTAL" in directive):
                    skip_depth = depth
            elif directive.startswith("endif"):
                if skip_depth == depth:
                    skip_depth = None
                depth -= 1
            elif skip_depth is None and directive.startswith("define"):
                m = _DEFINE.match("#" + directive)
                name, function_like, body = m.group(1), m.group(2), m.group(3).strip()
                # Include guard, the visibility marker, function-like
                # macros and initialisers ({ ... }) are not constants.
                if function_like or not body or body.startswith("{") or name == "SEGCAST_API":
                    continue
                if body.startswith('"'):
                    constants.append("static const char *const %s;" % name)
                elif _FLOAT.search(body):
                    constants.append("static const double %s;" % name)
                else:
                    constants.append("#define %s ..." % name)
            continue
        if skip_depth is None:
            out.append(re.sub(r"\bSEGCAST_API\s+", "", line).rstrip())
    declarations = re.sub(r"\n\s*\n+", "\n\n", "\n".join(out)).strip()
    return "\n".join(constants) + "\n\n" + declarations + "\n"


# Small loops the Python side needs over whole arrays; they call the
# library's own functions, so results equal the C function's bit for bit.
HELPERS_CDEF = """
void segcast_py_segment_weight(const double *alpha, const double *n, double *out, size_t count);
void segcast_py_segment_weightf(const float *alpha, const float *n, float *out, size_t count);
void segcast_py_segment_opacity(const double *alpha, const double *n, double *out, size_t count);
void segcast_py_segment_opacityf(const float *alpha, const float *n, float *out, size_t count);
extern "Python" int segcast_py_progress(void *user, double fraction);
"""

HELPERS_SOURCE = """
#include "segcast.h"
#define SEGCAST_PY_LOOP(name, type, fn) \\
    static void name(const type *a, const type *n, type *out, size_t count) \\
    { for (size_t i = 0; i < count; i++) out[i] = fn(a[i], n[i]); }
SEGCAST_PY_LOOP(segcast_py_segment_weight, double, segcast_segment_weight)
SEGCAST_PY_LOOP(segcast_py_segment_weightf, float, segcast_segment_weightf)
SEGCAST_PY_LOOP(segcast_py_segment_opacity, double, segcast_segment_opacity)
SEGCAST_PY_LOOP(segcast_py_segment_opacityf, float, segcast_segment_opacityf)
"""


def sha256(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def make_ffibuilder():
    if not os.path.exists(HEADER):
        raise RuntimeError("segcast bindings: no header at %s (set SEGCAST_ROOT)" % HEADER)
    if not os.path.exists(LIBRARY):
        raise RuntimeError("segcast bindings: no library at %s: run `make lib` in %s first"
                           % (LIBRARY, ROOT))
    with open(HEADER) as f:
        header = f.read()
    builder = FFI()
    builder.cdef(cdef_from_header(header) + HELPERS_CDEF)
    builder.set_source(
        "segcast._segcast", HELPERS_SOURCE,
        include_dirs=[os.path.join(ROOT, "include")],
        extra_objects=[LIBRARY],
        libraries=["m", "pthread", "dl"],
        extra_compile_args=["-std=c99"],
        # Rebuild the extension when the library or the header changes.
        depends=[LIBRARY, HEADER],
    )
    return builder


def write_build_info(package_dir):
    """segcast/_libpath.py: where the library came from (git-ignored)."""
    with open(os.path.join(package_dir, "_libpath.py"), "w") as f:
        f.write('"""Written by segcast_build.py: the library this build links."""\n')
        f.write("LIBRARY = %r\nLIBRARY_SHA256 = %r\n" % (LIBRARY, sha256(LIBRARY)))
        f.write("HEADER = %r\nHEADER_SHA256 = %r\n" % (HEADER, sha256(HEADER)))


ffibuilder = make_ffibuilder()

if __name__ == "__main__":
    ffibuilder.compile(verbose=True)
