"""Bad arguments raise: C status codes as segcast.Error subclasses carrying
the library's message and .status; Python-side checks as TypeError or
ValueError."""
import numpy as np
import pytest

import segcast
from segcast import lib

TF = None


def tf():
    global TF
    TF = TF or segcast.TransferFunction.preset("mri-soft")
    return TF


def scene():
    vol = segcast.Volume(segcast.phantom("shepp-logan", 16))
    return vol, tf(), segcast.Camera.looking(vol)


def raises(cls, status, *words):
    """pytest.raises for a C error: the class, the status, the message."""
    class Check:
        def __enter__(self):
            self.ctx = pytest.raises(cls)
            self.info = self.ctx.__enter__()
            return self.info

        def __exit__(self, *exc):
            handled = self.ctx.__exit__(*exc)
            err = self.info.value
            assert isinstance(err, segcast.Error)
            assert err.status == status, (err.status, str(err))
            assert err.status_name == segcast.ffi.string(lib.segcast_status_name(status)).decode()
            for w in words:
                assert w in str(err), (w, str(err))
            return handled
    return Check()


def test_hierarchy():
    assert issubclass(segcast.InvalidArgumentError, ValueError)
    assert issubclass(segcast.LimitError, ValueError)
    assert issubclass(segcast.NotFoundError, ValueError)
    assert issubclass(segcast.NullArgumentError, TypeError)
    assert issubclass(segcast.OutOfMemoryError, MemoryError)
    for cls in (segcast.InvalidArgumentError, segcast.LimitError, segcast.NotFoundError,
                segcast.NullArgumentError, segcast.OutOfMemoryError, segcast.UnsupportedError,
                segcast.BackendError, segcast.ThreadError):
        assert issubclass(cls, segcast.Error)


def test_volume_errors():
    with raises(segcast.InvalidArgumentError, lib.SEGCAST_ERROR_INVALID_ARGUMENT,
                "segcast_volume_create", "spacing"):
        segcast.Volume(np.zeros((2, 2, 2), np.uint8), spacing=(1, 0, 1))
    with raises(segcast.InvalidArgumentError, lib.SEGCAST_ERROR_INVALID_ARGUMENT, "spacing"):
        segcast.Volume(np.zeros((2, 2, 2), np.uint8), spacing=(1, float("nan"), 1))
    with pytest.raises(ValueError, match="3 numbers"):
        segcast.Volume(np.zeros((2, 2, 2), np.uint8), spacing=(1, 1))
    with pytest.raises(ValueError, match="3-D"):
        segcast.Volume(np.zeros((2, 2), np.uint8))
    with pytest.raises(segcast.Error):
        segcast.Volume(np.zeros((0, 2, 2), np.uint8))


def test_transfer_function_errors():
    with raises(segcast.NotFoundError, lib.SEGCAST_ERROR_NOT_FOUND, "no-such-preset"):
        segcast.TransferFunction.preset("no-such-preset")
    with raises(segcast.InvalidArgumentError, lib.SEGCAST_ERROR_INVALID_ARGUMENT,
                "segcast_tf_create_table"):
        segcast.TransferFunction(np.zeros((4, 4)), (5, 5))
    with pytest.raises(segcast.Error) as e:
        segcast.TransferFunction(np.full((4, 4), 2.0), (0, 1))
    assert isinstance(e.value, ValueError)
    with pytest.raises(segcast.Error):
        segcast.TransferFunction(np.zeros((1, 4)), (0, 1))
    with pytest.raises(ValueError, match="shape"):
        segcast.TransferFunction(np.zeros((4, 3)), (0, 1))
    with pytest.raises(segcast.Error, match="segcast_tf_create_points"):
        segcast.TransferFunction.from_points(opacity=[(10, 0.1), (5, 0.2)], domain=(0, 20))
    with pytest.raises(TypeError):
        segcast.TransferFunction.preset(3)


def test_camera_errors():
    with raises(segcast.InvalidArgumentError, lib.SEGCAST_ERROR_INVALID_ARGUMENT,
                "segcast_camera_create_orthographic"):
        segcast.Camera.orthographic((1, 1, 1), (1, 1, 1), (0, 0, 1), 3)
    with pytest.raises(segcast.InvalidArgumentError):
        segcast.Camera.orthographic((0, 0, 5), (0, 0, 0), (0, 0, 1), 3)  # up parallel
    with pytest.raises(segcast.InvalidArgumentError, match="fov|field"):
        segcast.Camera.perspective((0, 0, 5), (0, 0, 0), (0, 1, 0), 180)
    vol, _, _ = scene()
    with pytest.raises(segcast.Error, match="segcast_camera_create_looking"):
        segcast.Camera.looking(vol, "-w", "+z")
    with pytest.raises(segcast.Error):
        segcast.Camera.looking(vol, "+z", "-z")
    with pytest.raises(TypeError):
        segcast.Camera.looking(np.zeros((2, 2, 2)))


def test_composite_errors():
    s = np.zeros((2, 5), np.float32)
    with pytest.raises(ValueError, match="method"):
        segcast.composite(s, tf(), method="vrc")
    with pytest.raises(ValueError, match="representative"):
        segcast.composite(s, tf(), method="src", representative="median")
    with raises(segcast.InvalidArgumentError, lib.SEGCAST_ERROR_INVALID_ARGUMENT,
                "segcast_composite", "step"):
        segcast.composite(s, tf(), step=0.0)
    with pytest.raises(segcast.InvalidArgumentError, match="early_stop"):
        segcast.composite(s, tf(), early_stop=1.5)
    with pytest.raises(segcast.InvalidArgumentError):
        segcast.composite(s, tf(), method="src", M=0)
    with pytest.raises(segcast.InvalidArgumentError):
        segcast.composite(s, tf(), method="src", S=-1)
    with raises(segcast.NullArgumentError, lib.SEGCAST_ERROR_NULL_ARGUMENT, "gradients"):
        segcast.composite(s, tf(), method="src", G=2.0)
    with pytest.raises(ValueError, match="gradients"):
        segcast.composite(s, tf(), method="src", G=2.0, gradients=np.zeros(3, np.float32))
    with pytest.raises(ValueError, match="background"):
        segcast.composite(s, tf(), background=(0, 0, 0))
    with pytest.raises(ValueError):
        segcast.composite(np.zeros((2, 2, 2), np.float32), tf())
    with pytest.raises(TypeError):
        segcast.composite(s, "mri-soft")
    with pytest.raises(ValueError):
        segcast.composite(s, tf(), method="src-fixed", n=-1)


def test_render_errors():
    vol, t, cam = scene()
    with pytest.raises(ValueError):
        segcast.render(vol, t, cam, 0, 8)
    with pytest.raises(segcast.LimitError, match="width 70000"):
        segcast.render(vol, t, cam, 70000, 1)
    with raises(segcast.InvalidArgumentError, lib.SEGCAST_ERROR_INVALID_ARGUMENT, "step"):
        segcast.render(vol, t, cam, 8, 8, step=1e-6)
    with pytest.raises(ValueError, match="backend"):
        segcast.render(vol, t, cam, 8, 8, backend="cuda")
    with pytest.raises(ValueError, match="isa"):
        segcast.render(vol, t, cam, 8, 8, isa="neon")
    with pytest.raises(segcast.Error):
        segcast.render(vol, t, cam, 8, 8, threads=100000)
    for isa in ("sse2", "avx2", "avx512"):
        if not segcast.isa_supported(isa):
            with raises(segcast.UnsupportedError, lib.SEGCAST_ERROR_UNSUPPORTED, isa):
                segcast.render(vol, t, cam, 8, 8, isa=isa)
    if not segcast.opencl_devices():
        with pytest.raises(segcast.UnsupportedError):
            segcast.render(vol, t, cam, 8, 8, backend="opencl")
    with pytest.raises(segcast.Error, match="region"):
        segcast.render(vol, t, cam, 8, 8, region=((4, 4, 4), (2, 8, 8)))
    with pytest.raises(TypeError):
        segcast.render(np.zeros((4, 4, 4), np.uint8), t, cam, 8, 8)


def test_phantom_errors():
    with raises(segcast.NotFoundError, lib.SEGCAST_ERROR_NOT_FOUND, "no-such-phantom"):
        segcast.phantom("no-such-phantom", 16)
    with pytest.raises(segcast.Error, match="size"):
        segcast.phantom("noise", 1)
    with pytest.raises(ValueError):
        segcast.phantom("noise", -3)


def test_errors_per_thread_context():
    # Each thread has its own context: an error in one thread does not
    # change another's message.
    import threading
    messages = []

    def fail():
        try:
            segcast.TransferFunction.preset("thread-preset")
        except segcast.NotFoundError as e:
            messages.append(str(e))
    threads = [threading.Thread(target=fail) for _ in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert len(messages) == 4 and all("thread-preset" in m for m in messages)
