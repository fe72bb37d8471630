"""make dask-bench: a 1024^3 uint8 zarr volume rendered at 512 x 512 by
segcast.dask on a LocalCluster of single-threaded workers limited to 512 MB
each, against the single-process render of the same voxels (a memmap).

Writes the phantom chunk by chunk (never whole in memory), then prints one
JSON line per measurement: the error against the single-process render
(TRC, fixed and adaptive SRC; orthographic oblique, orthographic along an
axis, perspective oblique), the time for 1, 2 and 4 workers, the bytes of
partial images and overlap slabs moved per frame, where the workers' time
goes (dask's task stream: reading, rendering, compositing, transfers) and
each worker's peak resident memory.  $DASK_BENCH_REPEATS (default 3) frames
per worker count; quote their median.
Usage: bench.py DIR [SIZE [CHUNK]]  (default 1024 and 128)."""
import json
import os
import sys
import threading
import time

import numpy as np
import zarr
import dask.array as da
import distributed
import psutil  # a dependency of distributed

import segcast
import segcast.dask as sd


def phantom_block(z0, y0, x0, shape, size):
    """A procedural phantom: a shell, two ellipsoids and a ripple, computed
    for one block from its coordinates (so no process holds the whole)."""
    z, y, x = np.meshgrid(*[(np.arange(o, o + n) + 0.5) / size * 2 - 1
                            for o, n in zip((z0, y0, x0), shape)], indexing="ij", sparse=True)
    r = np.sqrt(x * x + (y / 0.9) ** 2 + (z / 0.8) ** 2)
    v = np.where((r < 0.9) & (r > 0.84), 230.0, 0.0)
    v = v + np.where(r <= 0.84, 70.0 + 25.0 * np.sin(9 * x) * np.cos(7 * y + 3 * z), 0.0)
    v = v + np.where(((x - 0.3) / 0.2) ** 2 + (y / 0.35) ** 2 + ((z + 0.1) / 0.3) ** 2 < 1, 110, 0)
    v = v + np.where(((x + 0.35) / 0.15) ** 2 + ((y - 0.2) / 0.15) ** 2 + (z / 0.5) ** 2 < 1, 150, 0)
    return np.clip(v, 0, 255).astype(np.uint8)


def write(folder, size, chunk):
    path, raw = os.path.join(folder, "phantom.zarr"), os.path.join(folder, "phantom.u8")
    if os.path.exists(raw) and os.path.getsize(raw) == size ** 3:
        return path, raw
    z = zarr.open(path, mode="w", shape=(size,) * 3, chunks=(chunk,) * 3, dtype=np.uint8)
    mm = np.memmap(raw, np.uint8, "w+", shape=(size,) * 3)
    for k in range(0, size, chunk):
        for j in range(0, size, chunk):
            for i in range(0, size, chunk):
                b = phantom_block(k, j, i, (min(chunk, size - k), min(chunk, size - j),
                                            min(chunk, size - i)), size)
                z[k:k + b.shape[0], j:j + b.shape[1], i:i + b.shape[2]] = b
                mm[k:k + b.shape[0], j:j + b.shape[1], i:i + b.shape[2]] = b
    mm.flush()
    del mm
    return path, raw


class PeakRSS:
    """Polls the resident memory of the worker processes every 20 ms (the
    workers' own ru_maxrss would report the RSS of the process that spawned
    them, which exec keeps)."""

    def __init__(self, client):
        self.processes = {addr: psutil.Process(pid)
                          for addr, pid in client.run(os.getpid).items()}
        self.peak = dict.fromkeys(self.processes, 0)
        self.running = True
        self.thread = threading.Thread(target=self.poll, daemon=True)
        self.thread.start()

    def poll(self):
        while self.running:
            for addr, proc in self.processes.items():
                try:
                    self.peak[addr] = max(self.peak[addr], proc.memory_info().rss)
                except psutil.Error:
                    pass
            time.sleep(0.02)

    def stop(self):
        self.running = False
        self.thread.join()
        return sorted(round(v / 2 ** 20) for v in self.peak.values())


def breakdown(task_stream):
    """Seconds of worker time per kind of task in one frame, from dask's
    task stream: 'read' (the zarr chunks and their slicing: every task
    that is not a render or a composite), 'render' (_render_brick: the
    brick's volume, segcast_render, the crop), 'composite'
    (composite_over), and 'transfer' (data moved between workers)."""
    out = {"read": 0.0, "render": 0.0, "composite": 0.0, "transfer": 0.0, "tasks": 0}
    for task in task_stream:
        name = distributed.utils.key_split(task["key"])
        kind = "render" if name.endswith("render_brick") else \
            "composite" if name == "composite_over" else "read"
        out["tasks"] += 1
        for ss in task["startstops"]:
            seconds = ss["stop"] - ss["start"]
            if ss["action"] == "compute":
                out[kind] += seconds
            elif ss["action"] == "transfer":
                out["transfer"] += seconds
    return {k: round(v, 3) if isinstance(v, float) else v for k, v in out.items()}


def frame(array, tf, cam, W, H, client, **options):
    """One frame on the cluster: (image, row of measurements)."""
    with distributed.get_task_stream(client) as ts:
        t = time.perf_counter()
        image, stats = sd.render(array, tf, cam, W, H, client=client, **options)
        seconds = time.perf_counter() - t
    row = {"seconds": round(seconds, 2), "bricks": stats["bricks"],
           "partial_bytes": stats["partial_bytes"], "overlap_bytes": stats["overlap_bytes"],
           "render_ms_sum": round(stats["render_ms"], 1),
           "setup_ms_sum": round(stats["setup_ms"], 1)}
    row.update(breakdown(ts.data))
    return image, row


def main():
    folder = sys.argv[1]
    size = int(sys.argv[2]) if len(sys.argv) > 2 else 1024
    chunk = int(sys.argv[3]) if len(sys.argv) > 3 else 128
    repeats = int(os.environ.get("DASK_BENCH_REPEATS", "3"))
    os.makedirs(folder, exist_ok=True)
    t = time.perf_counter()
    path, raw = write(folder, size, chunk)
    print(json.dumps({"phantom": size, "chunk": chunk, "write_s": time.perf_counter() - t,
                      "cpus": os.cpu_count(), "load_average": os.getloadavg()}), flush=True)
    tf = segcast.TransferFunction.from_points([(40, 0), (80, 0.02), (150, 0.08), (230, 0.5)],
                                              [(0, (0.3, 0.4, 0.9)), (255, (1, 0.9, 0.7))],
                                              domain=(0, 255))
    whole = segcast.Volume(np.memmap(raw, np.uint8, "r", shape=(size,) * 3))
    c = np.array(whole.center)
    diag = size * 1.8
    cams = {
        "orthographic oblique": segcast.Camera.orthographic(c + (-0.6 * diag, 0.7 * diag, 0.4 * diag),
                                                            c, (0, 0, 1), diag),
        "orthographic axis": segcast.Camera.looking(whole, "-y", "+z"),
        "perspective oblique": segcast.Camera.perspective(c + (-0.9 * size, 1.1 * size, 0.6 * size),
                                                          c, (0, 0, 1), 45),
    }
    array = da.from_zarr(path)
    W = H = 512
    timed = ("trc", "orthographic oblique")
    # Accuracy (4 workers): every method on the default ISA, and TRC and
    # fixed SRC with the scalar ISA on both sides (the exact pairs).
    runs = [(m, name, None) for name in cams for m in ("trc", "src-fixed", "src")] + \
        [(m, name, "scalar") for name in cams for m in ("trc", "src-fixed")]
    for workers in (4, 2, 1):
        with distributed.LocalCluster(n_workers=workers, threads_per_worker=1,
                                      memory_limit="512MB", processes=True,
                                      dashboard_address=None) as cluster, \
                distributed.Client(cluster) as client:
            rss = PeakRSS(client)
            if workers == 4:
                for method, name, isa in runs:
                    image, row = frame(array, tf, cams[name], W, H, client, method=method,
                                       isa=isa)
                    row.update({"workers": workers, "method": method, "camera": name,
                                "isa": isa or segcast.isa_best()})
                    t = time.perf_counter()
                    want, _ = segcast.render(whole, tf, cams[name], W, H, method=method,
                                             early_stop=1.0, isa=isa)
                    row["single_process_s"] = round(time.perf_counter() - t, 2)
                    err = np.abs(image - want)
                    row["max_error"] = float(err.max())
                    row["rmse"] = float(np.sqrt((err[..., :3] ** 2).mean()))
                    row["peak"] = float(want.max())
                    print(json.dumps(row), flush=True)
            # Time against workers: the same frame `repeats` times.
            for r in range(repeats):
                _, row = frame(array, tf, cams[timed[1]], W, H, client, method=timed[0])
                row.update({"workers": workers, "method": timed[0], "camera": timed[1],
                            "repeat": r, "load_average": os.getloadavg()[0]})
                print(json.dumps(row), flush=True)
            print(json.dumps({"workers": workers, "worker_peak_rss_mb": rss.stop()}),
                  flush=True)
    for r in range(repeats):
        t = time.perf_counter()
        segcast.render(whole, tf, cams[timed[1]], W, H, method=timed[0], early_stop=1.0)
        print(json.dumps({"single_process": True, "method": timed[0], "camera": timed[1],
                          "threads": os.cpu_count(), "seconds": round(time.perf_counter() - t, 2),
                          "repeat": r}), flush=True)


if __name__ == "__main__":
    main()
