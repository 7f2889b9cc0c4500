"""Steady shapes of the SD1-SD5 drops with streamlines (like Table 4 of Almasi 2022), from
finished ``sphehd run ehd_drop`` folders.

    python examples/ehd_shapes.py runs/sd1-120 runs/sd2-120 ... --out docs/figures/ehd_shapes.png

Each panel: the C = 0.5 interface (red), the initial circle (dashed), streamlines of the
final velocity, and D against the Basilisk reference (D_before_drift for a drop that
drifted sideways; the panel still shows its final state).
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import sphehd  # noqa: E402
from sphehd import plotting  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out", default="ehd_shapes.png")
    args = ap.parse_args()
    fig, axes = plt.subplots(1, len(args.runs), figsize=(2.6 * len(args.runs), 3.0),
                             squeeze=False)
    for ax, rd in zip(axes[0], args.runs):
        run = sphehd.load(rd)
        met, final = run["metrics"], run["final"]
        a = met["params"]["R_drop"]
        c = np.mean(final["x"][final["phase"] == 1], axis=0)      # follows a drifting drop
        win = (c - 1.6 * a, c + 1.6 * a)
        plotting.plot_streamlines(ax, final, window=win, density=0.9)
        plotting.plot_interface(ax, final, window=win, colors="C3", linewidths=1.6)
        th = np.linspace(0, 2 * np.pi, 200)
        ax.plot(c[0] + a * np.cos(th), c[1] + a * np.sin(th), "k--", lw=0.5)
        ax.set_xlim(win[0][0], win[1][0])
        ax.set_ylim(win[0][1], win[1][1])
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        m = met["metrics"] or {}
        ref = met["reference"].get("D_basilisk")
        drifted = np.isfinite(m.get("t_drift", np.nan))
        # a drop that drifted to a wall (R < S, SPEC V3) is measured before the drift
        key, label = ("D_before_drift", "D before drift") if drifted else ("D", "D")
        title = f"{met['params']['preset'].upper()} ({met['params']['resolution']})  " \
            f"{label} = {m.get(key, float('nan')):.3f}" \
            if met["status"] == "ok" else \
            f"{met['params']['preset'].upper()} failed at t = {met['sim_time']:.0f} s"
        if ref:
            title += f"\n(Basilisk {ref:.3f})"
        ax.set_title(title, fontsize=9)
    fig.suptitle("field vertical; resolution in brackets", fontsize=9)
    fig.tight_layout()
    fig.savefig(args.out, dpi=75)
    print(f"figure: {Path(args.out)}")


if __name__ == "__main__":
    main()
