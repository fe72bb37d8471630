"""The report's figures (matplotlib, Agg): PNGs written beside docs/report.md.

Every function takes measured data and a path and draws nothing it was not
given, so the figures always show this run's numbers.
"""
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)
import numpy as np  # noqa: E402

# One colour and marker per method family, the same in every figure.
FAMILY_STYLE = {
    "TRC": dict(color="#1f77b4", marker="o"),
    "fixed SRC": dict(color="#2ca02c", marker="s"),
    "SRC, S sweep": dict(color="#d62728", marker="^"),
    "SRC, M sweep": dict(color="#ff7f0e", marker="v"),
    "SRC + G": dict(color="#9467bd", marker="D"),
    "SRC, other": dict(color="#8c564b", marker="P"),
    "TRC, ERT 1-2^-9": dict(color="#17becf", marker="o"),
    "tolerance": dict(color="#000000", marker="*"),
}


def over_black(image):
    """An (H, W, 4) premultiplied image over black as displayable RGB."""
    return np.clip(image[..., :3], 0.0, 1.0)


def figure1(sweeps, trc, scene_label, path):
    """Figure 1 of the paper again, with error: time per frame (left axis,
    median and min-max) and PSNR (right axis) against S, M and G.
    sweeps: [(title, x label, xs, results)], trc: the TRC result at the
    same step (drawn as horizontal lines)."""
    fig, axes = plt.subplots(1, len(sweeps), figsize=(5.2 * len(sweeps), 4.2))
    for ax, (title, xlabel, xs, results) in zip(np.atleast_1d(axes), sweeps):
        ms = np.array([r["ms"] for r in results])
        lo = np.array([r["ms_lo"] for r in results])
        hi = np.array([r["ms_hi"] for r in results])
        ax.errorbar(xs, ms, yerr=[ms - lo, hi - ms], color="#d62728", marker="o", capsize=3,
                    label="SRC time")
        ax.axhline(trc["ms"], color="#1f77b4", linestyle="--", label="TRC time")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("time per frame (ms, median, min-max)")
        ax.set_ylim(0, max(hi.max(), trc["ms_hi"]) * 1.15)
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
        twin = ax.twinx()
        twin.plot(xs, [r["psnr"] for r in results], color="#444444", marker="s",
                  linestyle=":", label="SRC PSNR")
        twin.axhline(trc["psnr"], color="#444444", linestyle="-.", linewidth=0.8,
                     label="TRC PSNR")
        twin.set_ylabel("PSNR against TRC at step 1/16 (dB)")
        lines = ax.get_legend_handles_labels()
        more = twin.get_legend_handles_labels()
    # One legend for the three panels, below them, where it hides no curve.
    fig.legend(lines[0] + more[0], lines[1] + more[1], fontsize=9, loc="lower center", ncol=4)
    fig.suptitle("Figure 1 again, with error: %s" % scene_label, fontsize=11)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def pareto(panels, path, annotate=True):
    """PSNR against time per frame, one curve per method family, with the
    Pareto front.  panels: [(title, {family: [(label, result)]}, front)]
    where front is the list of Pareto-optimal results."""
    cols = min(len(panels), 3)
    rows = math.ceil(len(panels) / cols)
    size = (8.5, 6.0) if cols == 1 else (5.6 * cols, 4.8 * rows)
    fig, axes = plt.subplots(rows, cols, figsize=size, squeeze=False)
    for ax, (title, families, front) in zip(axes.flat, panels):
        for family, points in families.items():
            if not points:
                continue
            style = FAMILY_STYLE[family]
            xs = [r["ms"] for _, r in points]
            ys = [r["psnr"] for _, r in points]
            # "SRC, other" are unrelated settings: points, not a curve.
            ax.plot(xs, ys, linestyle="none" if family == "SRC, other" else "-", linewidth=1.2,
                    markersize=5, label=family, **style)
            if annotate and family in ("TRC", "fixed SRC", "SRC, other"):
                for label, r in points:
                    # fixed SRC above its points, the rest below: fixed SRC n lies
                    # on TRC at step n * 0.5, and their labels would collide.
                    ax.annotate(label, (r["ms"], r["psnr"]), fontsize=6.5,
                                textcoords="offset points",
                                xytext=(-4, 6) if family == "fixed SRC" else (3, -9),
                                color=style["color"])
        if front:
            fx = [r["ms"] for r in front]
            fy = [r["psnr"] for r in front]
            ax.step(fx, fy, where="post", color="black", alpha=0.35, linewidth=4,
                    label="Pareto front", zorder=0)
        ax.set_xscale("log")
        ax.set_xlabel("time per frame (ms, median; log scale)")
        ax.set_ylabel("PSNR against TRC at step 1/16 (dB)")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="lower right")
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def difference_factor(a, b):
    """A power of two that maps the 99.9th percentile of |a - b| (RGB over
    black) to about 1, between 1 and 1024."""
    diff = np.abs(over_black(a) - over_black(b))
    p = float(np.percentile(diff, 99.9))
    if p <= 0.0:
        return 1
    return int(min(1024, max(1, 2 ** math.floor(math.log2(1.0 / p)))))


def images(trc, src, title, labels, path):
    """TRC, SRC and |SRC - TRC| magnified, side by side; returns the factor."""
    factor = difference_factor(src, trc)
    diff = np.clip(np.abs(over_black(src) - over_black(trc)) * factor, 0.0, 1.0)
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.4))
    for ax, picture, label in zip(axes, (over_black(trc), over_black(src), diff),
                                  list(labels) + ["|SRC - TRC| x %d" % factor]):
        ax.imshow(picture, interpolation="nearest")
        ax.set_title(label, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return factor


def ulp_heatmaps(panels, path):
    """Relative error of W(A, n) in ulp: panels [(title, alpha, n, errors,
    saturation)] with errors of shape (len(n), len(alpha)); the colour is
    log10(1 + ulp), saturating where no digit is right."""
    cols = 2
    rows = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(12, 4.6 * rows), squeeze=False)
    for ax, (title, alpha, n, errors, saturation) in zip(axes.flat, panels):
        shown = np.log10(1.0 + np.where(np.isfinite(errors), errors, saturation))
        mesh = ax.pcolormesh(np.log10(alpha.astype(np.float64)), np.log10(n.astype(np.float64)),
                             shown, shading="nearest", cmap="magma",
                             vmin=0.0, vmax=math.log10(1.0 + saturation))
        bar = fig.colorbar(mesh, ax=ax)
        bar.set_label("log10(1 + error in ulp)")
        ax.set_xlabel("log10 A (opacity of one sample)")
        ax.set_ylabel("log10 n (segment length)")
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
