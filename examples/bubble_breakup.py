"""Bubble break-up at density ratio 1000 (thesis Fig. 5 / SPEC V2): interface shapes.

    python examples/bubble_breakup.py                          # runs resolution 60 (~2 min)
    python examples/bubble_breakup.py --resolution 120         # 120 x 200 (~11 min, 1 thread)
    python examples/bubble_breakup.py --run runs/bb120 --out docs/figures/bubble_breakup_120.png

With ``--run`` it plots an existing run folder (``sphehd run bubble_breakup --out DIR``,
which writes ``contours.npz``) instead of running. One panel per t* = 3.2 ... 5.6, with the
bubble's fragment count over time below.
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from sphehd.cases.bubble_breakup import R  # noqa: E402
from sphehd.output import read_contours, read_series_csv  # noqa: E402
from sphehd.plotting import plot_contours  # noqa: E402
from sphehd.runner import run_case  # noqa: E402


def figure(run_dir, out):
    run_dir = Path(run_dir)
    contours = read_contours(run_dir / "contours.npz")
    series = read_series_csv(run_dir / "series.csv")
    n = max(len(contours), 1)
    fig = plt.figure(figsize=(1.35 * n + 0.5, 4.6))
    gs = fig.add_gridspec(2, n, height_ratios=[3, 1.1])
    axes = [fig.add_subplot(gs[0, k]) for k in range(n)]
    plot_contours(axes, contours, box=((0.0, 0.0), (6 * R, 10 * R)))   # the case's box
    ax = fig.add_subplot(gs[1, :])
    ax.step(series["t_star"], series["fragments"], where="post", color="k", lw=0.9)
    ax.set_xlabel("t*")
    ax.set_ylabel("fragments")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--resolution", type=int, default=60)
    ap.add_argument("--t-end-star", type=float, default=6.0)
    ap.add_argument("--run", default=None, help="plot this run folder instead of running")
    ap.add_argument("--out", default=None, help="PNG path (default: RUN/bubble_breakup.png)")
    args = ap.parse_args(argv)
    if args.run is None:
        run_dir = Path("runs") / f"bubble_breakup-{args.resolution}"
        res = run_case("bubble_breakup", {"resolution": args.resolution,
                                          "t_end_star": args.t_end_star},
                       out=run_dir, overwrite=True)
        if res["status"] != "ok":
            raise SystemExit(f"run failed: {res['reason']}")
    else:
        run_dir = Path(args.run)
    out = args.out or str(run_dir / "bubble_breakup.png")
    print(f"figure: {figure(run_dir, out)}")


if __name__ == "__main__":
    main()
