#!/usr/bin/env python3
"""vtk_bench.py -- VTK's CPU ray caster on the scene ch2-anterior, side by side
with segcast (make bench, build/segcast-bench; runs in build/bench-venv: vtk, numpy).

The very scene of docs/scenes.md, set up the VTK way:
vtkFixedPointVolumeRayCastMapper, the TF mri-soft as a vtkPiecewiseFunction
(opacity per ScalarOpacityUnitDistance 1.0 mm, so VTK corrects opacity for
the step exactly as segcast does) and a vtkColorTransferFunction, linear
interpolation, no shading, black background; a parallel projection with
parallel scale 96 (view height 192 mm) centred on the volume centre, looking
along -y with view-up +z; 512 x 512 pixels; SampleDistance 0.5 mm,
ImageSampleDistance 1 (one ray per pixel), AutoAdjustSampleDistances off.

Timing as segcast-bench: one warm-up Render(), then the median and min-max of
--repeat Render() calls.  With --bench BIN (segcast-bench), segcast's TRC on the same
scene is timed right after, in rounds alternating with VTK's (--rounds), so
that the ratio of the two is not skewed by a load that changes between runs
(the machine is shared); the paired figures go into the JSON.  The image is read back (vtkWindowToImageFilter) and
compared with segcast's reference for the scene (TRC at step 1/16, the NRRD
that segcast-bench caches), so both renderers' errors are against the same
image.  Before comparing, the orientation is checked: the image as read back
(rows flipped to put row 0 at the top) must match the reference better than
its mirror images, i.e. image right = -x and row 0 = the top, like segcast.

With --shade: the same scene shaded (vtkVolumeProperty ShadeOn with segcast's
defaults, which are VTK's: ambient 0.1, diffuse 0.7, specular 0.2, power 10; the
renderer's default headlight) by vtkFixedPointVolumeRayCastMapper and
vtkGPUVolumeRayCastMapper (offscreen; a mapper that cannot render here is
reported with its error), against `segcast render --shade` (--segcast) at the
same view: PSNR shaded and unshaded, the two mappers against each other, and
strips segcast | fixed-point | GPU at half size in --out-dir (docs/shade for
docs/report.md, whose section tools/report/report.py writes from --json).

The volume is read here from the NIfTI file with numpy (no reorientation:
voxel (i, j, k) at (i, j, k) * pixdim, index axes as segcast reads them), so
both renderers see the same voxels in the same world positions.
"""
import argparse
import gzip
import json
import os
import struct
import subprocess
import sys
import time
import zlib

# Offscreen without an X server: Mesa's EGL (VTK falls back to OSMesa).
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

import numpy as np  # noqa: E402
import vtk  # noqa: E402
from vtk.util import numpy_support  # noqa: E402

# mri-soft (docs/scenes.md): opacity per 1 mm, colour constant outside its points.
MRI_SOFT_OPACITY = [(0.0, 0.0), (50.0, 0.0), (100.0, 0.10), (200.0, 0.40), (255.0, 0.40)]
MRI_SOFT_COLOR = [(50.0, (0.8, 0.4, 0.3)), (255.0, (1.0, 1.0, 0.9))]


def read_nifti(path):
    """A NIfTI-1 volume as a (nz, ny, nx) array (x fastest) and its spacing."""
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rb") as f:
        data = f.read()
    endian = "<"
    if struct.unpack("<i", data[0:4])[0] != 348:
        endian = ">"
        if struct.unpack(">i", data[0:4])[0] != 348:
            raise ValueError(f"{path}: not a NIfTI-1 file (sizeof_hdr != 348)")
    dims = struct.unpack(endian + "8h", data[40:56])
    datatype = struct.unpack(endian + "h", data[70:72])[0]
    pixdim = struct.unpack(endian + "8f", data[76:108])
    offset = int(struct.unpack(endian + "f", data[108:112])[0])
    types = {2: np.uint8, 4: np.int16, 512: np.uint16, 16: np.float32}
    if dims[0] < 3 or datatype not in types:
        raise ValueError(f"{path}: need a 3D volume of uint8/int16/uint16/float32")
    nx, ny, nz = dims[1], dims[2], dims[3]
    dtype = np.dtype(types[datatype]).newbyteorder(endian)
    count = nx * ny * nz
    voxels = np.frombuffer(data, dtype=dtype, count=count, offset=offset)
    return voxels.reshape(nz, ny, nx), (abs(pixdim[1]), abs(pixdim[2]), abs(pixdim[3]))


def read_reference(path):
    """segcast's cached reference: NRRD float32 4 x W x H -> (H, W, 4)."""
    with open(path, "rb") as f:
        raw = f.read()
    end = raw.index(b"\n\n") + 2
    fields = {}
    for line in raw[:end].decode("ascii").splitlines()[1:]:
        if ":" in line and not line.startswith("#"):
            key, value = line.split(":", 1)
            fields[key.strip()] = value.lstrip("=").strip()
    _, width, height = (int(v) for v in fields["sizes"].split())
    dtype = np.dtype("<f4" if fields.get("endian") == "little" else ">f4")
    image = np.frombuffer(raw, dtype=dtype, count=4 * width * height, offset=end)
    return image.reshape(height, width, 4).astype(np.float32), fields


def compare(rgb_a, rgb_b):
    """RMSE, PSNR and max error over the RGB channels, as segcast_image_compare."""
    d = rgb_a.astype(np.float64) - rgb_b.astype(np.float64)
    rmse = float(np.sqrt(np.mean(d * d)))
    psnr = float("inf") if rmse == 0 else 20.0 * np.log10(1.0 / rmse)
    return rmse, psnr, float(np.max(np.abs(d)))


def write_png(path, rgb):
    """An 8-bit RGB PNG of a float image in [0, 1], row 0 at the top."""
    pixels = np.clip(np.rint(rgb * 255.0), 0, 255).astype(np.uint8)
    h, w, _ = pixels.shape
    rows = b"".join(b"\x00" + pixels[y].tobytes() for y in range(h))

    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body +
                struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) +
                chunk(b"IDAT", zlib.compress(rows, 6)) + chunk(b"IEND", b""))


# segcast's shading defaults (segcast.h "Shading"), which are vtkVolumeProperty's.
SHADE_DEFAULTS = {"ambient": 0.1, "diffuse": 0.7, "specular": 0.2, "specular_power": 10.0}
MAPPERS = {"fixed-point": "vtkFixedPointVolumeRayCastMapper", "gpu": "vtkGPUVolumeRayCastMapper"}


def build_pipeline(volume, spacing, width, height, threads, sample_distance, mapper_kind="fixed-point",
                   shade=None):
    """The scene's pipeline; `shade` (a dict like SHADE_DEFAULTS) turns
    vtkVolumeProperty's shading on, lit by the renderer's default headlight."""
    nz, ny, nx = volume.shape
    image = vtk.vtkImageData()
    image.SetDimensions(nx, ny, nz)
    image.SetSpacing(*spacing)
    image.SetOrigin(0.0, 0.0, 0.0)
    # VTK's point order is x fastest, the C order of a (z, y, x) array.
    scalars = numpy_support.numpy_to_vtk(np.ascontiguousarray(volume).ravel(), deep=True)
    image.GetPointData().SetScalars(scalars)

    opacity = vtk.vtkPiecewiseFunction()
    for v, a in MRI_SOFT_OPACITY:
        opacity.AddPoint(v, a)
    color = vtk.vtkColorTransferFunction()
    for v, rgb in MRI_SOFT_COLOR:
        color.AddRGBPoint(v, *rgb)
    color.ClampingOn()
    prop = vtk.vtkVolumeProperty()
    prop.SetScalarOpacity(opacity)
    prop.SetColor(color)
    prop.SetInterpolationTypeToLinear()
    prop.SetScalarOpacityUnitDistance(1.0)
    if shade:
        prop.ShadeOn()
        prop.SetAmbient(shade["ambient"])
        prop.SetDiffuse(shade["diffuse"])
        prop.SetSpecular(shade["specular"])
        prop.SetSpecularPower(shade["specular_power"])
    else:
        prop.ShadeOff()

    mapper = getattr(vtk, MAPPERS[mapper_kind])()
    mapper.SetInputData(image)
    mapper.SetSampleDistance(sample_distance)
    mapper.SetImageSampleDistance(1.0)
    mapper.AutoAdjustSampleDistancesOff()
    mapper.LockSampleDistanceToInputSpacingOff()
    if threads and hasattr(mapper, "SetNumberOfThreads"):
        mapper.SetNumberOfThreads(threads)
    actor = vtk.vtkVolume()
    actor.SetMapper(mapper)
    actor.SetProperty(prop)

    renderer = vtk.vtkRenderer()
    renderer.SetBackground(0.0, 0.0, 0.0)
    renderer.AddVolume(actor)
    camera = renderer.GetActiveCamera()
    center = [(n - 1) / 2.0 * s for n, s in zip((nx, ny, nz), spacing)]
    diagonal = float(np.linalg.norm([(n - 1) * s for n, s in zip((nx, ny, nz), spacing)]))
    camera.ParallelProjectionOn()
    camera.SetFocalPoint(*center)
    camera.SetPosition(center[0], center[1] + diagonal, center[2])  # looking along -y
    camera.SetViewUp(0.0, 0.0, 1.0)
    camera.SetParallelScale(96.0)  # half of the 192 mm view height
    renderer.ResetCameraClippingRange()

    window = vtk.vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetSize(width, height)
    window.AddRenderer(renderer)
    return window, renderer, mapper


def read_back(window):
    grab = vtk.vtkWindowToImageFilter()
    grab.SetInput(window)
    grab.SetInputBufferTypeToRGB()
    grab.ReadFrontBufferOff()
    grab.Update()
    out = grab.GetOutput()
    w, h, _ = out.GetDimensions()
    rgb = numpy_support.vtk_to_numpy(out.GetPointData().GetScalars()).reshape(h, w, 3)
    # OpenGL's row 0 is the bottom; segcast's is the top.
    return rgb[::-1].astype(np.float32) / 255.0


def time_segcast(args, step):
    """One segcast-bench TRC run on ch2-anterior (same threads and size) at `step`."""
    out = os.path.join(args.out_dir or ".", "vtk-paired-segcast.json")
    cmd = [args.bench, "--scene", "ch2-anterior", "--method", "trc",
           "--step", repr(step), "--threads", str(args.threads), "--repeat", str(args.repeat),
           "--size", args.size, "--cache-dir", args.cache_dir, "--json", out]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    with open(out) as f:
        result = json.load(f)["results"][0]
    os.unlink(out)
    return result


def render_segcast(args, shade, path):
    """`segcast render` of ch2-anterior at the scene's view (docs/scenes.md),
    TRC at the sample distance, as float32 NRRD; returns its RGB (H, W, 3)."""
    cmd = [args.segcast, "render", args.volume, "--tf", "mri-soft", "--look", "-y", "--up", "+z",
           "--view-height", "192", "--size", args.size, "--background", "0,0,0,1",
           "--method", "trc", "--step", repr(args.sample_distance), "--early-stop", "1",
           "--threads", str(args.threads), "-o", path]
    if shade:
        cmd += ["--shade", "--ambient", repr(shade["ambient"]), "--diffuse", repr(shade["diffuse"]),
                "--specular", repr(shade["specular"]),
                "--specular-power", repr(shade["specular_power"])]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    rgba, _ = read_reference(path)
    os.unlink(path)
    return rgba[..., :3]


def halve(rgb):
    """2x2 box average: the small PNGs of docs/shade."""
    h, w = rgb.shape[0] // 2 * 2, rgb.shape[1] // 2 * 2
    r = rgb[:h, :w]
    return 0.25 * (r[0::2, 0::2] + r[1::2, 0::2] + r[0::2, 1::2] + r[1::2, 1::2])


def shade_comparison(args, volume, spacing, width, height):
    """--shade: segcast render --shade against VTK's fixed-point and GPU
    mappers with ShadeOn and the same coefficients and headlight, next to the
    same comparison unshaded.  A mapper that cannot render offscreen here is
    reported as not run (its error), never replaced."""
    shade = dict(SHADE_DEFAULTS)
    tmp = os.path.join(args.out_dir or ".", "vtk-shade-segcast.nrrd")
    segcast = {False: render_segcast(args, None, tmp), True: render_segcast(args, shade, tmp)}
    # A diagnostic: segcast with no ambient term, against VTK's shaded images
    # (does VTK's k_a reach the image with its default headlight?).
    no_ambient = render_segcast(args, dict(shade, ambient=0.0), tmp)
    rows, images = [], {"segcast": segcast}
    for kind in MAPPERS:
        row = {"mapper": MAPPERS[kind], "shade": shade}
        try:
            images[kind] = {}
            for shaded in (False, True):
                window, renderer, mapper = build_pipeline(
                    volume, spacing, width, height, args.threads, args.sample_distance, kind,
                    shade if shaded else None)
                window.Render()
                t0 = time.perf_counter()
                window.Render()
                row["shaded_ms" if shaded else "unshaded_ms"] = (time.perf_counter() - t0) * 1e3
                img = read_back(window)
                row["render_window"] = window.GetClassName()
                if not img.any():
                    raise RuntimeError(f"{MAPPERS[kind]} in {window.GetClassName()} rendered "
                                       f"an empty image offscreen")
                images[kind][shaded] = img
                rmse, psnr, max_error = compare(img, segcast[shaded])
                key = "shaded" if shaded else "unshaded"
                row[key] = {"psnr": psnr, "rmse": rmse, "max_error": max_error}
                if shaded:
                    row["shaded_psnr_segcast_ambient_0"] = compare(img, no_ambient)[1]
                del window, renderer, mapper
        except Exception as e:  # noqa: BLE001 -- a mapper that cannot run here: say why
            row["error"] = f"{type(e).__name__}: {e}"
            images.pop(kind, None)
        rows.append(row)
        if "error" in row:
            print(f"vtk {MAPPERS[kind]}: not run offscreen here: {row['error']}")
        else:
            print(f"vtk {MAPPERS[kind]} ({row['render_window']}): PSNR against segcast TRC step "
                  f"{args.sample_distance:g}: unshaded {row['unshaded']['psnr']:.2f} dB, shaded "
                  f"{row['shaded']['psnr']:.2f} dB (ambient {shade['ambient']:g}, diffuse "
                  f"{shade['diffuse']:g}, specular {shade['specular']:g}, power "
                  f"{shade['specular_power']:g}, headlight); shaded against segcast with "
                  f"ambient 0: {row['shaded_psnr_segcast_ambient_0']:.2f} dB")
    # Brightness (mean RGB over the image) and the two VTK mappers against
    # each other: whether a difference is segcast's or between renderers.
    brightness = {k: {("shaded" if sh else "unshaded"): float(np.mean(images[k][sh]))
                      for sh in (False, True)} for k in images}
    brightness["segcast ambient 0"] = {"shaded": float(np.mean(no_ambient))}
    between = None
    if all(k in images for k in MAPPERS):
        between = {("shaded" if sh else "unshaded"):
                   compare(images["fixed-point"][sh], images["gpu"][sh])[1] for sh in (False, True)}
        print(f"vtk fixed-point against gpu: PSNR unshaded {between['unshaded']:.2f} dB, shaded "
              f"{between['shaded']:.2f} dB")
    print("mean RGB shaded: " + ", ".join(f"{k} {v['shaded']:.4f}" for k, v in brightness.items()))
    if args.out_dir:
        # segcast | VTK fixed-point | VTK GPU (those that ran), half size:
        # one strip shaded, one unshaded.
        os.makedirs(args.out_dir, exist_ok=True)
        for shaded, name in ((True, "shaded"), (False, "unshaded")):
            strip = [images[k][shaded] for k in ("segcast", *MAPPERS) if k in images]
            write_png(os.path.join(args.out_dir, f"ch2-vtk-{name}.png"),
                      halve(np.clip(np.concatenate(strip, axis=1), 0, 1)))
    return {"tool": "vtk_bench.py --shade", "vtk_version": vtk.vtkVersion.GetVTKVersion(),
            "scene": "ch2-anterior", "width": width, "height": height,
            "step": args.sample_distance, "segcast": "segcast render --method trc --early-stop 1",
            "mean_rgb": brightness, "psnr_fixed_point_vs_gpu": between, "results": rows}


def reference_from_json(path, scene):
    with open(path) as f:
        doc = json.load(f)
    for r in doc.get("results", []):
        ref = r.get("reference") or {}
        if r.get("scene") == scene and ref.get("file"):
            return ref["file"]
    raise SystemExit(f"vtk_bench: {path}: no cached reference of {scene} in it")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--volume", default="/usr/share/mricron/templates/ch2.nii.gz")
    ap.add_argument("--reference", help="segcast's reference NRRD of ch2-anterior")
    ap.add_argument("--segcast-json", help="a segcast-bench JSON naming the reference")
    ap.add_argument("--size", default="512x512")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--sample-distance", type=float, default=0.5)
    ap.add_argument("--json", help="write the result here")
    ap.add_argument("--out-dir", help="save the VTK image and the reference as PNG here")
    ap.add_argument("--bench", help="build/segcast-bench: time segcast's TRC alternating with VTK")
    ap.add_argument("--cache-dir", default="build/bench-cache", help="segcast's reference cache")
    ap.add_argument("--rounds", type=int, default=2, help="alternations with --bench")
    ap.add_argument("--segcast-steps", default="0.5,1,2,3",
                    help="steps of segcast's TRC in the alternating rounds: the goal compares "
                         "VTK with the fastest of them whose error is no worse than VTK's")
    ap.add_argument("--shade", action="store_true",
                    help="compare shaded renders instead: segcast render --shade (with --segcast) "
                         "against VTK's fixed-point and GPU mappers, PSNR shaded and unshaded; "
                         "PNGs into --out-dir")
    ap.add_argument("--segcast", default="build/segcast", help="the segcast tool, for --shade")
    args = ap.parse_args()
    width, height = (int(v) for v in args.size.split("x"))

    volume, spacing = read_nifti(args.volume)
    if args.shade:
        doc = shade_comparison(args, volume, spacing, width, height)
        if args.json:
            with open(args.json + ".tmp", "w") as f:
                f.write(json.dumps(doc, indent=1) + "\n")
            os.replace(args.json + ".tmp", args.json)
        return 0
    window, renderer, mapper = build_pipeline(volume, spacing, width, height, args.threads,
                                              args.sample_distance)
    window.Render()  # the warm-up: also builds VTK's tables and context
    steps = [float(v) for v in args.segcast_steps.split(",")]
    times, paired = [], {step: [] for step in steps}
    for _ in range(max(1, args.rounds) if args.bench else 1):
        for _ in range(max(1, args.repeat)):
            renderer.GetActiveCamera().Modified()  # make sure each Render() casts again
            t0 = time.perf_counter()
            window.Render()
            times.append((time.perf_counter() - t0) * 1e3)
        if args.bench:
            for step in steps:
                paired[step].append(time_segcast(args, step))
    image = read_back(window)
    times.sort()

    result = {
        "renderer": "vtk", "vtk_version": vtk.vtkVersion.GetVTKVersion(),
        "mapper": "vtkFixedPointVolumeRayCastMapper", "render_window": window.GetClassName(),
        "scene": "ch2-anterior", "width": width, "height": height,
        "method": "vtk-fixed-point", "parameters": {"step": args.sample_distance},
        "backend": "vtk", "isa": None, "threads": args.threads, "repeat": len(times),
        "median_ms": float(np.median(times)), "min_ms": times[0], "max_ms": times[-1],
        "psnr": None, "rmse": None, "max_error": None,
    }

    if args.bench:
        # All of segcast's frames of the rounds: medians of round medians,
        # one entry per step; "paired_segcast_trc" is the standard step 0.5
        # (or the first step given).
        runs = []
        for step, rounds in paired.items():
            runs.append({
                "step": step, "isa": rounds[0]["isa"], "threads": rounds[0]["threads"],
                "rounds": len(rounds),
                "median_ms": float(np.median([p["median_ms"] for p in rounds])),
                "min_ms": min(p["min_ms"] for p in rounds),
                "max_ms": max(p["max_ms"] for p in rounds),
                "psnr": rounds[0]["psnr"], "samples": rounds[0].get("samples"),
            })
        result["paired_segcast_trc_steps"] = runs
        result["paired_segcast_trc"] = next((r for r in runs if r["step"] == 0.5), runs[0])

    ref_path = args.reference
    if not ref_path and args.segcast_json:
        ref_path = reference_from_json(args.segcast_json, "ch2-anterior")
    if ref_path:
        ref, fields = read_reference(ref_path)
        if ref.shape[:2] != image.shape[:2]:
            raise SystemExit(f"vtk_bench: reference {ref.shape[1]}x{ref.shape[0]} is not "
                             f"{width}x{height}")
        ref_rgb = ref[..., :3]  # premultiplied over black
        variants = {"as read": image, "mirrored left-right": image[:, ::-1],
                    "mirrored top-bottom": image[::-1], "rotated 180": image[::-1, ::-1]}
        rmse_of = {name: compare(img, ref_rgb)[0] for name, img in variants.items()}
        best = min(rmse_of, key=rmse_of.get)
        result["orientation"] = {"rmse": rmse_of, "best": best, "ok": best == "as read"}
        if best != "as read":
            print(f"vtk_bench: orientation check FAILED: the VTK image matches the reference "
                  f"best {best} ({rmse_of})", file=sys.stderr)
        rmse, psnr, max_error = compare(image, ref_rgb)
        result.update(rmse=rmse, psnr=psnr if np.isfinite(psnr) else None, max_error=max_error)
        result["reference"] = {"method": "trc", "step": float(fields.get("segcast_step", "nan")),
                               "file": ref_path}
        if args.out_dir:
            # For the eye: VTK | segcast's reference | 4 x |difference|.
            os.makedirs(args.out_dir, exist_ok=True)
            diff = np.clip(4.0 * np.abs(image - ref_rgb), 0, 1)
            write_png(os.path.join(args.out_dir, "ch2-anterior-vtk-vs-segcast.png"),
                      np.concatenate([image, np.clip(ref_rgb, 0, 1), diff], axis=1))
    if args.out_dir:
        os.makedirs(args.out_dir, exist_ok=True)
        write_png(os.path.join(args.out_dir, "ch2-anterior-vtk.png"), image)

    text = json.dumps({"tool": "vtk_bench.py", "results": [result]}, indent=1)
    if args.json:
        with open(args.json + ".tmp", "w") as f:
            f.write(text + "\n")
        os.replace(args.json + ".tmp", args.json)
    print(f"vtk {result['vtk_version']} {result['mapper']} ({result['render_window']}): "
          f"{result['median_ms']:.1f} ms (min {result['min_ms']:.1f}, max {result['max_ms']:.1f}), "
          f"PSNR {result['psnr'] if result['psnr'] is None else round(result['psnr'], 2)} dB "
          f"against the reference")
    for p in result.get("paired_segcast_trc_steps", []):
        print(f"segcast TRC step {p['step']:g} ({p['isa']}) in alternating rounds: "
              f"{p['median_ms']:.1f} ms, PSNR {p['psnr']} dB, "
              f"speed-up over VTK {result['median_ms'] / p['median_ms']:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
