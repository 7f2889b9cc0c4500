"""The three problem files of ``examples/problems/`` run and drawn side by side: two drops
that merge in a field, a drop in simple shear, a chain of rising bubbles.

    python examples/user_problems.py                   # default sizes, about 5 min
    python examples/user_problems.py --small           # small sizes, seconds
    python examples/user_problems.py --runs runs/two runs/shear runs/chain   # finished runs

Top: each problem's particles (drop phase red) at the time its panel names (the shear
drop's tilt in its title). Bottom: the gap between the two drops and their count against
time; the shear drop's D against the 2D small-deformation theory D = Ca; each bubble's
rise velocity against Hysing et al.'s single-bubble maximum.
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import sphehd  # noqa: E402

PROBLEMS = Path(__file__).resolve().parent / "problems"
NAMES = ("two_drops", "drop_in_shear", "bubble_chain")
SMALL = {"two_drops": {"resolution": 16, "t_end": 2.0},
         "drop_in_shear": {"resolution": 32, "t_end": 2.0},
         "bubble_chain": {"resolution": 16, "t_end": 0.5}}


def _snapshot_before(run, t):
    """The last snapshot at or before time ``t`` (the final state if ``t`` is None)."""
    if t is None or not np.isfinite(t):
        return run["final"]
    snaps = [s for s in run["snapshots"] if s["time"] <= t + 1e-12]
    return snaps[-1] if snaps else run["final"]


def _particles(ax, snap, title):
    x, ph = snap["x"], snap["phase"]
    ax.scatter(x[:, 0], x[:, 1], c=np.where(ph == 1, "C3", "0.8"),
               s=min(4.0, 8000.0 / len(x)), lw=0)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=9)


def _merge_time(series):
    n = series["drop_count"]
    fewer = np.flatnonzero(n < n[0])
    return float(series["t"][fewer[0]]) if fewer.size else np.nan


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--small", action="store_true", help="small sizes (the tests' runs)")
    ap.add_argument("--runs", nargs=3, metavar=NAMES, help="finished run folders to plot")
    ap.add_argument("--runs-dir", default="runs", help="where the three runs go")
    ap.add_argument("--out", default="user_problems.png")
    args = ap.parse_args(argv)
    if args.runs:
        dirs = [Path(r) for r in args.runs]
    else:
        dirs = [Path(args.runs_dir) / n for n in NAMES]
        for name, d in zip(NAMES, dirs):
            sphehd.run(str(PROBLEMS / f"{name}.py"), out=d,
                       **(SMALL[name] if args.small else {}))
    two, shear, chain = (sphehd.load(d) for d in dirs)

    fig, axs = plt.subplots(2, 3, figsize=(11, 6.4),
                            gridspec_kw={"height_ratios": [1.3, 1.0]})
    # two drops: the last snapshot before they touch, then gap and count against time
    s = two["series"]
    tm = _merge_time(s)
    snap = _snapshot_before(two, tm)
    E0 = two["metrics"]["params"]["E0"]
    _particles(axs[0, 0], snap, f"two drops, E0 = {E0:g}: t = {snap['time']:.1f} s\n"
               f"(merged at t = {tm:.1f} s)")
    ax = axs[1, 0]
    ax.plot(s["t"], s["gap"], "C0")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("gap between the drops [a]", color="C0")
    ax2 = ax.twinx()
    ax2.step(s["t"], s["drop_count"], "C3", where="post")
    ax2.set_ylabel("drop count", color="C3")
    ax2.set_ylim(0.5, 2.5)
    ax2.set_yticks([1, 2])

    # drop in shear: the final shape, D and the tilt against time
    s = shear["series"]
    Ca = shear["metrics"]["params"]["Ca"]
    m = shear["metrics"]["metrics"]
    _particles(axs[0, 1], shear["final"], f"drop in shear, Ca = {Ca:g}: D = {m['D']:.4f}, "
               f"tilt {m['tilt_deg']:.0f} deg\n(theory D = Ca, 45 deg as Ca -> 0)")
    ax = axs[1, 1]
    ax.plot(s["t"], s["D"], "C0", label="D")
    ax.axhline(Ca, color="k", ls="--", lw=0.8, label="D = Ca (2D theory)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("D")
    ax.set_ylim(0, 1.5 * Ca)
    ax.legend(fontsize=7, loc="lower right")

    # bubble chain: just before the first merge, heights and rise velocities
    s = chain["series"]
    tm = _merge_time(s)
    snap = _snapshot_before(chain, tm)
    n = chain["metrics"]["params"]["n_bubbles"]
    _particles(axs[0, 2], snap, f"{n} bubbles (Hysing TC1 fluids): t = {snap['time']:.2f} s"
               f"\n(merged at t = {tm:.2f} s)")
    ax = axs[1, 2]
    for k in range(1, n + 1):
        ax.plot(s["t"], s[f"drop{k}_vy"], f"C{k - 1}", label=f"bubble {k} (from the top)")
    ax.axhline(0.2417, color="k", ls="--", lw=0.8, label="one bubble's max (Hysing 2009)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("rise velocity")
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(args.out, dpi=72)
    print(f"figure: {Path(args.out)}")


if __name__ == "__main__":
    main()
