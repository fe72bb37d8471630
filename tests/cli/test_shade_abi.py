"""The 0.3 settings (shading, blend modes, clipping) grew segcast_settings:
a program built against 0.2 binds to segcast_settings_default@SEGCAST_0.2,
which must write no byte past the 0.2 struct (lib/compat_0_2.c), while the
current one writes the whole struct."""
import ctypes
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("B", "build"))
if not BUILD.is_absolute():
    BUILD = ROOT / BUILD
LIBRARY = BUILD / "libsegcast.so.0"


def entry(version):
    libc = ctypes.CDLL(None)
    if not hasattr(libc, "dlvsym"):
        pytest.skip("no dlvsym in this libc")
    libc.dlvsym.restype = ctypes.c_void_p
    libc.dlvsym.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_char_p]
    lib = ctypes.CDLL(str(LIBRARY))
    address = libc.dlvsym(lib._handle, b"segcast_settings_default", version.encode())
    assert address, "segcast_settings_default@%s is not exported" % version
    return ctypes.CFUNCTYPE(None, ctypes.c_void_p)(address), lib


def written(fn, size=4096):
    """The bytes fn writes into a buffer of 0xAB bytes, and the size field."""
    buf = (ctypes.c_ubyte * size)(*([0xAB] * size))
    fn(ctypes.addressof(buf))
    touched = max(i for i in range(size) if buf[i] != 0xAB) + 1
    return touched, ctypes.c_size_t.from_buffer(buf).value


def test_settings_default_of_0_2_writes_only_the_0_2_struct():
    assert LIBRARY.exists(), "make lib first"
    old, _ = entry("SEGCAST_0.2")
    new, _ = entry("SEGCAST_0.3")
    old_end, old_size = written(old)
    new_end, new_size = written(new)
    # 0.2's struct ends with progress_user (a pointer) on x86-64 / aarch64.
    assert old_size < new_size
    assert old_end <= old_size, (old_end, old_size)
    assert new_end <= new_size and new_size - old_size >= 6 * 6 * 8
