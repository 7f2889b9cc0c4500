"""Interfaces of the coupled EHD-thermocapillary drops over time (like Fig. 9 of Almasi et
al., Energies 2022): one row per ``sphehd run ehd_tc`` folder, one column per time.

    sphehd run ehd_tc --set case=1 --set resolution=120 --snapshot-dt 1 --out runs/v8-1-120
    (the same for case=2 and case=3)
    python examples/ehd_tc_figure.py runs/v8-1-120 runs/v8-2-120 runs/v8-3-120 \\
        --out docs/figures/ehd_tc_120.png

Each panel, centred on the drop: the C = 0.5 interface (red) over the temperature of the
particles, the initial circle (dashed), the time and D along the field (second moments, SPEC 7). The snapshot
nearest each requested time is used; a time the run did not reach is left blank.
"""
import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import sphehd  # noqa: E402
from sphehd import plotting  # noqa: E402


def nearest(snaps, t, tol):
    """The snapshot whose time is nearest t, or None if none lies within tol."""
    if not snaps:
        return None
    times = np.array([s["time"] for s in snaps])
    k = int(np.argmin(np.abs(times - t)))
    return snaps[k] if abs(times[k] - t) <= tol else None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--times", type=float, nargs="+", default=[0.0, 1.0, 2.0, 3.0, 4.0])
    ap.add_argument("--out", default="ehd_tc.png")
    args = ap.parse_args(argv)
    nrow, ncol = len(args.runs), len(args.times)
    fig, axes = plt.subplots(nrow, ncol, figsize=(1.9 * ncol, 2.0 * nrow), squeeze=False)
    sc = None
    for row, rd in zip(axes, args.runs):
        run = sphehd.load(rd)
        met = run["metrics"]
        if met is None:        # still running: parameters from params.json
            met = {"params": json.loads((Path(rd) / "params.json").read_text()),
                   "status": "running"}
        prm = met["params"]
        a, L = prm["R_drop"], prm["L"]
        snaps = list(run["snapshots"])
        if run["final"] is not None:
            snaps.append(run["final"])
        s = run["series"]
        for ax, t in zip(row, args.times):
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_aspect("equal")
            snap = nearest(snaps, t, tol=0.05)
            if snap is None:
                ax.set_title(f"t = {t:g} s: not reached", fontsize=7)
                continue
            c0 = np.array([L / 2, L / 2])
            xs = np.asarray(snap["x"])
            c = np.mean(xs[np.asarray(snap["phase"]) == 1], axis=0)   # follow the drop
            win = (c - 2.2 * a, c + 2.2 * a)
            near = np.all(np.abs(xs - c) < 2.3 * a, axis=1)
            sub = {"x": xs[near], "T": np.asarray(snap["T"])[near]}
            sc = plotting.plot_particles(ax, sub, "T", cmap="coolwarm", s=3, colorbar=False,
                                         vmin=prm["T_bottom"], vmax=prm["T_top"])
            plotting.plot_interface(ax, snap, window=win, colors="C3", linewidths=1.2)
            th = np.linspace(0, 2 * np.pi, 200)
            ax.plot(c0[0] + a * np.cos(th), c0[1] + a * np.sin(th), "k--", lw=0.4)
            ax.set_xlim(win[0][0], win[1][0])
            ax.set_ylim(win[0][1], win[1][1])
            D = np.interp(snap["time"], s["t"], s["D_field"]) if "D_field" in s else np.nan
            ax.set_title(f"t = {snap['time']:.2f} s, D = {D:+.3f}", fontsize=7)
        status = met["status"]
        if str(met.get("reason", "")).startswith("interrupted"):
            status = f"stopped at t = {met.get('sim_time', float('nan')):.2f} s"
        row[0].set_ylabel(f"case {prm['case']}\n({status})", fontsize=8)
    if sc is not None:         # at least one panel was drawn
        fig.colorbar(sc, ax=axes, shrink=0.6, label="T (K)")
    fig.suptitle(f"ehd_tc (V8), resolution {prm['resolution']}; hot wall on top", fontsize=9)
    fig.savefig(args.out, dpi=70)
    print(f"figure: {Path(args.out)}")
    return args.out


if __name__ == "__main__":
    main()
