"""Scenes, references and the timing protocol of the report.

The scenes are those of docs/scenes.md, defined exactly as
tools/scenes/scenes.c defines them for segcast-bench, so a figure here and
one of `make bench` name the same images.  The timing protocol is that of
docs/scenes.md too: one warm-up render, then `repeats` (>= 5) timed ones (interleaved
with the other configurations of the same comparison); the time is the
library's own render_ms (the render call only; classification and the
empty-space grid are setup_ms, reported apart); the median is the figure,
min-max its spread.  Errors are against TRC at step 1/16 on the same view and
image size, over black: RMSE, PSNR and the maximum channel error
(segcast.image_compare).
"""
import gzip
import os
import statistics
import struct
import time

import numpy as np

import segcast

CH2_PATH = "/usr/share/mricron/templates/ch2.nii.gz"
REFERENCE_STEP = 1.0 / 16.0
STANDARD_STEP = 0.5

# name: volume source, TF preset, view direction and up, view height (None:
# the largest extent of the cube plus 10 %, as scenes.c does for phantoms).
SCENES = {
    "ch2-anterior": dict(path=CH2_PATH, tf="mri-soft", look="-y", up="+z", view_height=192.0,
                         what="Colin27 T1 MRI 181x217x181 uint8 1 mm, mri-soft"),
    "shepp-logan-256": dict(phantom="shepp-logan", size=256, tf="shepp-logan", look="-y",
                            up="+z", view_height=None,
                            what="3D Shepp-Logan head phantom 256^3 uint8"),
    "marschner-lobb-128": dict(phantom="marschner-lobb", size=128, tf="marschner-lobb",
                               look="-z", up="+y", view_height=None,
                               what="Marschner-Lobb signal (alpha 0.25, f_M 6) 128^3 uint8"),
    "noise-256": dict(phantom="noise", size=256, tf="noise", look="-y", up="+z",
                      view_height=None, what="smooth value noise of little coherence 256^3 uint8"),
}


def read_nifti_gz(path):
    """A gzip NIfTI-1 file of uint8 voxels as ((z, y, x) array, spacing
    (x, y, z)).  Only what ch2 needs: little or big endian, datatype 2, no
    intensity scaling (scl_slope 0 or 1, scl_inter 0)."""
    with gzip.open(path, "rb") as f:
        raw = f.read()
    for endian in "<>":
        if struct.unpack(endian + "i", raw[0:4])[0] == 348:
            break
    else:
        raise ValueError("%s: not a NIfTI-1 file (sizeof_hdr is not 348)" % path)
    dim = struct.unpack(endian + "8h", raw[40:56])
    datatype = struct.unpack(endian + "h", raw[70:72])[0]
    pixdim = struct.unpack(endian + "8f", raw[76:108])
    vox_offset = int(struct.unpack(endian + "f", raw[108:112])[0])
    slope, inter = struct.unpack(endian + "2f", raw[112:120])
    if dim[0] != 3 or datatype != 2:
        raise ValueError("%s: expected a 3D uint8 volume, got %d dims of datatype %d"
                         % (path, dim[0], datatype))
    if slope not in (0.0, 1.0) or inter != 0.0:
        raise ValueError("%s: intensity scaling %g x + %g is not supported" % (path, slope, inter))
    nx, ny, nz = dim[1:4]
    data = np.frombuffer(raw, np.uint8, nx * ny * nz, vox_offset).reshape(nz, ny, nx)
    return data, tuple(float(abs(s)) for s in pixdim[1:4])


class Scene:
    """A standard scene ready to render: volume, transfer function, camera."""

    def __init__(self, name):
        spec = SCENES[name]
        start = time.perf_counter()
        if "path" in spec:
            data, spacing = read_nifti_gz(spec["path"])
        else:
            data, spacing = segcast.phantom(spec["phantom"], spec["size"]), (1.0, 1.0, 1.0)
        self.name = name
        self.what = spec["what"]
        self.volume = segcast.Volume(data, spacing=spacing)
        self.tf = segcast.TransferFunction.preset(spec["tf"])
        height = spec["view_height"]
        if height is None:
            height = 1.1 * max((n - 1) * s for n, s in zip(self.volume.dims, spacing))
        self.camera = segcast.Camera.looking(self.volume, spec["look"], spec["up"], height=height)
        self.view = "%s, up %s, view height %.4g" % (spec["look"], spec["up"], height)
        self.load_ms = (time.perf_counter() - start) * 1e3

    @staticmethod
    def available(name):
        spec = SCENES[name]
        return "path" not in spec or os.access(spec["path"], os.R_OK)


def render_key(scene, size, kw):
    """A name for one configuration, for the caches."""
    return (scene.name, size) + tuple(sorted(kw.items()))


class Bench:
    """Runs renders by the timing protocol and compares them with the
    references; remembers every configuration it measured, so the report's
    parts can share measurements (each is taken once per run)."""

    def __init__(self, cache_dir, repeats=5, threads=None, log=print):
        if repeats < 5:
            raise ValueError("Bench: the timing protocol needs at least 5 timed renders")
        self.cache_dir = cache_dir
        self.repeats = repeats
        self.threads = threads
        self.log = log
        self.results = {}
        self.references = {}
        os.makedirs(cache_dir, exist_ok=True)

    def _render(self, scene, size, **kw):
        # The protocol's early_stop 1 (exact) unless a configuration names
        # its own: segcast.render's default is the library's 1 - 2^-9.
        kw.setdefault("early_stop", 1.0)
        return segcast.render(scene.volume, scene.tf, scene.camera, size, size,
                              threads=self.threads, **kw)

    def reference(self, scene, size):
        """TRC at step 1/16, exact (early_stop 1), on the scalar CPU renderer
        (the double-precision oracle: float SIMD lattices put sharp edges a
        rounding away, which capped PSNR near 70 dB on shepp-logan-256),
        size x size pixels; kept in memory and as .npy under cache_dir for
        the rest of this run."""
        key = (scene.name, size)
        if key not in self.references:
            path = os.path.join(self.cache_dir, "%s-%dx%d-trc-1_16.npy" % (scene.name, size, size))
            if os.path.exists(path):
                image = np.load(path)
            else:
                start = time.perf_counter()
                image, _ = self._render(scene, size, method="trc", step=REFERENCE_STEP,
                                        isa="scalar")
                np.save(path, image)
                self.log("  reference %s %dx%d: %.1f s" % (scene.name, size, size,
                                                          time.perf_counter() - start))
            self.references[key] = image
        return self.references[key]

    def measure(self, scene, size, keep_image=False, **kw):
        """One configuration by the timing protocol (see measure_all)."""
        return self.measure_all(scene, size, [kw], keep_image)[0]

    def measure_all(self, scene, size, configs, keep_image=False):
        """Configurations (a list of segcast.render keyword dicts) by the
        timing protocol, round-robin: each is warmed up once, then every
        round renders each once, `repeats` rounds.  Interleaving puts a
        change of machine load on all of them alike, so their ratios stay
        fair when other processes share the cores.  Returns, per
        configuration, a dict of the times (ms: median, lo, hi, all; cpu_ms:
        the median process CPU time of a render, all threads), setup_ms of
        the warm-up, the statistics of the last render, the errors against
        the reference and, with keep_image, that render's image.
        Configurations measured before are not measured again."""
        configs = [{k: v for k, v in kw.items() if v is not None} for kw in configs]
        keys = [render_key(scene, size, kw) for kw in configs]
        todo = []
        for key, kw in zip(keys, configs):
            if key in self.results:
                if keep_image and "image" not in self.results[key]:
                    # Renders are deterministic: one more gives the same image.
                    self.results[key]["image"], _ = self._render(scene, size, **kw)
            elif key not in (k for k, _ in todo):
                todo.append((key, kw))
        if todo:
            reference = self.reference(scene, size)
            runs = {key: dict(warm=self._render(scene, size, **kw)[1], ms=[], cpu=[])
                    for key, kw in todo}
            for _ in range(self.repeats):
                for key, kw in todo:
                    cpu = time.process_time()
                    image, stats = self._render(scene, size, **kw)
                    runs[key]["cpu"].append((time.process_time() - cpu) * 1e3)
                    runs[key]["ms"].append(stats["render_ms"])
                    runs[key]["image"], runs[key]["stats"] = image, stats
            for key, kw in todo:
                run = runs[key]
                times = run["ms"]
                result = dict(scene=scene.name, size=size, settings=dict(kw),
                              ms=statistics.median(times), ms_lo=min(times), ms_hi=max(times),
                              times=times, cpu_ms=statistics.median(run["cpu"]),
                              setup_ms=run["warm"]["setup_ms"], stats=run["stats"],
                              **segcast.image_compare(run["image"], reference))
                if keep_image:
                    result["image"] = run["image"]
                self.results[key] = result
                self.log("  %-18s %4d %-44s %9.1f ms  %6.2f dB" % (
                    scene.name, size, describe(kw), result["ms"], result["psnr"]))
        return [self.results[key] for key in keys]


def describe(kw):
    """A short label of render settings, e.g. "src S=3 M=3 step=0.5"."""
    if kw.get("tolerance") is not None:
        return "tolerance=%.6g%s" % (kw["tolerance"], " isa=%s" % kw["isa"] if kw.get("isa") else "")
    method = kw.get("method", "src")
    parts = [method]
    if method == "src":
        parts += ["S=%g" % kw.get("S", 3.0), "M=%d" % kw.get("M", 3)]
        if kw.get("G") is not None:
            parts.append("G=%g" % kw["G"])
    elif method == "src-fixed":
        parts.append("n=%d" % kw.get("n", 3))
    parts.append("step=%g" % kw.get("step", STANDARD_STEP))
    for name in ("backend", "isa"):
        if kw.get(name) not in (None, "cpu"):
            parts.append("%s=%s" % (name, kw[name]))
    return " ".join(parts)
