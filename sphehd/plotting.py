"""Plots of particle snapshots and series (matplotlib), for notebooks and scripts.

A *snapshot* is a dict of particle arrays (``x``, ``v``, ``p``, ``phase``, ``vol``, fields
such as ``phi``, ``E``, ``q``), as returned in ``sphehd.load(run_dir)["snapshots"]`` and
``["final"]``, or made from a live model with :func:`from_model`. Grid fields are Shepard
interpolations with the Wendland kernel at h = 1.5 dx (dx from the particle volumes).

    run = sphehd.load("runs/ehd_drop-...")
    fig, ax = plt.subplots()
    plot_particles(ax, run["final"], "p")
    plot_interface(ax, run["final"])
    plot_streamlines(ax, run["final"])
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .diagnostics import shepard_at
from .output import load, snapshot_arrays


def from_model(model) -> dict:
    snap = dict(snapshot_arrays(model))
    snap["time"] = model.time
    return snap


def spacing_of(snap) -> float:
    x = np.asarray(snap["x"])
    return float(np.sqrt(np.median(snap["vol"]))) if "vol" in snap and np.all(
        np.asarray(snap["vol"]) > 0) else float(np.sqrt(np.ptp(x[:, 0]) * np.ptp(x[:, 1])
                                                      / len(x)))


def grid_field(snap, values, spacing=None, window=None, h_over_dx=1.5):
    """Shepard interpolation of per-particle ``values`` (n,) or (n, k) to a grid;
    returns (xs, ys, G) with G of shape (ny, nx[, k])."""
    x = np.asarray(snap["x"])
    dx = spacing_of(snap)
    h = h_over_dx * dx
    spacing = spacing or dx / 2
    lo, hi = (x.min(axis=0) - 0.5 * dx, x.max(axis=0) + 0.5 * dx) if window is None \
        else (np.asarray(window[0], float), np.asarray(window[1], float))
    xs = np.arange(lo[0] + spacing / 2, hi[0], spacing)
    ys = np.arange(lo[1] + spacing / 2, hi[1], spacing)
    X, Y = np.meshgrid(xs, ys)
    pts = np.stack([X.ravel(), Y.ravel()], axis=1)
    vals = np.asarray(values, float)
    out = shepard_at(x, vals, pts, h)
    return xs, ys, out.reshape(X.shape + vals.shape[1:])


def plot_particles(ax, snap, field="p", component=None, s=None, cmap="viridis",
                   colorbar=True, **kw):
    """Scatter of the particles coloured by ``field`` (a vector field by its magnitude,
    or by ``component``)."""
    x = np.asarray(snap["x"])
    val = np.asarray(snap[field])
    if val.ndim == 2:
        val = val[:, component] if component is not None else np.linalg.norm(val, axis=1)
    if s is None:
        s = max(0.2, 2e4 / len(x))
    sc = ax.scatter(x[:, 0], x[:, 1], c=val, s=s, cmap=cmap, linewidths=0, **kw)
    ax.set_aspect("equal")
    if colorbar:
        ax.figure.colorbar(sc, ax=ax, label=field if component is None else
                           f"{field}[{component}]")
    return sc


def plot_interface(ax, snap, level=0.5, window=None, **kw):
    """The C = ``level`` contour of the interpolated colour (drop = phase 1)."""
    c = (np.asarray(snap["phase"]) == 1).astype(float)
    xs, ys, C = grid_field(snap, c, window=window)
    kw.setdefault("colors", "k")
    kw.setdefault("linewidths", 1.0)
    return ax.contour(xs, ys, C, levels=[level], **kw)


def plot_contours(axes, contours: dict, box=None, label="t* = {t:g}", **kw):
    """Interface lines by time (``contours.npz`` of ``bubble_breakup``, read with
    :func:`sphehd.output.read_contours`), one panel per time on ``axes`` (a sequence);
    ``box`` = ((x0, y0), (x1, y1)) draws the walls."""
    kw.setdefault("color", "k")
    kw.setdefault("lw", 0.9)
    times = sorted(contours)
    for ax, t in zip(axes, times):
        for line in contours[t]:
            closed = np.vstack([line, line[:1]])
            ax.plot(closed[:, 0], closed[:, 1], **kw)
        ax.set_aspect("equal")
        ax.set_title(label.format(t=t), fontsize=9)
        if box is not None:
            (x0, y0), (x1, y1) = box
            ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="0.5", lw=0.8)
            ax.set_axis_off()          # the walls are the frame
        else:
            ax.set_xticks([])
            ax.set_yticks([])
    return times


def plot_streamlines(ax, snap, window=None, density=1.2, spacing=None, **kw):
    """Streamlines of the interpolated velocity (matplotlib ``streamplot``)."""
    xs, ys, V = grid_field(snap, snap["v"], window=window,
                           spacing=spacing or 2 * spacing_of(snap))
    V = np.nan_to_num(V)
    kw.setdefault("color", "0.35")
    kw.setdefault("linewidth", 0.6)
    kw.setdefault("arrowsize", 0.6)
    return ax.streamplot(xs, ys, V[..., 0], V[..., 1], density=density, **kw)


def plot_series(ax, series, y, x="t", reference=None, ref_label="reference", label=None,
                **kw):
    """A column of a run's series against ``x``; ``reference`` an (m, 2) array to overlay."""
    line = ax.plot(series[x], series[y], label=label or y, **kw)
    if reference is not None:
        ref = np.asarray(reference)
        ax.plot(ref[:, 0], ref[:, 1], "k--", lw=0.8, label=ref_label)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    return line


def read_reference(path) -> np.ndarray:
    """A reference CSV of shared/reference (first line a comment)."""
    return np.genfromtxt(path, delimiter=",", comments="#")


def animate(run_dir, out=None, field="p", fps=10, interface=True, dpi=90):
    """Animation of a run's snapshots (GIF with Pillow, or MP4 when ffmpeg exists; the
    format follows the suffix of ``out``, default ``RUN_DIR/animation.gif``)."""
    import matplotlib.pyplot as plt
    from matplotlib import animation

    run = load(run_dir)
    snaps = run["snapshots"]
    if not snaps:
        raise ValueError(f"{run_dir}: no snapshots (run with --snapshot-every N or "
                         "--snapshot-dt T)")
    out = Path(out) if out else Path(run_dir) / "animation.gif"
    vals = np.concatenate([np.ravel(np.linalg.norm(s[field], axis=1) if np.ndim(s[field]) == 2
                                    else s[field]) for s in snaps])
    vmin, vmax = np.nanpercentile(vals, [1, 99])
    fig, ax = plt.subplots(figsize=(5, 5))

    def draw(k):
        ax.clear()
        plot_particles(ax, snaps[k], field, colorbar=False, vmin=vmin, vmax=vmax)
        if interface and np.any(snaps[k]["phase"] == 1):
            plot_interface(ax, snaps[k])
        ax.set_title(f"{field}, t = {snaps[k]['time']:.4g} s")
        return []

    anim = animation.FuncAnimation(fig, draw, frames=len(snaps), blit=False)
    writer = animation.PillowWriter(fps=fps) if out.suffix.lower() == ".gif" \
        else animation.FFMpegWriter(fps=fps)
    tmp = out.with_name(out.stem + ".part" + out.suffix)
    anim.save(str(tmp), writer=writer, dpi=dpi)
    plt.close(fig)
    tmp.replace(out)
    return out
