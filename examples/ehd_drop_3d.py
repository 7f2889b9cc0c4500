"""A leaky-dielectric drop in 3D on an octant of its box, beside its 2D counterpart, and
D(t) against Taylor's (1966) small-deformation value (issue 28's example).

    python examples/ehd_drop_3d.py                      # small: a = 5 dx, about 2 min
    python examples/ehd_drop_3d.py --resolution 80      # a = 10 dx (64k particles), ~15 min
    python examples/ehd_drop_3d.py --runs runs/sd1_3d runs/sd1_2d   # plot finished runs

SD1's materials (S = 0.5, R = 2) with mu = 10 in both phases (creeping flow, as Taylor's
theory assumes) at Ca_E = 0.1 (E0 = 0.577): the drop turns prolate along the field (y)
and its surface flows from the equator to the poles. Left: the 3D drop's interface rows
(the drop's particles next to the bulk) unfolded from the octant, coloured by their
height; middle: the 2D drop's particles at the same resolution; right: D(t) of both
against Taylor's 3D D_T and the 2D theory in the same box (D_2D_box).
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import sphehd  # noqa: E402
from sphehd import diagnostics as dg  # noqa: E402
from sphehd.neighbors import neighbors_of_points  # noqa: E402

PARAMS = {"preset": "sd1", "mu_d": 10.0, "mu_b": 10.0, "E0": float(np.sqrt(1 / 3)),
          "steady_stop": False}


def interface_rows(x, phase, dx):
    """The drop's particles with a bulk particle within 1.2 dx."""
    drop, bulk = x[phase == 1], x[phase == 0]
    ptr, col = neighbors_of_points(drop, bulk, 1.2 * dx)
    return drop[np.diff(ptr) > 0]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--resolution", type=int, default=40,
                    help="particles across the whole box side (a = resolution / 8 dx)")
    ap.add_argument("--t-end", type=float, default=60.0)
    ap.add_argument("--runs", nargs=2, metavar=("RUN_3D", "RUN_2D"),
                    help="finished run folders to plot instead of running")
    ap.add_argument("--runs-dir", default="runs", help="where the two runs go")
    ap.add_argument("--out", default="ehd_drop_3d.png")
    args = ap.parse_args(argv)
    if args.runs:
        r3, r2 = (sphehd.load(r) for r in args.runs)
    else:
        common = dict(PARAMS, resolution=args.resolution, t_end=args.t_end)
        out = Path(args.runs_dir)
        sphehd.run("ehd_drop", out=out / f"ehd_drop_3d-{args.resolution}", dim=3,
                   symmetry="octant", **common)
        sphehd.run("ehd_drop", out=out / f"ehd_drop_2d-{args.resolution}", **common)
        r3 = sphehd.load(out / f"ehd_drop_3d-{args.resolution}")
        r2 = sphehd.load(out / f"ehd_drop_2d-{args.resolution}")
    m3, m2 = r3["metrics"], r2["metrics"]
    p3 = m3["params"]
    L = p3["L_over_R"] * p3["R_drop"]
    dx = L / p3["resolution"]
    c = np.full(3, L / 2)

    fig = plt.figure(figsize=(11, 3.6))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    f3 = r3["final"]
    pts = interface_rows(f3["x"], f3["phase"], dx) - c
    pts = dg.unfold(pts, [(0, 0.0), (1, 0.0), (2, 0.0)])[0]
    front = pts[:, 2] >= 0.0        # the half toward the viewer shows the outline
    ax.scatter(pts[front, 0], pts[front, 2], pts[front, 1], c=pts[front, 1], s=2,
               cmap="coolwarm")
    a = p3["R_drop"]
    ax.set_xlim(-1.3 * a, 1.3 * a)
    ax.set_ylim(-1.3 * a, 1.3 * a)
    ax.set_zlim(-1.3 * a, 1.3 * a)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x")
    ax.set_ylabel("z")
    ax.set_zlabel("y (field)")
    D3 = m3["metrics"]["D"]
    ax.set_title(f"3D, octant, a = {a / dx:.0f} dx: D = {D3:.4f}\n"
                 f"(Taylor {m3['reference']['D_taylor_3d']:.4f})", fontsize=9)

    ax2 = fig.add_subplot(1, 3, 2)
    f2 = r2["final"]
    p2 = m2["params"]
    c2 = np.full(2, p2["L_over_R"] * p2["R_drop"] / 2)
    x2 = f2["x"] - c2
    near = np.all(np.abs(x2) < 1.4 * a, axis=1)
    ax2.scatter(x2[near, 0], x2[near, 1], c=np.where(f2["phase"][near] == 1, "C3", "0.7"),
                s=3)
    th = np.linspace(0, 2 * np.pi, 200)
    ax2.plot(a * np.cos(th), a * np.sin(th), "k--", lw=0.6)
    ax2.set_aspect("equal")
    ax2.set_title(f"2D, the same dx: D = {m2['metrics']['D']:.4f}\n"
                  f"(theory in the box {m2['reference']['D_2D_box']:.4f})", fontsize=9)
    ax2.set_xticks([])
    ax2.set_yticks([])

    ax3 = fig.add_subplot(1, 3, 3)
    s3, s2 = r3["series"], r2["series"]
    ax3.plot(s3["t"], s3["D"], "C0", label="3D (octant)")
    ax3.axhline(m3["reference"]["D_taylor_3d"], color="C0", ls="--", lw=0.9,
                label="Taylor 1966 (3D)")
    ax3.plot(s2["t"], s2["D"], "C3", label="2D")
    ax3.axhline(m2["reference"]["D_2D_box"], color="C3", ls="--", lw=0.9,
                label="2D theory in the box")
    ax3.set_xlabel("t [s]")
    ax3.set_ylabel("D")
    ax3.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(args.out, dpi=80)
    print(f"figure: {Path(args.out)}")


if __name__ == "__main__":
    main()
