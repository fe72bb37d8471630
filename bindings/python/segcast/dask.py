"""segcast.dask: render a dask array larger than memory, chunk by chunk.

Sort-last parallel rendering (as IceT and ParaView do it) on Dask: every
chunk of the array is rendered by one task as a brick of the whole volume
(segcast.h, segcast_settings.region), into a partial premultiplied image
cropped to the brick's screen footprint; the partials are composited with
`over` front to back in a visibility order, by a tree of tasks that keeps
that order, with segcast_composite_over.  Install with
``pip install ./bindings/python[dask]``.

Why this is the whole image, and where it is not:

* Which samples a brick takes.  Along axis a a chunk holds voxels
  [c0, c1) of the whole volume.  Its brick samples the lattice points p with
  c0 <= p < c1 (index coordinates of the whole volume), the upper face
  closed only at the volume's last index n - 1, so that the bricks partition
  the samples of every ray.  A trilinear sample in [c1 - 1, c1) reads voxel
  c1: the task reads the chunk plus ONE voxel past its upper faces, and no
  voxel below its lower faces.  It reads one voxel more past the upper face
  (two in all) so that the brick's upper face is an interior index of its
  own volume and stays half-open (a face at a volume's last index is
  closed; that voxel is never sampled).  With the gradient criterion G the
  central differences reach one voxel further on both sides: one voxel below
  the lower faces too.  Fixed SRC ("src-fixed", segments of n) reads
  further: its segments lie on the camera's lattice (segment j holds the
  lattice points k with floor(k / n) == j, segcast.h "Composition"), a
  brick composites its part of each, and the brick's first segment on a
  ray takes the whole render's representative, lattice point j n (or the
  ray's entry into the whole volume), which lies up to e_a = (n - 1) dt
  |d_a| / spacing_a voxels before the brick's face on axis a (d the unit
  ray direction in the volume's frame: the view direction for
  orthographic, at most 1 for perspective).  So the task reads ceil(e_a)
  voxels more on each side of the chunk (one more where e_a is a whole
  number, against rounding), clamped to the volume; the representative's
  trilinear neighbours are then in the brick, and so is the ray's entry
  into the whole volume where that is the representative, so the brick's
  own volume box gives the same kv (segcast.h).  A chunk whose only voxel
  is the last (c0 = n - 1) has no samples of its own (its face belongs to
  the brick below) and is skipped.
* Where its samples fall.  The brick is a volume of its own whose origin is
  the whole volume's origin moved by D diag(spacing) (its first voxel's
  indices), so its voxels sit at their world positions and the camera's
  lattice t_k = k dt (which depends only on the camera) is the same.  The
  renderer moves the camera into each brick's frame, D^T (eye - origin): a
  different origin rounds differently, so sample positions differ by a few
  ulps of the coordinates (about 1e-13 voxel at 1024 voxels) and a float32
  sample value by at most an ulp or two.  Measured on 1024^3 and 256^3
  volumes (docs/dask.md): at most 1e-6 per channel, TRC, with the scalar
  renderer (the float32 SIMD renderers place samples within 6.2e-5 voxel
  of it relative to per-ray anchors, so bricks and whole then differ by
  up to about 2e-5, each within SIMD's bound of the oracle); a lattice point
  exactly on a shared face could in principle land in both bricks or neither
  after such a rounding, which needs the lattice to hit the face to within
  1e-13: never observed.
* TRC and fixed SRC are exact in that sense (fixed SRC on the scalar ISA;
  the SIMD ISAs place each brick's samples relative to anchors of its own
  spans, within their position bound of the oracle, so bricks and whole
  then differ by up to twice SIMD's bound).  Adaptive SRC ("src") ends a
  segment at every brick face (each brick composites its own segments): it
  is close to, not equal to, the render of the whole volume (docs/dask.md
  gives the measured differences).
  early_stop < 1 would stop rays per brick (a brick cannot see the opacity
  in front of it), so the bricks render with early_stop 1: compare with
  segcast.render(..., early_stop=1), not its default 1 - 2^-9.

Visibility order for a grid of bricks (segcast.h, segcast_composite_over):
on each axis, rank the bricks by their distance from the eye's side --
orthographic: increasing index when the view direction's component on that
axis is positive, decreasing when negative; perspective: |b - b_eye| with
b_eye the brick row holding the eye's coordinate (clamped to the grid) --
and composite in increasing sum of ranks.  A ray crosses the grid's slabs
away from the eye on every axis, so a brick that hides another has no
larger rank on any axis and a smaller one on one: any order by that sum
puts it first.
"""
import numbers

import numpy as np

import dask
import dask.array as da

from . import (Camera, TransferFunction, Volume, _check, _context, _pointer, ffi, lib,
               render as _render_volume, split_affine)

__all__ = ["render", "composite_over"]

# Render options passed to segcast.render as they are; region, background
# and early_stop are this module's business.
_OPTIONS = ("method", "S", "M", "n", "step", "representative", "G", "isa", "skip",
            "tile_size", "threads", "backend", "device")


# --- Compositing --------------------------------------------------------------------

class Partial:
    """A placed partial image: ``rgba`` (h, w, 4) float32 premultiplied,
    its pixel (0, 0) at pixel (x, y) of the frame; plus the summed render
    statistics of the bricks it holds."""

    __slots__ = ("x", "y", "rgba", "stats")

    def __init__(self, x, y, rgba, stats=None):
        self.x, self.y, self.rgba = int(x), int(y), rgba
        self.stats = stats or {}

    @property
    def empty(self):
        return self.rgba.shape[0] == 0 or self.rgba.shape[1] == 0


def composite_over(partials, box=None):
    """Composites Partials given front to back (segcast_composite_over)
    into one Partial covering `box` = (x, y, width, height), by default
    the box that bounds them all."""
    parts = [p for p in partials if not p.empty]
    stats = _sum_stats(p.stats for p in partials)
    if box is None:
        if not parts:
            return Partial(0, 0, np.zeros((0, 0, 4), np.float32), stats)
        x0 = min(p.x for p in parts)
        y0 = min(p.y for p in parts)
        x1 = max(p.x + p.rgba.shape[1] for p in parts)
        y1 = max(p.y + p.rgba.shape[0] for p in parts)
        box = (x0, y0, x1 - x0, y1 - y0)
    x, y, w, h = (int(v) for v in box)
    out = np.zeros((h, w, 4), np.float32)
    arrays = [np.ascontiguousarray(p.rgba, np.float32) for p in parts]
    c_parts = ffi.new("segcast_image_part[]", max(len(parts), 1))
    for i, (p, a) in enumerate(zip(parts, arrays)):
        c_parts[i].rgba = _pointer("float *", a)
        c_parts[i].x, c_parts[i].y = p.x, p.y
        c_parts[i].width, c_parts[i].height = a.shape[1], a.shape[0]
    ctx = _context()
    _check(lib.segcast_composite_over(ctx, _pointer("float *", out), out.size, x, y, w, h,
                                      c_parts, len(parts)), ctx)
    return Partial(x, y, out, stats)


def _sum_stats(all_stats):
    total = {}
    for s in all_stats:
        for k, v in s.items():
            if isinstance(v, numbers.Number) and not isinstance(v, bool):
                total[k] = total.get(k, 0) + v
    return total


# --- Geometry of the bricks -----------------------------------------------------------

def _boundaries(chunks):
    """Chunk sizes along one axis -> their first indices and the end."""
    return np.concatenate([[0], np.cumsum(chunks)]).astype(np.int64)


def _camera_basis(camera):
    eye, center, up = (np.array(v, float) for v in (camera.eye, camera.center, camera.up))
    d = center - eye
    d /= np.linalg.norm(d)
    u = up - (up @ d) * d
    u /= np.linalg.norm(u)
    return eye, d, u, np.cross(d, u)


def _footprint(corners, camera, width, height):
    """Conservative pixel box (x0, y0, x1, y1), x1 and y1 exclusive, of the
    world points `corners` (8 x 3) seen by `camera`, clipped to the image;
    None when it is empty.  A box that reaches the eye's plane
    (perspective) may cover any pixel: the whole image."""
    eye, d, u, r = _camera_basis(camera)
    rel = corners - eye
    if camera.projection == "perspective":
        depth = rel @ d
        if np.any(depth <= 1e-9 * max(1.0, np.abs(rel).max())):
            return 0, 0, width, height
        view_h = 2.0 * np.tan(np.radians(camera.param) / 2.0)
        px, py = (rel @ r) / depth, (rel @ u) / depth
    else:
        view_h = camera.param
        px, py = rel @ r, rel @ u
    view_w = view_h * width / height
    # Pixel (x, y) has its centre at ((x + 0.5) / W - 0.5) * view_w (segcast.h,
    # "Rays"); a ray through the box has its centre inside the corners' hull.
    fx = (px / view_w + 0.5) * width - 0.5
    fy = (0.5 - py / view_h) * height - 0.5
    x0 = max(int(np.floor(fx.min())) - 1, 0)
    y0 = max(int(np.floor(fy.min())) - 1, 0)
    x1 = min(int(np.ceil(fx.max())) + 2, width)
    y1 = min(int(np.ceil(fy.max())) + 2, height)
    if x1 <= x0 or y1 <= y0:
        return None
    return x0, y0, x1, y1


def _rank(b, cuts, eye, direction, perspective):
    """Rank of brick row b along one axis: 0 in front (module docstring)."""
    count = len(cuts) - 1
    if not perspective:
        return b if direction >= 0 else count - 1 - b
    at = int(np.searchsorted(cuts[1:-1], eye, side="right"))
    return abs(b - at)


def _camera_spec(camera):
    return (camera.projection, camera.eye, camera.center, camera.up, camera.param)


def _camera_from(spec):
    projection, eye, center, up, param = spec
    make = Camera.perspective if projection == "perspective" else Camera.orthographic
    return make(eye, center, up, param)


def _tf_spec(tf):
    rgba, entries = ffi.new("float **"), ffi.new("size_t *")
    lo, hi, unit = ffi.new("double *"), ffi.new("double *"), ffi.new("double *")
    _check(lib.segcast_tf_info(tf._handle, rgba, entries, lo, hi, unit))
    table = np.frombuffer(ffi.buffer(rgba[0], entries[0] * 16), np.float32).reshape(-1, 4)
    return table.copy(), (lo[0], hi[0]), unit[0]


# --- One brick ------------------------------------------------------------------------

def _slab(chunk, slices):
    """The part of a neighbour's chunk that a brick reads, cut where that
    chunk lies, so that only the slab moves."""
    return np.ascontiguousarray(chunk[slices])


def _render_brick(pieces, tf_spec, camera_spec, width, height, spacing, origin, direction,
                  region, footprint, options):
    """The task of one chunk: its voxels (z, y, x, with the overlap) as a
    brick placed at `origin`, rendered with `region` and cropped.  pieces:
    (shape, [(destination slices, array, slices of it), ...]), the brick's
    voxels gathered from its own chunk and its neighbours' slabs."""
    table, domain, unit = tf_spec
    tf = TransferFunction(table, domain, unit)
    camera = _camera_from(camera_spec)
    shape, parts = pieces
    block = np.empty(shape, parts[0][1].dtype)
    for destination, part, cut in parts:
        block[destination] = part[cut]
    volume = Volume(block, spacing=spacing, origin=origin, direction=direction,
                    copy=block.dtype not in (np.uint8, np.uint16, np.int16, np.float32))
    image, stats = _render_volume(volume, tf, camera, width, height, region=region, **options)
    x0, y0, x1, y1 = footprint
    return Partial(x0, y0, np.ascontiguousarray(image[y0:y1, x0:x1]), stats)


def _fixed_reach(spacing, direction, camera, options):
    """Fixed SRC: the voxels a brick reads beyond each face per axis (x, y,
    z) for the representatives of its first segments (module docstring):
    ceil(e_a), or e_a + 1 where e_a is a whole number; 0 for other methods."""
    if options.get("method", "src") != "src-fixed":
        return (0, 0, 0)
    n = int(options.get("n", 3))
    dt = float(options.get("step", 0.5)) * min(spacing)
    if camera.projection == "perspective":
        d = np.ones(3)
    else:
        _, view, _, _ = _camera_basis(camera)
        d = np.abs(direction.T @ view)
    e = (n - 1) * dt * d / np.asarray(spacing, float)
    return tuple(int(np.floor(v)) + 1 if v > 0 else 0 for v in e)


def _plan(shape_zyx, chunks_zyx, spacing, origin, direction, camera, width, height,
          gradient, reach=(0, 0, 0)):
    """The bricks of a chunk grid: for each, the slices (z, y, x) it reads,
    its volume's origin, its region, its pixel footprint and its sort key;
    the list in visibility order.  reach: voxels more to read on each side
    per axis (x, y, z), for fixed SRC's representatives."""
    dims = shape_zyx[::-1]
    cuts = [_boundaries(c) for c in chunks_zyx[::-1]]  # x, y, z
    step = np.asarray(spacing, float)
    eye, d, _, _ = _camera_basis(camera)
    eye_index = direction.T @ (eye - origin) / step
    dir_index = direction.T @ d / step
    perspective = camera.projection == "perspective"
    bricks = []
    for bz in range(len(cuts[2]) - 1):
        for by in range(len(cuts[1]) - 1):
            for bx in range(len(cuts[0]) - 1):
                b = (bx, by, bz)
                lo_v, hi_v, region_lo, region_hi, key = [], [], [], [], 0
                keep = True
                for a in range(3):
                    n, c0, c1 = dims[a], int(cuts[a][b[a]]), int(cuts[a][b[a] + 1])
                    if n == 1:
                        lo_v.append(0), hi_v.append(0), region_lo.append(0), region_hi.append(0)
                        continue
                    top = min(c1, n - 1)
                    if top <= c0:
                        keep = False  # the last voxel alone: the brick below takes its face
                        break
                    # Module docstring: the voxel past the face for the
                    # trilinear samples below it, one more to keep the face
                    # half-open, one more on each side for gradients, and
                    # fixed SRC's reach on each side.
                    lo = max(c0 - (1 if gradient else 0) - reach[a], 0)
                    hi = min(c1 + (2 if gradient else 1) + reach[a], n - 1)
                    lo_v.append(lo), hi_v.append(hi)
                    region_lo.append(c0 - lo), region_hi.append(top - lo)
                    key += _rank(b[a], cuts[a], eye_index[a], dir_index[a], perspective)
                if not keep:
                    continue
                first = [int(cuts[a][b[a]]) for a in range(3)]
                last = [min(int(cuts[a][b[a] + 1]), dims[a] - 1) for a in range(3)]
                box = np.array([[(last if bit else first)[a] for a, bit in enumerate(corner)]
                                for corner in np.ndindex(2, 2, 2)], float)
                corners = origin + (box * step) @ direction.T
                footprint = _footprint(corners, camera, width, height)
                if footprint is None:
                    continue
                bricks.append({
                    "key": key, "index": b,
                    "slices": tuple(slice(lo_v[a], hi_v[a] + 1) for a in (2, 1, 0)),
                    "own": tuple(slice(int(cuts[a][b[a]]), int(cuts[a][b[a] + 1]))
                                 for a in (2, 1, 0)),
                    "origin": tuple(origin + direction @ (np.array(lo_v, float) * step)),
                    "region": (tuple(region_lo), tuple(region_hi)),
                    "footprint": footprint,
                })
    bricks.sort(key=lambda brick: (brick["key"], brick["index"][::-1]))
    return bricks


def _pieces(brick, chunk_sizes, chunks, slab):
    """What a brick task reads: its own chunk (whole, from where it lies)
    and, from each neighbour, a slab task's output.  A graph of whole-chunk
    reads, not of slices of the array: dask fuses a slice into the read of
    its chunk, and a compressed store decompresses the whole chunk for
    every slab, up to 27 times per chunk with fixed SRC's overlap."""
    per_axis = []
    for a, want in enumerate(brick["slices"]):  # z, y, x
        bounds = _boundaries(chunk_sizes[a])
        spans = []
        for c in range(len(chunk_sizes[a])):
            g0, g1 = max(want.start, bounds[c]), min(want.stop, bounds[c + 1])
            if g0 < g1:
                spans.append((c, slice(g0 - want.start, g1 - want.start),
                              slice(g0 - bounds[c], g1 - bounds[c])))
        per_axis.append(spans)
    own = brick["index"][::-1]  # z, y, x
    parts = []
    for z, y, x in np.ndindex(*(len(s) for s in per_axis)):
        (cz, dz, sz), (cy, dy, sy), (cx, dx, sx) = per_axis[0][z], per_axis[1][y], per_axis[2][x]
        chunk, cut = chunks[cz, cy, cx], (sz, sy, sx)
        if (cz, cy, cx) != own:
            chunk, cut = slab(chunk, cut), (slice(None),) * 3
        parts.append(((dz, dy, dx), chunk, cut))
    shape = tuple(s.stop - s.start for s in brick["slices"])
    return shape, parts


def _voxels(slices):
    return int(np.prod([s.stop - s.start for s in slices]))


# --- The renderer ----------------------------------------------------------------------

def _placement(spacing, origin, direction, affine):
    """spacing, origin, direction as the library keeps them (a one-voxel
    volume normalises them exactly as the bricks' volumes will)."""
    if affine is not None:
        if spacing is not None or origin is not None or direction is not None:
            raise ValueError("segcast.dask.render: affine= gives spacing, origin and "
                             "direction already; pass either affine= or the three")
        spacing, direction, origin = split_affine(affine)
    probe = Volume(np.zeros((1, 1, 1), np.uint8), spacing=spacing, origin=origin,
                   direction=direction)
    return probe.spacing, np.array(probe.origin), np.array(probe.direction)


def _zyx(array, axes):
    if axes is None or axes == "zyx":
        return array
    if not isinstance(axes, str) or sorted(axes) != ["x", "y", "z"]:
        raise ValueError("segcast.dask.render: axes %r: must name the array's axes with the "
                         "letters x, y, z in its order, e.g. \"zyx\" (the default) or \"xyz\""
                         % (axes,))
    return array.transpose((axes.index("z"), axes.index("y"), axes.index("x")))


def render(array, tf, camera, width, height, spacing=None, origin=None, direction=None,
           affine=None, axes=None, client=None, background=None, early_stop=None,
           split_every=4, threads=1, **options):
    """Renders the dask array `array` through `camera` with `tf`, one task
    per chunk, the partial images composited front to back on the workers.

    array: a 3-D dask array (from zarr, HDF5, a memmap, ...) indexed like
    segcast.Volume's: (z, y, x) by default, or as ``axes`` says ("xyz" for
    nibabel-like arrays); spacing, origin, direction or affine place it in
    the world as for segcast.Volume.  tf, camera, width, height and the
    render options (method, S, M, n, step, representative, G, isa, skip,
    tile_size, backend, device) as for segcast.render; threads: per task,
    1 by default (the workers are the parallelism).  background: applied to
    the composited image (the bricks render over zero).  early_stop: None
    or 1, and the bricks always render with 1 (no early termination: a
    brick cannot see the opacity in front of it), so compare with
    segcast.render(..., early_stop=1), not with its default 1 - 2^-9,
    which stops rays at that opacity (a difference of up to 2^-9).

    client: a dask.distributed Client to run on; None uses the default
    scheduler (a client made current, else dask's local one).
    split_every: partials composited per reduction task.

    The image equals segcast.render of the whole volume for TRC and fixed
    SRC up to float rounding (module docstring; docs/dask.md: fixed SRC
    reads (n - 1) step voxels more around each chunk); adaptive SRC ends
    its segments at chunk faces, so it differs slightly.

    Returns (image, stats): image (height, width, 4) float32 premultiplied;
    stats the summed C statistics of the bricks plus "bricks" (rendered),
    "chunks", "partial_bytes" (the bytes of the cropped partial images
    sent to the reduction: what moves per frame, besides the overlap) and
    "overlap_bytes" (the voxels the bricks read beyond their own chunks:
    the slabs of neighbouring chunks that move to them)."""
    if not isinstance(array, da.Array):
        raise TypeError("segcast.dask.render: array must be a dask array, got %s (wrap it "
                        "with dask.array.from_array or from_zarr)" % type(array).__name__)
    if array.ndim != 3:
        raise ValueError("segcast.dask.render: array must be 3-D, got shape %s"
                         % (array.shape,))
    if not isinstance(tf, TransferFunction):
        raise TypeError("segcast.dask.render: tf must be a segcast.TransferFunction, got %s"
                        % type(tf).__name__)
    if not isinstance(camera, Camera):
        raise TypeError("segcast.dask.render: camera must be a segcast.Camera, got %s"
                        % type(camera).__name__)
    if early_stop is not None and early_stop != 1.0:
        raise ValueError("segcast.dask.render: early_stop %r: must be 1 or None (each chunk "
                         "is rendered without the opacity in front of it)" % (early_stop,))
    if "region" in options:
        raise ValueError("segcast.dask.render: region: slice the dask array instead")
    unknown = sorted(set(options) - set(_OPTIONS))
    if unknown:
        raise TypeError("segcast.dask.render: unknown option(s) %s" % ", ".join(unknown))
    if not isinstance(split_every, numbers.Integral) or split_every < 2:
        raise ValueError("segcast.dask.render: split_every %r: must be an integer >= 2"
                         % (split_every,))
    array = _zyx(array, axes)
    if any(n == 0 for n in array.shape):
        raise ValueError("segcast.dask.render: array of shape %s is empty" % (array.shape,))
    # Bad options fail here, once, not in every task: a 2-voxel trial.
    spacing, origin, direction = _placement(spacing, origin, direction, affine)
    probe = Volume(np.zeros((2, 2, 2), np.uint8))
    _render_volume(probe, tf, camera, 1, 1, threads=threads, background=background,
                   **options)
    options = dict(options, threads=threads, early_stop=1.0)
    gradient = options.get("method", "src") == "src" and options.get("G") is not None
    bricks = _plan(array.shape, array.chunks, spacing, origin, direction, camera, width,
                   height, gradient, _fixed_reach(spacing, direction, camera, options))
    tf_spec, camera_spec = _tf_spec(tf), _camera_spec(camera)
    render_brick = dask.delayed(_render_brick, pure=True)
    chunks = array.to_delayed()
    slab = dask.delayed(_slab, pure=True)
    partials = [render_brick(_pieces(brick, array.chunks, chunks, slab), tf_spec, camera_spec,
                             width, height, spacing, brick["origin"], direction,
                             brick["region"], brick["footprint"], options)
                for brick in bricks]
    reduce = dask.delayed(composite_over, pure=True)
    # A tree that keeps the order: consecutive runs of split_every.
    while len(partials) > 1:
        partials = [reduce(partials[i:i + split_every])
                    for i in range(0, len(partials), split_every)]
    if not partials:
        result = Partial(0, 0, np.zeros((0, 0, 4), np.float32))
    elif client is not None:
        result = client.compute(partials[0]).result()
    else:
        result = dask.compute(partials[0])[0]
    image = composite_over([result], (0, 0, width, height)).rgba
    if background is not None:
        bg = np.asarray(background, np.float32)
        image = image + (np.float32(1) - image[..., 3:4]) * bg
    stats = dict(result.stats)
    stats["bricks"] = len(bricks)
    stats["chunks"] = int(np.prod([len(c) for c in array.chunks]))
    stats["partial_bytes"] = int(sum(4 * 4 * (b["footprint"][2] - b["footprint"][0]) *
                                     (b["footprint"][3] - b["footprint"][1]) for b in bricks))
    stats["overlap_bytes"] = int(array.dtype.itemsize * sum(
        _voxels(b["slices"]) - _voxels(b["own"]) for b in bricks))
    return image.astype(np.float32, copy=False), stats
