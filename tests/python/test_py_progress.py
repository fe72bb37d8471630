"""render(..., progress=): the callable, cancelling, exceptions and Ctrl-C.

The library calls its progress callback only from the thread that called
segcast_render, so a render in the main thread runs the interpreter's
signal handlers inside it: SIGINT raises KeyboardInterrupt there, which
cancels the render and propagates from render().  No timing is asserted;
the SIGINT tests prove that the interrupt arrived inside the render (the
traceback passes through the callback) and that the render stopped short
(the last fraction seen is below 1).
"""
import os
import signal
import threading
import time

import numpy as np
import pytest

import segcast
from segcast import lib

BG = (0.25, 0.125, 0.0625, 0.5)


@pytest.fixture(scope="module")
def scene():
    vol = segcast.Volume(segcast.phantom("noise", 40))
    tf = segcast.TransferFunction.preset("noise")
    cam = segcast.Camera.looking(vol, "-y", "+z", height=20.0)
    return vol, tf, cam


def render(scene, w=64, h=48, **kw):
    vol, tf, cam = scene
    kw.setdefault("step", 0.25)
    kw.setdefault("tile_size", 16)
    kw.setdefault("background", BG)
    return segcast.render(vol, tf, cam, w, h, **kw)


@pytest.mark.parametrize("threads", [1, 3])
def test_progress_is_called_in_order_from_this_thread(scene, threads):
    want, _ = render(scene, threads=threads)
    calls = []

    def progress(fraction):
        calls.append((fraction, threading.get_ident()))
        if len(calls) == 1:
            time.sleep(4 * lib.SEGCAST_PROGRESS_INTERVAL_MS / 1000.0)

    got, stats = render(scene, threads=threads, progress=progress)
    assert np.array_equal(want, got)
    fractions = [f for f, _ in calls]
    assert fractions[0] == 0.0 and fractions[-1] == 1.0
    # One thread renders every tile after the sleep, so the next tile must
    # report; with workers, they may finish every tile during the sleep.
    assert len(fractions) >= (3 if threads == 1 else 2)
    assert fractions == sorted(fractions)
    assert {t for _, t in calls} == {threading.get_ident()}
    assert stats["rays"] == 64 * 48


def tiles_rendered_or_background(image, full, tile=16):
    """Counts tiles equal to `full` and tiles all background; asserts no other."""
    rendered = blank = 0
    for y in range(0, image.shape[0], tile):
        for x in range(0, image.shape[1], tile):
            part, ref = image[y:y + tile, x:x + tile], full[y:y + tile, x:x + tile]
            if (part == np.float32(BG)).all():
                blank += 1
            else:
                assert np.array_equal(part, ref), "tile (%d, %d) half rendered" % (x, y)
                rendered += 1
    return rendered, blank


def test_returning_true_cancels_with_a_defined_image(scene):
    full, _ = render(scene, threads=1)
    calls = []

    def progress(fraction):
        calls.append(fraction)
        if len(calls) == 1:  # past the interval: the next tile reports
            time.sleep(4 * lib.SEGCAST_PROGRESS_INTERVAL_MS / 1000.0)
        return len(calls) == 2

    with pytest.raises(segcast.CancelledError) as info:
        render(scene, threads=1, progress=progress)
    assert info.value.status == lib.SEGCAST_ERROR_CANCELLED
    assert "cancelled" in str(info.value)
    assert len(calls) == 2 and 0.0 < calls[-1] < 1.0
    rendered, blank = tiles_rendered_or_background(info.value.image, full)
    assert rendered == 1 and blank == 4 * 3 - 1


def test_an_exception_in_progress_cancels_and_propagates(scene):
    class Boom(Exception):
        pass

    seen = []

    def progress(fraction):
        seen.append(fraction)
        raise Boom("at %g" % fraction)

    with pytest.raises(Boom, match="at 0"):
        render(scene, progress=progress)
    assert seen == [0.0]  # cancelled at once: no further call
    image, _ = render(scene)  # the thread's context renders on
    assert image.shape == (48, 64, 4)


def test_progress_must_be_callable(scene):
    with pytest.raises(TypeError, match="progress"):
        render(scene, progress=3)


def test_no_render_from_inside_progress(scene):
    def progress(fraction):
        render(scene)

    with pytest.raises(RuntimeError, match="inside a progress"):
        render(scene, progress=progress)


# --- Ctrl-C ------------------------------------------------------------------

@pytest.fixture
def sigint_raises():
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def long_render(scene, **kw):
    # Some 10^10 samples on one thread: minutes if the interrupt did not stop it.
    return render(scene, w=2048, h=2048, step=0.02, threads=1, **kw)


def raised_in_callback(excinfo):
    """render() noted that this exception cancelled it (Python >= 3.11)."""
    if not hasattr(excinfo.value, "add_note"):
        pytest.skip("exception notes need Python 3.11")
    return any("cancelled by this exception" in n for n in excinfo.value.__notes__)


def test_sigint_from_a_thread_cancels_the_render(scene, sigint_raises):
    fractions = []
    started = threading.Event()

    def progress(fraction):
        fractions.append(fraction)
        if fraction > 0.0:
            started.set()

    def interrupt():
        started.wait(60)
        os.kill(os.getpid(), signal.SIGINT)

    t = threading.Thread(target=interrupt)
    t.start()
    try:
        with pytest.raises(KeyboardInterrupt) as info:
            long_render(scene, progress=progress)
    finally:
        t.join()
    assert raised_in_callback(info)
    assert fractions[-1] < 1.0
    image, _ = render(scene)  # cleanly: the next render works
    assert image.shape == (48, 64, 4)


def test_sigint_cancels_a_render_without_progress(scene, sigint_raises):
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt) as info:
            long_render(scene)
    finally:
        timer.cancel()
    assert raised_in_callback(info)
