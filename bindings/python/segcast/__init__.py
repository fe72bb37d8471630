"""segcast: volume ray casting with TRC and SRC, numpy in, numpy out.

Python bindings of the C library segcast (include/segcast.h, the reference
of every semantic; equation numbers are those of Zhang, Sun and Zhang, "Ray
casting algorithm using segment composition", 2007).

Example::

    import segcast
    vol = segcast.Volume(segcast.phantom("shepp-logan", 64))
    tf = segcast.TransferFunction.preset("shepp-logan")
    cam = segcast.Camera.looking(vol, "-y", "+z")
    image, stats = segcast.render(vol, tf, cam, 128, 128, method="src")
    # image: (128, 128, 4) float32, premultiplied RGBA, row 0 at the top
    plt.imshow(segcast.to_uint8(image))   # over black; not plt.imshow(image)

Conventions
    * A numpy volume is indexed (z, y, x) by default: its C-order memory is
      the library's x-fastest layout, so the C dims are (nx, ny, nz) =
      shape[::-1].  ``Volume(array, axes="xyz")`` declares an array indexed
      [i, j, k] instead (nibabel's and pynrrd's, in Fortran order: borrowed
      as it is); a Fortran-ordered array without ``axes=`` is refused rather
      than read with x and z swapped.  World coordinates, spacing, origin and
      cameras are given in (x, y, z) order, like the C API (and SimpleITK);
      ``affine=`` (nibabel's 4 x 4), ``origin=`` and ``direction=`` place
      the volume in the world (segcast.h, "World coordinates"), and
      ``Volume.from_nibabel(img)`` / ``Volume.from_nrrd(data, header)`` do
      all of it for those libraries' images (RAS world).
    * Arrays reach C without a copy when they are C-contiguous, aligned, in
      native byte order and of dtype uint8, uint16, int16 or float32 (volumes)
      or float32 (samples, images).  Any other dtype or layout is converted
      only with ``copy=True``; otherwise a TypeError (dtype) or ValueError
      (layout) names what is wrong.  Sequences that are not numpy arrays have
      no buffer to share and are converted.
    * Errors of the C library raise ``segcast.Error`` subclasses that carry the
      library's message and ``.status`` (a ValueError, TypeError or
      MemoryError too where that fits); arguments checked on the Python side
      raise plain TypeError or ValueError.
    * The GIL is released during every C call (cffi does that around calls
      of an API-mode module), so renders in several Python threads run in
      parallel; each thread gets its own library context.

Why cffi's API mode (as in cryptography) rather than ABI mode (as in
python-soundfile): soundfile binds a library it did not build, found at run
time, and ships one pure-Python wheel; segcast is built from source in the
same tree, with a C compiler at hand, and its API passes structs
(segcast_settings, segcast_stats) whose layout must match.  In API mode the
cdef, generated from include/segcast.h by segcast_build.py, is compiled
against that same header, so the compiler checks every signature, struct
layout, enum value and constant, and a drift breaks the build instead of
memory.  The library is linked statically from build/libsegcast.a into the
extension, so the installed package always finds exactly the library it was
built with; segcast._libpath records its path and hash.
"""
import numbers
import threading

import numpy as np

from ._segcast import ffi, lib

try:  # written by the build: where the linked library came from
    from . import _libpath
except ImportError:  # pragma: no cover - built by other means
    _libpath = None

__all__ = [
    "__version__", "Error", "NullArgumentError", "InvalidArgumentError",
    "LimitError", "OutOfMemoryError", "UnsupportedError", "BackendError",
    "ThreadError", "NotFoundError", "CancelledError", "segment_weight", "segment_opacity",
    "TransferFunction", "Volume", "split_affine", "Camera", "composite", "render",
    "phantom", "phantom_names", "image_compare", "isa_supported", "isa_best",
    "opencl_devices", "to_uint8",
]

#: The C library's version, segcast_version().
__version__ = ffi.string(lib.segcast_version()).decode("ascii")


# --- Errors ----------------------------------------------------------------

class Error(Exception):
    """A failed call of the C library: ``.status`` is the segcast_status
    code, ``.status_name`` its constant name, ``str()`` the library's
    message (which function, which argument, which limit)."""

    def __init__(self, status, message):
        super().__init__(message)
        self.status = int(status)
        self.status_name = ffi.string(lib.segcast_status_name(status)).decode("ascii")


class NullArgumentError(Error, TypeError):
    """SEGCAST_ERROR_NULL_ARGUMENT: a required object was missing."""


class InvalidArgumentError(Error, ValueError):
    """SEGCAST_ERROR_INVALID_ARGUMENT: a value out of its documented range."""


class LimitError(Error, ValueError):
    """SEGCAST_ERROR_LIMIT: a size beyond a documented limit."""


class OutOfMemoryError(Error, MemoryError):
    """SEGCAST_ERROR_OUT_OF_MEMORY: an allocation of the library failed."""


class UnsupportedError(Error):
    """SEGCAST_ERROR_UNSUPPORTED: valid, but not available here (an ISA the
    CPU lacks, no OpenCL platform)."""


class BackendError(Error, RuntimeError):
    """SEGCAST_ERROR_BACKEND: the OpenCL backend failed."""


class ThreadError(Error, RuntimeError):
    """SEGCAST_ERROR_THREAD: a worker thread could not be started."""


class NotFoundError(Error, ValueError):
    """SEGCAST_ERROR_NOT_FOUND: an unknown preset, phantom or device name."""


class CancelledError(Error):
    """SEGCAST_ERROR_CANCELLED: render's progress callable returned True.
    `image` holds the cancelled image: the finished tiles as rendered, every
    other pixel the background."""
    image = None


_ERRORS = {
    lib.SEGCAST_ERROR_NULL_ARGUMENT: NullArgumentError,
    lib.SEGCAST_ERROR_INVALID_ARGUMENT: InvalidArgumentError,
    lib.SEGCAST_ERROR_LIMIT: LimitError,
    lib.SEGCAST_ERROR_OUT_OF_MEMORY: OutOfMemoryError,
    lib.SEGCAST_ERROR_UNSUPPORTED: UnsupportedError,
    lib.SEGCAST_ERROR_BACKEND: BackendError,
    lib.SEGCAST_ERROR_THREAD: ThreadError,
    lib.SEGCAST_ERROR_NOT_FOUND: NotFoundError,
    lib.SEGCAST_ERROR_CANCELLED: CancelledError,
}


def _check(status, ctx=None, what=None):
    """Raises the Error subclass of a failed status with ctx's message."""
    if status == lib.SEGCAST_OK:
        return
    message = ffi.string(lib.segcast_last_error(ctx)).decode("utf-8", "replace") if ctx else ""
    if not message:
        message = "%s failed" % (what or "segcast")
    raise _ERRORS.get(status, Error)(status, message)


# --- Contexts: one per Python thread (a context must not be shared) --------

_local = threading.local()


def _context():
    ctx = getattr(_local, "ctx", None)
    if ctx is None:
        out = ffi.new("segcast_context **")
        _check(lib.segcast_context_create(out), None, "segcast_context_create")
        ctx = _local.ctx = ffi.gc(out[0], lib.segcast_context_destroy)
    return ctx


# --- Arrays ----------------------------------------------------------------

_VOLUME_DTYPES = {
    np.dtype(np.uint8): lib.SEGCAST_UINT8,
    np.dtype(np.uint16): lib.SEGCAST_UINT16,
    np.dtype(np.int16): lib.SEGCAST_INT16,
    np.dtype(np.float32): lib.SEGCAST_FLOAT32,
}


def _c_array(x, name, dtypes, copy, convert_to=np.float32):
    """x as an array that C can read in place: C-contiguous, aligned, native
    byte order, dtype in `dtypes`.  A numpy array that already is one is
    returned as is (no copy); otherwise it is converted (to its own dtype in
    native order when that is allowed, else to `convert_to`) only with
    copy=True.  Non-arrays are always converted (no buffer to share)."""
    if not isinstance(x, np.ndarray):
        x = np.asarray(x)
        if x.dtype not in dtypes:
            x = x.astype(convert_to)
        copy = True
    native = x.dtype.newbyteorder("=") if x.dtype.byteorder not in "=|" else x.dtype
    dtype_ok = x.dtype in dtypes and x.dtype.isnative
    layout_ok = x.flags.c_contiguous and x.flags.aligned
    if dtype_ok and layout_ok:
        return x
    if not copy:
        allowed = ", ".join(str(d) for d in dtypes)
        if not dtype_ok:
            raise TypeError("%s: dtype %s%s is not one of %s (native byte order); "
                            "pass copy=True to convert" % (
                                name, x.dtype, "" if x.dtype.isnative else " (byte-swapped)",
                                allowed))
        raise ValueError("%s: layout is not C-contiguous and aligned (strides %s for "
                         "shape %s); pass copy=True to copy it into C order (the same "
                         "indexing)" % (name, x.strides, x.shape))
    target = native if native in dtypes else np.dtype(convert_to)
    return np.ascontiguousarray(x, dtype=target)


def _pointer(ctype, array):
    """A C pointer ("float *", ...) to the array's own memory (no copy); the
    cdata holds the array's buffer while it lives."""
    return ffi.from_buffer(ctype.replace(" *", "[]"), array, require_writable=False)


def _vec3(v, name):
    return ffi.new("double[3]", _reals(v, name, 3))


def _enum(value, table, name):
    try:
        return table[value]
    except (KeyError, TypeError):
        raise ValueError("%s: %r is not one of %s" % (name, value, ", ".join(map(repr, table))))


# --- Arguments: the one place where Python values become C numbers ------------
#
# An integer argument takes an int or a numpy integer, never a bool, a float
# (64.7 is not truncated) or a str; a real one any real number but a bool or
# a str; a sequence exactly its length.  Every error names the argument.

_SIZE_MAX = 2 ** (8 * ffi.sizeof("size_t")) - 1
_UINT32_MAX = 2 ** 32 - 1


def _integer(value, name, lo, hi, limit=None):
    """value as an int in lo..hi.  Past hi: ValueError, or the library's
    LimitError when `limit` names the C limit, so that a size is refused
    before anything is allocated for it."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise TypeError("%s: expected an integer, got %r (%s)"
                        % (name, value, type(value).__name__))
    value = int(value)
    if value < lo:
        raise ValueError("%s %d: must be >= %d" % (name, value, lo))
    if value > hi:
        message = "%s %d: out of range, at most %d%s" % (
            name, value, hi, " (%s)" % limit if limit else "")
        raise LimitError(lib.SEGCAST_ERROR_LIMIT, message) if limit else ValueError(message)
    return value


def _real(value, name):
    """value as a float: any real number (int, float, numpy), not a bool or a
    str.  Ranges are the library's to check."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError("%s: expected a number, got %r (%s)"
                        % (name, value, type(value).__name__))
    return float(value)


def _sequence(values, name, length, item, what="numbers"):
    """[item(v, "name[i]") for the `length` elements of values]."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
        raise TypeError("%s: expected %d %s, got %r" % (name, length, what, values))
    if len(values) != length:
        raise ValueError("%s: expected %d %s, got %d: %r"
                         % (name, length, what, len(values), values))
    return [item(v, "%s[%d]" % (name, i)) for i, v in enumerate(values)]


def _reals(values, name, length):
    return _sequence(values, name, length, _real)


# --- Eq. 7 -------------------------------------------------------------------

def _weight_like(fn_double, fn_float, alpha, n):
    # alpha decides the precision; n is a count (often an integer array).
    a, m = np.asarray(alpha), np.asarray(n)
    dtype = np.float32 if a.dtype == np.float32 else np.float64
    scalar = a.ndim == 0 and m.ndim == 0
    shape = np.broadcast_shapes(a.shape, m.shape)
    a = np.array(np.broadcast_to(a, shape), dtype=dtype, order="C")
    m = np.array(np.broadcast_to(m, shape), dtype=dtype, order="C")
    out = np.empty(shape, dtype)
    ctype = "float *" if dtype == np.float32 else "double *"
    (fn_float if dtype == np.float32 else fn_double)(
        _pointer(ctype, a), _pointer(ctype, m), _pointer(ctype, out), out.size)
    return out[()] if scalar else out


def segment_weight(alpha, n):
    """W(alpha, n) = sum_{k<n} (1 - alpha)^k, the segment weight of eq. 7.

    Broadcasts over arrays; the dtype of alpha decides: float32 alpha (an
    array or a numpy scalar) gives float32 (segcast_segment_weightf), any
    other float64 (segcast_segment_weight), whatever the dtype of the count
    n.  Real n >= 0 extends it as (1 - (1-alpha)^n) / alpha, evaluated
    stably: W -> n as alpha -> 0, W = 1 at alpha = 1; NaN outside alpha in
    [0, 1] and finite n >= 0.  The values are those of the C function,
    element by element."""
    return _weight_like(lib.segcast_py_segment_weight, lib.segcast_py_segment_weightf,
                        alpha, n)


def segment_opacity(alpha, n):
    """The opacity of n samples of opacity alpha, 1 - (1-alpha)^n =
    alpha * W(alpha, n) (eq. 7-8); broadcasting and dtypes as segment_weight."""
    return _weight_like(lib.segcast_py_segment_opacity, lib.segcast_py_segment_opacityf,
                        alpha, n)


# --- Transfer functions ----------------------------------------------------------

class TransferFunction:
    """A transfer function: a (K, 4) table of non-premultiplied r, g, b and
    opacity per `unit` world units (K >= 2), over the value domain (lo, hi);
    entry k sits at lo + k (hi - lo) / (K - 1), values are clamped to the
    domain.  At a step dt every entry's opacity is corrected,
    alpha_k = 1 - (1 - a_k)^(dt / unit), then samples are interpolated
    linearly (see segcast.h, "Classification").

    Attributes: ``table`` (a read-only float32 (K, 4) copy), ``domain``
    (lo, hi) and ``unit``.  The table is copied by the library, so any dtype
    of numbers in [0, 1] is accepted."""

    def __init__(self, table, domain, unit=1.0):
        table = np.ascontiguousarray(table, dtype=np.float32)
        if table.ndim != 2 or table.shape[1] != 4:
            raise ValueError("table: expected shape (K, 4), got %s" % (table.shape,))
        lo, hi = _pair(domain, "domain")
        ctx = _context()
        out = ffi.new("segcast_tf **")
        _check(lib.segcast_tf_create_table(ctx, _pointer("float *", table), table.shape[0],
                                           lo, hi, _real(unit, "unit"), out), ctx)
        self._adopt(out[0])

    def _adopt(self, handle):
        self._handle = ffi.gc(handle, lib.segcast_tf_release)
        rgba = ffi.new("const float **")
        entries = ffi.new("size_t *")
        lo, hi, unit = ffi.new("double *"), ffi.new("double *"), ffi.new("double *")
        _check(lib.segcast_tf_info(self._handle, rgba, entries, lo, hi, unit))
        table = np.frombuffer(ffi.buffer(rgba[0], entries[0] * 16), np.float32)
        self.table = table.reshape(entries[0], 4).copy()
        self.table.setflags(write=False)
        self.domain = (lo[0], hi[0])
        self.unit = unit[0]

    @classmethod
    def from_points(cls, opacity, color=None, domain=None, size=256, unit=1.0):
        """From piecewise-linear control points, as vtkPiecewiseFunction and
        vtkColorTransferFunction define them: ``opacity=[(v, a), ...]``,
        ``color=[(v, (r, g, b)), ...]`` (default white), values strictly
        increasing, constant beyond the first and last point; sampled at
        `size` table entries over ``domain`` (default: from the smallest to
        the largest control value)."""
        op = [tuple(_reals(p, "opacity[%d]" % i, 2)) for i, p in enumerate(opacity)]
        if color is None:
            color = [(op[0][0] if op else 0.0, (1.0, 1.0, 1.0))]
        col = []
        for i, point in enumerate(color):
            v, rgb = _sequence(point, "color[%d]" % i, 2, lambda x, name: x,
                               "items: (value, (r, g, b))")
            col.append([_real(v, "color[%d] value" % i)] + _reals(rgb, "color[%d] rgb" % i, 3))
        if not op or not col:
            raise ValueError("from_points: at least one opacity and one color point")
        if domain is None:
            values = [p[0] for p in op] + [p[0] for p in col]
            domain = (min(values), max(values))
        lo, hi = _pair(domain, "domain")
        ctx = _context()
        out = ffi.new("segcast_tf **")
        _check(lib.segcast_tf_create_points(
            ctx, ffi.new("double[]", [x for p in op for x in p]), len(op),
            ffi.new("double[]", [x for p in col for x in p]), len(col),
            lo, hi, _integer(size, "from_points: size", 0, _SIZE_MAX), _real(unit, "unit"),
            out), ctx)
        self = cls.__new__(cls)
        self._adopt(out[0])
        return self

    @classmethod
    def preset(cls, name):
        """A named preset of the library: "mri-soft" (the standard scenes'
        TF) and one per phantom; see preset_names()."""
        ctx = _context()
        out = ffi.new("segcast_tf **")
        _check(lib.segcast_tf_create_preset(ctx, _cstr(name, "name"), out), ctx)
        self = cls.__new__(cls)
        self._adopt(out[0])
        return self

    @staticmethod
    def preset_names():
        """The names of the library's presets."""
        return _names(lib.segcast_tf_preset_name)

    def __repr__(self):
        return "TransferFunction(%d entries, domain=%r, unit=%r)" % (
            len(self.table), self.domain, self.unit)


def _pair(v, name):
    lo, hi = _reals(v, name, 2)
    return lo, hi


def _cstr(s, name):
    if not isinstance(s, str):
        raise TypeError("%s: expected a str, got %s" % (name, type(s).__name__))
    return s.encode("utf-8")


def _names(fn):
    names, i = [], 0
    while True:
        p = fn(i)
        if p == ffi.NULL:
            return names
        names.append(ffi.string(p).decode("utf-8"))
        i += 1


# --- Volumes ---------------------------------------------------------------------

# Signs that take a NRRD space's coordinates to RAS (segcast's world, as the
# segcast command's): negate the axes whose letter is the opposite of R, A, S.
_NRRD_SPACES = {
    "right-anterior-superior": (1, 1, 1), "ras": (1, 1, 1),
    "left-anterior-superior": (-1, 1, 1), "las": (-1, 1, 1),
    "left-posterior-superior": (-1, -1, 1), "lps": (-1, -1, 1),
    "right-anterior-superior-time": (1, 1, 1), "rast": (1, 1, 1),
    "left-anterior-superior-time": (-1, 1, 1), "last": (-1, 1, 1),
    "left-posterior-superior-time": (-1, -1, 1), "lpst": (-1, -1, 1),
    # Spaces without an anatomical meaning are taken as given.
    "scanner-xyz": (1, 1, 1), "scanner-xyz-time": (1, 1, 1),
    "3d-right-handed": (1, 1, 1), "3d-left-handed": (1, 1, 1),
    "3d-right-handed-time": (1, 1, 1), "3d-left-handed-time": (1, 1, 1),
}


def _orthonormality(d):
    return float(np.abs(d.T @ d - np.eye(3)).max())


def split_affine(affine):
    """(spacing, direction, origin) of a 4 x 4 index-to-world matrix like
    nibabel's: column c of the upper 3 x 3 is direction[:, c] * spacing[c],
    the last column (origin, 1).  The columns must be orthogonal within
    1e-4 once their lengths are divided out (no shear: segcast volumes are
    rotations, possibly mirrored, with a spacing per axis)."""
    a = np.asarray(affine, dtype=np.float64)
    if a.shape != (4, 4):
        raise ValueError("affine: expected a 4 x 4 matrix, got shape %s" % (a.shape,))
    if not np.isfinite(a).all():
        raise ValueError("affine: has non-finite entries: %s" % (a.tolist(),))
    if not np.array_equal(a[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValueError("affine: last row must be (0, 0, 0, 1), got %s" % (a[3].tolist(),))
    spacing = np.linalg.norm(a[:3, :3], axis=0)
    if not (spacing > 0).all():
        raise ValueError("affine: column %d of the 3 x 3 part is zero: index axis %d has "
                         "no direction" % ((int(np.argmin(spacing)),) * 2))
    direction = a[:3, :3] / spacing
    error = _orthonormality(direction)
    if not error <= lib.SEGCAST_DIRECTION_TOLERANCE:
        raise ValueError("affine: its axes are not orthogonal (max |D^T D - I| = %.3g > %g "
                         "once the spacings %s are divided out): a shear that a segcast "
                         "volume cannot hold; resample the image onto a grid without shear "
                         "first" % (error, lib.SEGCAST_DIRECTION_TOLERANCE,
                                    tuple(float(v) for v in spacing)))
    return tuple(float(v) for v in spacing), direction, tuple(float(v) for v in a[:3, 3])


def _zyx_view(x, axes):
    """The ndarray x seen as (z, y, x), given the letters of its axes."""
    if x.ndim != 3:
        raise ValueError("Volume: array must be 3-D, got shape %s" % (x.shape,))
    if axes is None:
        # Memory that runs fastest along axis 0 is how (x, y, z)-indexed
        # arrays come (nibabel, pynrrd, Fortran): reading it as (z, y, x)
        # would swap x and z without a word, so the order must be said.
        step = [abs(t) for a, t in enumerate(x.strides) if x.shape[a] > 1]
        if not x.flags.c_contiguous and len(step) > 1 and step == sorted(step):
            raise ValueError(
                "Volume: array of shape %s runs fastest along axis 0 (Fortran order, "
                "strides %s), as arrays indexed [x, y, z] do (nibabel, pynrrd): pass "
                "axes=\"xyz\" for those (read in place, no copy), or axes=\"zyx\" "
                "with copy=True if it is indexed [z, y, x]" % (x.shape, x.strides))
        axes = "zyx"
    if not isinstance(axes, str) or sorted(axes) != ["x", "y", "z"]:
        raise ValueError("Volume: axes %r: must name the array's axes with the letters "
                         "x, y, z in its order, e.g. \"zyx\" (C order, the default) or "
                         "\"xyz\" (nibabel)" % (axes,))
    order = (axes.index("z"), axes.index("y"), axes.index("x"))
    return x if order == (0, 1, 2) else x.transpose(order)


class Volume:
    """A scalar volume from a 3-D numpy array, placed in the world.

    ``axes`` names the array's axes: ``"zyx"`` (the default) for an array
    indexed [z, y, x], e.g. C-ordered numpy from segcast.phantom; ``"xyz"``
    for one indexed [i, j, k] like nibabel's and pynrrd's (Fortran order);
    any order of the three letters.  An array whose memory runs fastest
    along axis 0 (Fortran order) must say its axes: with the default it is
    refused rather than read with x and z swapped.  Index (i, j, k) is the
    voxel at x = i, y = j, z = k; the library stores it x fastest.

    Placement (segcast.h, "World coordinates"): voxel (i, j, k) is at
    ``origin + direction @ (i sx, j sy, k sz)``, where ``spacing`` is
    (sx, sy, sz), ``origin`` the world position of voxel (0, 0, 0) and
    ``direction`` a 3 x 3 matrix (or 9 numbers, row-major) whose COLUMN c is
    the unit world direction of index axis c, orthonormal within 1e-4 (a
    rotation, possibly mirrored; kept as its nearest orthonormal matrix).
    Defaults: spacing 1, origin 0, identity.  Or ``affine``: a 4 x 4 matrix
    like nibabel's ``img.affine`` (columns direction * spacing, then the
    origin), split by split_affine (shear beyond 1e-4 is refused), in place
    of spacing, origin and direction.  Cameras are in this world.

    A C-ordered (z, y, x) view of uint8, uint16, int16 or float32 in native
    byte order is borrowed, not copied (an "xyz" Fortran-ordered array is
    such a view once transposed): the volume keeps a reference to it
    (``.array``, the (z, y, x) view), and it must not change while the
    volume lives.  With ``copy=True`` the volume holds its own copy
    (converted to one of those dtypes -- float32 for any other -- and to C
    order, keeping the indexing), so later changes of the caller's array do
    not show."""

    def __init__(self, array, spacing=None, copy=False, origin=None, direction=None,
                 affine=None, axes=None):
        if affine is not None:
            if spacing is not None or origin is not None or direction is not None:
                raise ValueError("Volume: affine= gives spacing, origin and direction "
                                 "already; pass either affine= or spacing=/origin=/direction=")
            spacing, direction, origin = split_affine(affine)
        if spacing is None:
            spacing = (1.0, 1.0, 1.0)
        fresh = not isinstance(array, np.ndarray)  # converted: no buffer to share
        view = _zyx_view(np.asarray(array), axes)
        array = _c_array(view, "Volume: array", tuple(_VOLUME_DTYPES), copy or fresh)
        fresh = fresh or array is not view
        # A private conversion is borrowed (the volume keeps it); the
        # caller's memory is borrowed too unless copy=True asks the
        # library to copy it once.
        mode = lib.SEGCAST_VOLUME_COPY if copy and not fresh else lib.SEGCAST_VOLUME_BORROW
        # The caller's own memory is read in place only without copy=True (a
        # converted array is the volume's private copy, borrowed or not).
        self._borrowed = not fresh and not copy
        origin_c = ffi.NULL if origin is None else _vec3(origin, "origin")
        direction_c = ffi.NULL
        if direction is not None:
            d = np.asarray(direction)
            if d.dtype.kind not in "iuf":
                raise TypeError("direction: expected numbers, got %r" % (direction,))
            if d.shape not in ((3, 3), (9,)):
                raise ValueError("direction: expected a 3 x 3 matrix (columns = the world "
                                 "directions of the index axes), got shape %s" % (d.shape,))
            direction_c = ffi.new("double[9]", [float(t) for t in d.reshape(-1)])
        ctx = _context()
        out = ffi.new("segcast_volume **")
        self._buffer = ffi.from_buffer(array, require_writable=False)
        dims = ffi.new("size_t[3]", array.shape[::-1])
        _check(lib.segcast_volume_create_oriented(
            ctx, self._buffer, _VOLUME_DTYPES[array.dtype], dims, _vec3(spacing, "spacing"),
            origin_c, direction_c, mode, out), ctx)
        self._handle = ffi.gc(out[0], lib.segcast_volume_release)
        #: The numpy dtype of the voxels the library holds.
        self.dtype = array.dtype
        if mode == lib.SEGCAST_VOLUME_COPY:
            self._buffer = None
            array = None
        #: The (z, y, x) array the library reads (a view of the caller's
        #: when borrowed), or None when the library holds its own copy.
        self.array = array
        dims_out, spacing_out = ffi.new("size_t[3]"), ffi.new("double[3]")
        lo, hi = ffi.new("double *"), ffi.new("double *")
        _check(lib.segcast_volume_info(self._handle, dims_out, spacing_out, ffi.NULL, lo, hi))
        origin_out, direction_out = ffi.new("double[3]"), ffi.new("double[9]")
        _check(lib.segcast_volume_orientation(self._handle, origin_out, direction_out))
        #: (nx, ny, nz), the C dims.
        self.dims = tuple(dims_out)
        #: (nz, ny, nx): the shape of the (z, y, x) view.
        self.shape = self.dims[::-1]
        self.spacing = tuple(spacing_out)
        #: World position of voxel (0, 0, 0).
        self.origin = tuple(origin_out)
        #: The 3 x 3 direction matrix the library keeps (read-only): column
        #: c is the world direction of index axis c.
        self.direction = np.array(list(direction_out)).reshape(3, 3)
        self.direction.setflags(write=False)
        #: (min, max) of the values, NaNs ignored, computed at creation.
        self.range = (lo[0], hi[0])
        half = [(n - 1) * sp / 2.0 for n, sp in zip(self.dims, self.spacing)]
        #: The world centre of the box, (x, y, z).
        self.center = tuple(float(o + self.direction[r] @ half)
                            for r, o in enumerate(self.origin))

    @property
    def affine(self):
        """The 4 x 4 index-to-world matrix (nibabel's convention): columns
        direction * spacing, then (origin, 1)."""
        a = np.eye(4)
        a[:3, :3] = self.direction * np.asarray(self.spacing)
        a[:3, 3] = self.origin
        return a

    @classmethod
    def from_nibabel(cls, img, copy=True):
        """The volume of a nibabel image (any object with ``.affine`` and
        ``.dataobj`` or ``.get_fdata()``; nibabel itself is not imported).
        The array is read as nibabel indexes it, [i, j, k] (axes="xyz"),
        and placed by ``img.affine``: nibabel's best affine (the sform when
        sform_code > 0, else the qform, else the zooms), in its RAS+ world,
        so ``Camera.looking(volume, "-y", "+z")`` views the subject from
        the front with their right on the image's left.  Values are
        nibabel's (scl_slope and scl_inter applied).  Axes beyond the third
        must have size 1 (they are dropped).  copy=False borrows the array
        where it can (uint8, uint16, int16 or float32)."""
        affine = getattr(img, "affine", None)
        if affine is None:
            raise TypeError("from_nibabel: %s has no .affine: expected a nibabel image"
                            % type(img).__name__)
        if getattr(img, "dataobj", None) is not None:
            data = np.asanyarray(img.dataobj)
        elif callable(getattr(img, "get_fdata", None)):
            data = np.asanyarray(img.get_fdata(dtype=np.float32))
        else:
            raise TypeError("from_nibabel: %s has neither .dataobj nor .get_fdata(): "
                            "expected a nibabel image" % type(img).__name__)
        if data.ndim > 3:
            if any(n != 1 for n in data.shape[3:]):
                raise ValueError("from_nibabel: image shape %s: a volume has 3 spatial axes "
                                 "(further axes of size 1 are dropped); pick one, e.g. "
                                 "img.slicer[..., 0]" % (data.shape,))
            data = data.reshape(data.shape[:3])
        elif data.ndim < 3:
            data = data.reshape(data.shape + (1,) * (3 - data.ndim))
        return cls(data, affine=affine, axes="xyz", copy=copy)

    @classmethod
    def from_nrrd(cls, data, header, index_order="F", copy=True):
        """The volume of a NRRD file as pynrrd reads it: ``data, header =
        nrrd.read(path)`` (index_order "F", pynrrd's default: data indexed
        [i, j, k]; "C" if it was read with index_order="C").  Placed by
        ``space directions`` and ``space origin`` in RAS: a ``space`` of
        left-posterior-superior (LPS, as ITK and Slicer write) has its x and
        y negated, left-anterior-superior its x; scanner-xyz and 3D-*-handed
        are taken as given.  Without ``space directions``, ``spacings``
        (default 1; a negative one runs the axis backwards) along the world
        axes from 0.  Axes whose kind is not spatial (no direction) must
        have size 1 and are dropped; others (RGB, vectors, time series) are
        refused."""
        if index_order not in ("F", "C"):
            raise ValueError("from_nrrd: index_order %r: must be \"F\" or \"C\", as "
                             "given to nrrd.read" % (index_order,))
        data = np.asanyarray(data)
        n = data.ndim
        # Header fields are per file axis; data axis a is file axis a ("F")
        # or n - 1 - a ("C").
        def file_axis(a):
            return a if index_order == "F" else n - 1 - a

        dirs = header.get("space directions")
        kinds = header.get("kinds")
        rows = []
        for f in range(n):
            row = None
            if dirs is not None:
                r = dirs[f]
                if r is not None and not isinstance(r, str):
                    r = np.asarray(r, dtype=np.float64)
                    if r.shape != (3,):
                        raise ValueError("from_nrrd: space directions %r: need 3-D vectors"
                                         % (dirs,))
                    if np.isfinite(r).all():
                        row = r
            elif kinds is None or str(kinds[f]).lower() in ("domain", "space"):
                row = "spatial"
            rows.append(row)
        spatial = [f for f in range(n) if rows[f] is not None]
        other = [f for f in range(n) if rows[f] is None]
        if len(spatial) != 3 or any(data.shape[file_axis(f)] != 1 for f in other):
            raise ValueError("from_nrrd: sizes %s with kinds %s: a volume needs 3 spatial "
                             "axes (a non-spatial axis of size 1 is dropped)"
                             % ([data.shape[file_axis(f)] for f in range(n)],
                                list(kinds) if kinds is not None else None))
        if other:
            data = np.squeeze(data, axis=tuple(file_axis(f) for f in other))
        affine = np.eye(4)
        if dirs is not None:
            space = header.get("space")
            signs = _NRRD_SPACES.get(str(space).lower()) if space is not None else (1, 1, 1)
            if signs is None:
                raise ValueError("from_nrrd: space %r: not a NRRD space (%s)"
                                 % (space, ", ".join(sorted(_NRRD_SPACES))))
            signs = np.asarray(signs, dtype=np.float64)
            for c, f in enumerate(spatial):
                affine[:3, c] = signs * rows[f]
            origin = header.get("space origin")
            if origin is not None:
                origin = np.asarray(origin, dtype=np.float64)
                if origin.shape != (3,):
                    raise ValueError("from_nrrd: space origin %r: need 3 numbers" % (origin,))
                affine[:3, 3] = signs * np.where(np.isfinite(origin), origin, 0.0)
        else:
            spacings = header.get("spacings")
            for c, f in enumerate(spatial):
                s = 1.0 if spacings is None else float(spacings[f])
                affine[c, c] = s if np.isfinite(s) and s != 0 else 1.0
        return cls(data, affine=affine, axes="xyz" if index_order == "F" else "zyx",
                   copy=copy)

    @property
    def borrowed(self):
        """Whether the library reads the caller's array in place (no copy);
        False for copy=True, whatever the conversion."""
        return self._borrowed

    def __repr__(self):
        placed = ""
        if self.origin != (0.0, 0.0, 0.0) or not np.array_equal(self.direction, np.eye(3)):
            placed = ", origin=%s, direction=%s" % (self.origin, self.direction.tolist())
        return "Volume(shape=%s, dtype=%s, spacing=%s%s, %s)" % (
            self.shape, self.dtype, self.spacing, placed,
            "borrowed" if self.borrowed else "copied")


# --- Cameras ---------------------------------------------------------------------

class Camera:
    """A look-at camera in world coordinates (x, y, z); see segcast.h, "Rays".
    Made by Camera.orthographic, Camera.perspective or Camera.looking."""

    def __init__(self):
        raise TypeError("use Camera.orthographic(), Camera.perspective() or Camera.looking()")

    @classmethod
    def _adopt(cls, handle):
        self = cls.__new__(cls)
        self._handle = ffi.gc(handle, lib.segcast_camera_destroy)
        projection = ffi.new("segcast_projection *")
        eye, center, up = ffi.new("double[3]"), ffi.new("double[3]"), ffi.new("double[3]")
        param = ffi.new("double *")
        _check(lib.segcast_camera_info(self._handle, projection, eye, center, up, param))
        self.projection = ("perspective" if projection[0] == lib.SEGCAST_PERSPECTIVE
                           else "orthographic")
        self.eye, self.center, self.up = tuple(eye), tuple(center), tuple(up)
        #: View height in world units (orthographic) or vertical field of
        #: view in degrees (perspective).
        self.param = param[0]
        return self

    @classmethod
    def orthographic(cls, eye, center, up, height):
        """Parallel rays along center - eye; `height` is the view height in
        world units (> 0)."""
        ctx = _context()
        out = ffi.new("segcast_camera **")
        _check(lib.segcast_camera_create_orthographic(
            ctx, _vec3(eye, "eye"), _vec3(center, "center"), _vec3(up, "up"),
            _real(height, "orthographic: height"), out), ctx)
        return cls._adopt(out[0])

    @classmethod
    def perspective(cls, eye, center, up, fov):
        """Rays from the eye; `fov` is the vertical field of view in degrees,
        in (0, 180)."""
        ctx = _context()
        out = ffi.new("segcast_camera **")
        _check(lib.segcast_camera_create_perspective(
            ctx, _vec3(eye, "eye"), _vec3(center, "center"), _vec3(up, "up"),
            _real(fov, "perspective: fov"), out), ctx)
        return cls._adopt(out[0])

    @classmethod
    def looking(cls, volume, direction="-y", up="+z", height=None):
        """An orthographic camera centred on the world centre of the
        volume's box (``volume.center``), looking along the named WORLD axis
        `direction` ("+x" ... "-z") with view-up `up`, whatever the order in
        which the volume stores its voxels; in RAS (from_nibabel,
        from_nrrd) "-y" with "+z" up is the view from the front, the
        subject's right on the image's left.  `height` None fits the volume
        (the box diagonal)."""
        if not isinstance(volume, Volume):
            raise TypeError("looking: volume must be a segcast.Volume, got %s"
                            % type(volume).__name__)
        ctx = _context()
        out = ffi.new("segcast_camera **")
        _check(lib.segcast_camera_create_looking(
            ctx, volume._handle, _cstr(direction, "direction"), _cstr(up, "up"),
            0.0 if height is None else _real(height, "looking: height"), out), ctx)
        return cls._adopt(out[0])

    def __repr__(self):
        return "Camera(%s, eye=%s, center=%s, up=%s, %s=%r)" % (
            self.projection, self.eye, self.center, self.up,
            "fov" if self.projection == "perspective" else "height", self.param)


# --- Settings and statistics -----------------------------------------------------

_METHODS = {"trc": lib.SEGCAST_TRC, "src": lib.SEGCAST_SRC, "src-fixed": lib.SEGCAST_SRC_FIXED}
_REPRESENTATIVES = {"last": lib.SEGCAST_REP_LAST, "first": lib.SEGCAST_REP_FIRST,
                    "mean": lib.SEGCAST_REP_MEAN}
_BACKENDS = {"cpu": lib.SEGCAST_BACKEND_CPU, "opencl": lib.SEGCAST_BACKEND_OPENCL}
_ISAS = {"auto": lib.SEGCAST_ISA_AUTO, "scalar": lib.SEGCAST_ISA_SCALAR,
         "sse2": lib.SEGCAST_ISA_SSE2, "avx2": lib.SEGCAST_ISA_AVX2,
         "avx512": lib.SEGCAST_ISA_AVX512}


def _settings(method, S, M, n, step, representative, early_stop, G, background):
    s = ffi.new("segcast_settings *")
    lib.segcast_settings_default(s)
    s.method = _enum(method, _METHODS, "method")
    # None: the method's own.  Fixed SRC takes the first sample of each
    # segment (segcast.h), so another representative would be ignored: refused.
    if representative is not None:
        s.representative = _enum(representative, _REPRESENTATIVES, "representative")
    if method == "src-fixed":
        if representative not in (None, "first"):
            raise ValueError('representative %r: method "src-fixed" takes the first sample of '
                             'each segment; leave representative out or give "first"'
                             % (representative,))
        s.representative = lib.SEGCAST_REP_FIRST
    s.similarity = _real(S, "S")
    s.step = _real(step, "step")
    if early_stop is not None:  # None: the library's default (1 - 2^-9)
        s.early_stop = _real(early_stop, "early_stop")
    s.gradient_similarity = -1.0 if G is None else _real(G, "G")
    # Unsigned fields: C checks M, n >= 1; here only what fits uint32_t.
    s.max_length = _integer(M, "M", 0, _UINT32_MAX)
    s.fixed_length = _integer(n, "n", 0, _UINT32_MAX)
    if background is not None:
        s.background = _reals(background, "background (premultiplied r, g, b, a)", 4)
    return s


_BLENDS = {"composite": lib.SEGCAST_BLEND_COMPOSITE, "mip": lib.SEGCAST_BLEND_MIP,
           "minip": lib.SEGCAST_BLEND_MINIP, "average": lib.SEGCAST_BLEND_AVERAGE}


def _blend_settings(s, blend, back_to_front):
    """blend (segcast.h, "Blend modes") and back_to_front ("Back to front")."""
    s.blend = _enum(blend, _BLENDS, "blend")
    s.back_to_front = 1 if back_to_front else 0


def _shade_settings(s, shade, ambient, diffuse, specular, specular_power, light,
                    gradient_opacity, clip):
    """The shading and clipping settings of render (segcast.h, "Shading",
    "Clipping planes"); None keeps the library's default (vtkVolumeProperty's:
    ambient 0.1, diffuse 0.7, specular 0.2, specular_power 10, the headlight)."""
    s.shade = 1 if shade else 0
    s.gradient_opacity = 1 if gradient_opacity else 0
    for field, value in (("ambient", ambient), ("diffuse", diffuse), ("specular", specular),
                         ("specular_power", specular_power)):
        if value is not None:
            setattr(s, field, _real(value, field))
    if light is not None:
        s.light = _reals(light, "light (the direction the light travels: dx, dy, dz)", 3)
        s.light_directional = 1
    if clip is not None:
        if isinstance(clip, (str, bytes)) or not hasattr(clip, "__len__"):
            raise TypeError("clip: expected a sequence of planes (px, py, pz, nx, ny, nz), "
                            "got %r" % (clip,))
        planes = list(clip)
        # One plane given flat, clip=(px, py, pz, nx, ny, nz), is one plane.
        if len(planes) == 6 and all(isinstance(v, numbers.Real) for v in planes):
            planes = [planes]
        if len(planes) > lib.SEGCAST_MAX_CLIP_PLANES:
            raise ValueError("clip: %d planes, at most %d" % (len(planes),
                                                              lib.SEGCAST_MAX_CLIP_PLANES))
        for i, plane in enumerate(planes):
            s.clip_planes[i] = _reals(plane, "clip[%d] (px, py, pz, nx, ny, nz)" % i, 6)
        s.clip_plane_count = len(planes)


def _new_stats():
    st = ffi.new("segcast_stats *")
    st.size = ffi.sizeof("segcast_stats")
    return st


def _stats(st):
    return {
        "rays": st.rays, "samples": st.samples, "gradient_samples": st.gradient_samples,
        "skipped_samples": st.skipped_samples, "tf_lookups": st.tf_lookups,
        "composites": st.composites, "terminated_rays": st.terminated_rays,
        "render_ms": st.render_ms, "setup_ms": st.setup_ms,
        "backend": "opencl" if st.backend == lib.SEGCAST_BACKEND_OPENCL else "cpu",
        "isa": _isa_name(st.isa), "threads": st.threads,
        "device": ffi.string(st.device).decode("utf-8", "replace"),
        # What the tolerance mode chose (segcast.h, "Tolerance mode").
        "tolerance": st.tolerance, "step": st.step, "termination": st.termination,
        "brick_segments": st.brick_segments, "coarse_segments": st.coarse_segments,
        "estimated_error": st.estimated_error,
    }


def _isa_name(isa):
    p = lib.segcast_isa_name(isa)
    return None if p == ffi.NULL else ffi.string(p).decode("ascii")


# --- Composition and rendering ---------------------------------------------------

def composite(samples, tf, method="trc", S=3.0, M=3, n=3, step=1.0, representative=None,
              early_stop=1.0, gradients=None, G=None, background=None, copy=False,
              blend="composite", back_to_front=False):
    """Composites sample values along rays, without geometry
    (segcast_composite): the very code the renderer runs on its samples.

    samples: an (R, N) float32 array, R rays of N values, front first (a 1-D
    array is one ray).  method: "trc" (every sample, eq. 2), "src" (adaptive
    segments of similarity S and length <= M, eq. 7-9, with the gradient
    criterion G when given, which needs ``gradients`` of the samples' shape),
    "src-fixed" (segments of n samples, one sample each).  representative of
    an adaptive segment: "last" (the paper's eq. 4, the default), "first" or
    "mean"; "src-fixed" always takes the first sample and refuses any other
    (ValueError).  Integer arguments (M, n) must be integers, real ones
    numbers: a float M or a str is refused, never truncated or parsed.
    step: the sample distance in units of tf.unit.  early_stop in (0, 1]; background premultiplied
    (r, g, b, a).  blend: "composite", "mip", "minip" or "average"
    (segcast.h, "Blend modes"); back_to_front: eq. 3 / eq. 10 instead of
    front to back, without early termination.  (Shading and clipping need
    positions: render only.)

    Returns (rgba, stats): rgba an (R, 4) float32 array of premultiplied
    colour and opacity, stats a dict of the C statistics."""
    if not isinstance(tf, TransferFunction):
        raise TypeError("composite: tf must be a segcast.TransferFunction, got %s"
                        % type(tf).__name__)
    samples = _c_array(samples, "composite: samples", (np.dtype(np.float32),), copy)
    if samples.ndim == 1:
        samples = samples.reshape(1, -1)
    if samples.ndim != 2:
        raise ValueError("composite: samples must be (R, N) or (N,), got shape %s"
                         % (samples.shape,))
    grad_ptr = ffi.NULL
    if gradients is not None:
        gradients = _c_array(gradients, "composite: gradients", (np.dtype(np.float32),), copy)
        if gradients.ndim == 1:
            gradients = gradients.reshape(1, -1)
        if gradients.shape != samples.shape:
            raise ValueError("composite: gradients shape %s differs from samples shape %s"
                             % (gradients.shape, samples.shape))
        grad_ptr = _pointer("float *", gradients)
    settings = _settings(method, S, M, n, step, representative, early_stop, G, background)
    _blend_settings(settings, blend, back_to_front)
    rays, per_ray = samples.shape
    rgba = np.empty((rays, 4), np.float32)
    stats = _new_stats()
    ctx = _context()
    _check(lib.segcast_composite(ctx, tf._handle, settings, _pointer("float *", samples),
                                 grad_ptr, rays, per_ray, _pointer("float *", rgba),
                                 rgba.size, stats), ctx)
    return rgba, _stats(stats)


# --- Progress and cancellation ------------------------------------------------
#
# Every render installs settings.progress, even without a progress= callable:
# the library calls it only from the thread that called segcast_render, so
# when that is the main thread, the interpreter runs its pending signal
# handlers there (a Ctrl-C raises KeyboardInterrupt inside the callback),
# and the callback turns any exception into a cancel that render re-raises
# once the library has returned.  The render's state lives in a thread-local,
# since cffi's onerror hook (an exception raised before the callback's own
# try) is not told the callback's arguments.

def _progress_error(exc_type, exc_value, traceback):
    state = getattr(_local, "progress", None)
    if state is not None and state.error is None:
        state.error = exc_value
    return 1


@ffi.def_extern(onerror=_progress_error)
def segcast_py_progress(user, fraction):
    state = _local.progress
    try:
        if state.callable is not None and state.callable(fraction):
            return 1
        return 0
    except BaseException as e:  # KeyboardInterrupt included: cancel, re-raise later
        if state.error is None:
            state.error = e
        return 1


class _Progress:
    """One render's progress callable and the exception that cancelled it."""

    def __init__(self, progress):
        if progress is not None and not callable(progress):
            raise TypeError("render: progress must be callable(fraction) or None, got %s"
                            % type(progress).__name__)
        self.callable = progress
        self.error = None


def render(volume, tf, camera, width, height, method="src", S=3.0, M=3, n=3, step=0.5,
           representative=None, early_stop=None, backend="cpu", threads=None, G=None,
           background=None, isa=None, device=None, skip=True, tile_size=None, region=None,
           progress=None, shade=False, ambient=None, diffuse=None, specular=None,
           specular_power=None, light=None, gradient_opacity=False, blend="composite",
           back_to_front=False, clip=None, tolerance=None):
    """Renders `volume` through `camera` with transfer function `tf`
    (segcast_render) into width x height pixels.

    tolerance (segcast.h, "Tolerance mode"): None (default) renders with
    the method and knobs given; a number e > 0, or "8bit" (1/510), is the
    largest error per RGB channel accepted, and the renderer chooses the
    step, segments and early termination itself (method, S, M, n, G, step,
    representative, early_stop and skip are then ignored; the stats say
    what it chose: "step", "termination", "brick_segments",
    "coarse_segments", "estimated_error"); 0 renders exact TRC at `step`.

    method, S, M, n, representative, early_stop, G, background: as in
    composite(), but early_stop None = the library's default 1 - 2^-9
    (segcast.h, "Early ray termination"; 1.0 = exact); step is the sample distance in voxels (times the smallest
    spacing).  backend "cpu" or "opencl" (device: an index or name substring);
    threads None = all cores; isa None = the best ("scalar", "sse2", "avx2",
    "avx512"); skip: empty-space skipping; tile_size None = the default;
    region ((x0, y0, z0), (x1, y1, z1)) renders only a sub-box of voxel
    indices (see segcast_settings.region).

    Shading (segcast.h, "Shading"): shade=True lights every visible sample
    by Blinn-Phong with ambient, diffuse, specular and specular_power (None:
    vtkVolumeProperty's defaults 0.1, 0.7, 0.2, 10) and the headlight, or a
    directional light travelling along light=(dx, dy, dz) (world);
    gradient_opacity=True scales opacity by the gradient magnitude.
    blend: "composite" (default), "mip", "minip" or "average";
    back_to_front: eq. 3 / eq. 10, no early termination.  clip: up to six
    planes (px, py, pz, nx, ny, nz) in world coordinates, each keeping the
    side its normal points to (one plane may be given flat).

    progress: None, or callable(fraction) called from the rendering thread
    at most every few milliseconds with the fraction of the image done
    (0 first, 1 last; segcast_settings.progress); returning True cancels
    the render, which raises CancelledError (its .image the defined
    partial image: finished tiles as rendered, the rest the background).
    An exception raised by progress, or a KeyboardInterrupt (Ctrl-C) while
    render runs in the main thread, cancels the render the same way and
    then propagates from render.

    width and height are integers in 1..SEGCAST_MAX_IMAGE_DIM (65536),
    checked before the image is allocated (LimitError past it).

    Returns (image, stats): image an (height, width, 4) float32 array of
    premultiplied RGBA, row 0 at the top; stats a dict of the C statistics.
    The GIL is released while it renders (and taken for each progress
    call).

    Displaying it: the colour is premultiplied by the opacity (rgb = colour *
    alpha), while matplotlib's ``imshow`` and PNG take straight alpha, so
    ``plt.imshow(image)`` shows light haloes where the volume is thin.  Show
    ``segcast.to_uint8(image)`` (over black; ``background=(1, 1, 1)`` over
    white), or ``image[..., :3]`` (which is the image over black), or
    ``to_uint8(image, background=None)`` for straight RGBA."""
    if not isinstance(volume, Volume):
        raise TypeError("render: volume must be a segcast.Volume, got %s" % type(volume).__name__)
    if not isinstance(tf, TransferFunction):
        raise TypeError("render: tf must be a segcast.TransferFunction, got %s" % type(tf).__name__)
    if not isinstance(camera, Camera):
        raise TypeError("render: camera must be a segcast.Camera, got %s" % type(camera).__name__)
    width = _integer(width, "render: width", 1, lib.SEGCAST_MAX_IMAGE_DIM,
                     "SEGCAST_MAX_IMAGE_DIM")
    height = _integer(height, "render: height", 1, lib.SEGCAST_MAX_IMAGE_DIM,
                      "SEGCAST_MAX_IMAGE_DIM")
    s = _settings(method, S, M, n, step, representative, early_stop, G, background)
    s.backend = _enum(backend, _BACKENDS, "backend")
    s.isa = _enum("auto" if isa is None else isa, _ISAS, "isa")
    for field, value in (("threads", threads), ("tile_size", tile_size)):
        setattr(s, field, 0 if value is None else
                _integer(value, "render: " + field, 0, _UINT32_MAX))
    s.empty_space_skipping = 1 if skip else 0
    if tolerance is not None:
        s.tolerance = (lib.SEGCAST_TOLERANCE_8BIT if isinstance(tolerance, str) and
                       tolerance == "8bit" else _real(tolerance, "render: tolerance"))
    _blend_settings(s, blend, back_to_front)
    _shade_settings(s, shade, ambient, diffuse, specular, specular_power, light,
                    gradient_opacity, clip)
    device_c = ffi.NULL if device is None else ffi.new("char[]", _cstr(str(device), "device"))
    s.opencl_device = device_c
    if region is not None:
        def corner(v, name):
            return _sequence(v, name, 3, lambda i, n: _integer(i, n, 0, _SIZE_MAX),
                             "voxel indices (x, y, z)")
        lo, hi = _sequence(region, "render: region", 2, corner, "corners (lo, hi)")
        s.use_region = 1
        s.region_lo = lo
        s.region_hi = hi
    state = _Progress(progress)
    s.progress = lib.segcast_py_progress
    image = np.empty((height, width, 4), np.float32)
    stats = _new_stats()
    ctx = _context()
    if getattr(_local, "progress", None) is not None:
        # The thread's context is rendering: the library forbids reentry.
        raise RuntimeError("render: called from inside a progress callable of this thread")
    _local.progress = state
    try:
        status = lib.segcast_render(ctx, volume._handle, tf._handle, camera._handle, s, width,
                                    height, _pointer("float *", image), image.size, stats)
    finally:
        _local.progress = None
    if state.error is not None:
        if hasattr(state.error, "add_note"):  # Python 3.11
            state.error.add_note("segcast.render: cancelled by this exception, raised "
                                 "during its progress callback")
        raise state.error
    try:
        _check(status, ctx)
    except CancelledError as e:
        e.image = image
        raise
    return image, _stats(stats)


# --- Phantoms, comparison, backends ------------------------------------------------

def phantom(name, size):
    """A built-in phantom as a (size, size, size) uint8 numpy volume
    (segcast_phantom): "shepp-logan", "marschner-lobb" or "noise"; see
    phantom_names().  Each name is also a TransferFunction preset.  size is
    an integer up to SEGCAST_MAX_PHANTOM_SIZE (1024), checked before the
    array is allocated (LimitError past it)."""
    size = _integer(size, "phantom: size", 0, lib.SEGCAST_MAX_PHANTOM_SIZE,
                    "SEGCAST_MAX_PHANTOM_SIZE")
    out = np.empty((size, size, size), np.uint8)
    ctx = _context()
    _check(lib.segcast_phantom(ctx, _cstr(name, "name"), size, _pointer("uint8_t *", out),
                               out.nbytes), ctx)
    return out


def phantom_names():
    """The names of the built-in phantoms."""
    return _names(lib.segcast_phantom_name)


def image_compare(a, b, copy=False):
    """The standard scenes' error metrics of two premultiplied RGBA images
    ((H, W, 4) float32, composited over black): dict(rmse, psnr, max_error),
    PSNR = 20 log10(1 / RMSE) in dB (inf when equal)."""
    a = _c_array(a, "image_compare: a", (np.dtype(np.float32),), copy)
    b = _c_array(b, "image_compare: b", (np.dtype(np.float32),), copy)
    if a.shape != b.shape or a.ndim != 3 or a.shape[2] != 4:
        raise ValueError("image_compare: expected two (H, W, 4) images, got %s and %s"
                         % (a.shape, b.shape))
    rmse, psnr, max_error = ffi.new("double *"), ffi.new("double *"), ffi.new("double *")
    _check(lib.segcast_image_compare(_pointer("float *", a), _pointer("float *", b),
                                     a.shape[1], a.shape[0], rmse, psnr, max_error),
           None, "segcast_image_compare")
    return {"rmse": rmse[0], "psnr": psnr[0], "max_error": max_error[0]}


def _quantize8(v):
    """float32 [0, 1] -> 0..255 exactly as the CLI's image writers
    (tools/segcast/image.c, quantize): NaN and v <= 0 -> 0, v >= 1 -> 255,
    else (unsigned)(v * 255.0f + 0.5f), in float32 arithmetic."""
    f32 = np.float32
    # v >= 1 is clamped to 1 (255.5 floors to 255); NaN and v <= 0 give 0.
    v = np.where(v > 0, np.minimum(v, f32(1)), f32(0))
    return np.floor(v * f32(255) + f32(0.5)).astype(np.uint8)


def to_uint8(image, background=(0.0, 0.0, 0.0)):
    """An 8-bit image to show (``plt.imshow``) or save, from the premultiplied
    RGBA of render() (any shape (..., 4)).

    background (r, g, b) in [0, 1], default black: the image composited over
    that opaque colour, rgb + (1 - a) * background, as (..., 3) uint8; over
    black that is the image's own RGB, the bytes of ``segcast render --format
    rgb``.  background=None: straight (un-premultiplied) RGBA, rgb / a (0
    where a = 0) and a, as (..., 4) uint8, the bytes of the CLI's 8-bit PNG.
    Both quantise as the CLI does: in float32, NaN and values <= 0 to 0, >= 1
    to 255, else floor(v * 255 + 0.5) (round half up)."""
    f32 = np.float32
    image = np.asarray(image, dtype=f32)
    if image.ndim < 1 or image.shape[-1] != 4:
        raise ValueError("to_uint8: image: expected premultiplied RGBA, shape (..., 4), got %s"
                         % (image.shape,))
    rgb, a = image[..., :3], image[..., 3:]
    if background is None:
        with np.errstate(divide="ignore"):
            inv = np.where(a > 0, f32(1) / np.where(a > 0, a, f32(1)), f32(0)).astype(f32)
        return _quantize8(np.concatenate([rgb * inv, a], axis=-1))
    bg = np.array(_reals(background, "to_uint8: background (r, g, b)", 3), f32)
    return _quantize8(rgb + (f32(1) - a) * bg)


def isa_supported(name):
    """Whether this CPU and OS can run the ISA "scalar", "sse2", "avx2",
    "avx512" (or "auto")."""
    return bool(lib.segcast_isa_supported(_enum(name, _ISAS, "isa")))


def isa_best():
    """The ISA that "auto" resolves to now (honouring $SEGCAST_ISA)."""
    return _isa_name(lib.segcast_isa_best())


def opencl_devices():
    """The OpenCL devices visible here, as "platform: device" names; [] when
    there is no OpenCL platform."""
    ctx = _context()
    count = ffi.new("size_t *")
    status = lib.segcast_opencl_device_count(ctx, count)
    if status == lib.SEGCAST_ERROR_UNSUPPORTED:
        return []
    _check(status, ctx)
    names, buf = [], ffi.new("char[512]")
    for i in range(count[0]):
        _check(lib.segcast_opencl_device_name(ctx, i, buf, len(buf)), ctx)
        names.append(ffi.string(buf).decode("utf-8", "replace"))
    return names
