"""0.4 appended the tolerance to segcast_settings: a program built against
0.3 binds to segcast_settings_default@SEGCAST_0.3, which must write no byte
past the 0.3 struct (lib/compat_0_3.c) and so leaves the tolerance to the
library's default (off), while the current one writes the whole struct."""
import ctypes

from test_shade_abi import LIBRARY, entry, written


def test_settings_default_of_0_3_writes_only_the_0_3_struct():
    assert LIBRARY.exists(), "make lib first"
    old, _ = entry("SEGCAST_0.3")
    new, _ = entry("SEGCAST_0.4")
    old_end, old_size = written(old)
    new_end, new_size = written(new)
    assert old_end <= old_size, (old_end, old_size)
    # The 0.4 struct: the 0.3 one and one double, the tolerance.
    assert new_end <= new_size and new_size == old_size + 8, (old_size, new_size)
    # The tolerance the new entry writes is -1 (off), at the 0.3 struct's end.
    buf = (ctypes.c_ubyte * 4096)()
    new(ctypes.addressof(buf))
    assert ctypes.c_double.from_buffer(buf, old_size).value == -1.0
