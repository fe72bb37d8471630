"""volgen.py -- small NRRD, NIfTI-1/2 and raw volumes for the CLI tests and
the fuzz seeds, written with the standard library only (struct, gzip)."""
import gzip
import struct

# type name -> (struct code, NRRD type, NIfTI datatype)
TYPES = {
    "int8": ("b", "int8", 256),
    "uint8": ("B", "uint8", 2),
    "int16": ("h", "short", 4),
    "uint16": ("H", "ushort", 512),
    "int32": ("i", "int", 8),
    "uint32": ("I", "uint", 768),
    "int64": ("q", "int64", 1024),
    "uint64": ("Q", "uint64", 1280),
    "float32": ("f", "float", 16),
    "float64": ("d", "double", 64),
}


def ramp(dims, dtype):
    """Values i + 2 j + 3 k (+0.5 for floats), x fastest."""
    nx, ny, nz = dims
    vals = []
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                v = i + 2 * j + 3 * k
                if dtype.startswith("float"):
                    v += 0.5
                if dtype == "int8" or dtype == "int16":
                    v = -v
                vals.append(v)
    return vals


def pack(vals, dtype, big=False):
    code = TYPES[dtype][0]
    return struct.pack((">" if big else "<") + code * len(vals), *vals)


def nrrd_bytes(dims, dtype, vals=None, big=False, encoding="raw",
               spacing=(1.0, 1.0, 1.0), directions=None, data_file=None,
               extra=(), type_name=None):
    """A NRRD file (attached unless data_file names the detached data);
    returns (header_and_data, data_for_detached_or_None)."""
    vals = ramp(dims, dtype) if vals is None else vals
    data = pack(vals, dtype, big)
    if encoding in ("gzip", "gz"):
        data = gzip.compress(data)
    lines = ["NRRD0004", "# test volume",
             "type: %s" % (type_name or TYPES[dtype][1]),
             "dimension: 3",
             "sizes: %d %d %d" % tuple(dims),
             "encoding: %s" % encoding]
    if struct.calcsize(TYPES[dtype][0]) > 1:
        lines.append("endian: %s" % ("big" if big else "little"))
    if directions:
        lines.append("space: right-anterior-superior")
        lines.append("space directions: " + " ".join(
            "(%g,%g,%g)" % tuple(v) for v in directions))
    else:
        lines.append("spacings: %g %g %g" % tuple(spacing))
    lines.extend(extra)
    if data_file:
        lines.append("data file: %s" % data_file)
        return ("\n".join(lines) + "\n").encode(), data
    return ("\n".join(lines) + "\n\n").encode() + data, None


def nifti_bytes(dims, dtype, vals=None, big=False, spacing=(1.0, 1.0, 1.0),
                slope=0.0, inter=0.0, gz=False, datatype=None, bitpix=None,
                vox_offset=352.0, magic=b"n+1\0", ndim=3):
    vals = ramp(dims, dtype) if vals is None else vals
    e = ">" if big else "<"
    code = TYPES[dtype][0]
    h = bytearray(348)
    struct.pack_into(e + "i", h, 0, 348)
    dim = [ndim] + list(dims) + [1] * (7 - len(dims))
    struct.pack_into(e + "8h", h, 40, *dim)
    struct.pack_into(e + "h", h, 70, TYPES[dtype][2] if datatype is None else datatype)
    struct.pack_into(e + "h", h, 72, 8 * struct.calcsize(code) if bitpix is None else bitpix)
    struct.pack_into(e + "8f", h, 76, 1.0, *spacing, 1.0, 1.0, 1.0, 1.0)
    struct.pack_into(e + "f", h, 108, vox_offset)
    struct.pack_into(e + "f", h, 112, slope)
    struct.pack_into(e + "f", h, 116, inter)
    h[344:348] = magic
    pad = b"\0" * (int(vox_offset) - 348) if vox_offset >= 348 else b""
    out = bytes(h) + pad + pack(vals, dtype, big)
    return gzip.compress(out) if gz else out


def nifti2_bytes(dims, dtype, vals=None, spacing=(1.0, 1.0, 1.0), ndim=None,
                 intent=0, magic=b"n+2\0\r\n\x1a\n", vox_offset=544):
    """A little-endian NIfTI-2 file (sform_code 0, qform_code 0)."""
    vals = ramp(dims[:3], dtype) if vals is None else vals
    code = TYPES[dtype][0]
    h = bytearray(540)
    struct.pack_into("<i", h, 0, 540)
    h[4:12] = magic
    struct.pack_into("<hh", h, 12, TYPES[dtype][2], 8 * struct.calcsize(code))
    dim = [ndim or len(dims)] + list(dims) + [1] * (7 - len(dims))
    struct.pack_into("<8q", h, 16, *dim)
    struct.pack_into("<8d", h, 104, 1.0, *spacing, 1.0, 1.0, 1.0, 1.0)
    struct.pack_into("<q", h, 168, vox_offset)
    struct.pack_into("<i", h, 504, intent)
    return bytes(h) + b"\0" * (vox_offset - 540) + pack(vals, dtype)
