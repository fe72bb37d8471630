"""No leaks over 1000 small renders: Python allocations (tracemalloc), the
process's resident memory (C allocations included) and the reference counts
of the arrays handed to C stay flat."""
import gc
import os
import sys
import tracemalloc

import numpy as np

import segcast


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def one_round(data, table, samples):
    vol = segcast.Volume(data, spacing=(1.0, 1.5, 2.0))
    tf = segcast.TransferFunction(table, (0, 255))
    cam = segcast.Camera.looking(vol, "-y", "+z")
    image, stats = segcast.render(vol, tf, cam, 12, 10, method="src", threads=1)
    rgba, _ = segcast.composite(samples, tf, method="src", G=1.0, gradients=samples)
    copied = segcast.Volume(data, copy=True)
    try:
        segcast.TransferFunction.preset("no-such-preset")
    except segcast.NotFoundError:
        pass
    return image[..., 3].sum() + rgba.sum() + stats["rays"] + copied.dims[0]


def test_no_leaks_over_1000_renders():
    rng = np.random.default_rng(0)
    data = rng.integers(0, 256, (16, 16, 16)).astype(np.uint8)
    table = rng.random((64, 4)).astype(np.float32)
    samples = rng.uniform(0, 255, (4, 32)).astype(np.float32)
    refs = [sys.getrefcount(x) for x in (data, table, samples)]
    for _ in range(50):  # warm-up: caches, the thread's context, arenas
        one_round(data, table, samples)
    gc.collect()
    tracemalloc.start()
    try:
        for _ in range(150):
            one_round(data, table, samples)
        gc.collect()
        traced_0, rss_0 = tracemalloc.get_traced_memory()[0], rss_bytes()
        for _ in range(850):
            one_round(data, table, samples)
        gc.collect()
        traced_1, rss_1 = tracemalloc.get_traced_memory()[0], rss_bytes()
    finally:
        tracemalloc.stop()
    # A leak of one object per round would be >= 850 * 16 bytes; of one
    # volume or image per round hundreds of KiB.
    assert traced_1 - traced_0 < 8 * 1024, (traced_0, traced_1)
    assert rss_1 - rss_0 < 1024 * 1024, (rss_0, rss_1)
    assert [sys.getrefcount(x) for x in (data, table, samples)] == refs
