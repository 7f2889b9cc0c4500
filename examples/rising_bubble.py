"""Hysing et al. (2009) rising bubble, test case 1: rise velocity and circularity vs time.

    python examples/rising_bubble.py                       # runs resolution 40 (a few minutes)
    python examples/rising_bubble.py --resolution 80
    python examples/rising_bubble.py --runs runs/h40 runs/h80 --out docs/figures/hysing_tc1.png

With ``--runs`` it plots existing run folders (``sphehd run hysing --out DIR``) instead of
running. The benchmark values (TP2D / FreeLIFE / MooNMD) are marked; a Basilisk series is
drawn from the shipped series ``sphehd.data`` (or ``--reference FILE``).
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import sphehd  # noqa: E402
from sphehd import data  # noqa: E402
from sphehd.cases.hysing import smooth  # noqa: E402
from sphehd.numerics import non_default  # noqa: E402
from sphehd.runner import run_case  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--resolution", type=int, default=40)
    ap.add_argument("--runs", nargs="*", default=None)
    ap.add_argument("--reference", default=None,
                    help="Basilisk CSV (default: sphehd.data's hysing_tc1_basilisk_h128)")
    ap.add_argument("--out", default="hysing_tc1.png")
    args = ap.parse_args()
    runs = args.runs
    if not runs:
        out = f"runs/hysing-{args.resolution}"
        run_case("hysing", {"resolution": args.resolution}, out=out, overwrite=True)
        runs = [out]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.4))
    ref_path = Path(args.reference) if args.reference else \
        data.path("hysing_tc1_basilisk_h128")
    if ref_path.exists():
        ref = np.genfromtxt(ref_path, delimiter=",", comments="#")
        a1.plot(ref[:, 0], ref[:, 2], "k-", lw=0.8, label="Basilisk h = 1/128")
        a2.plot(ref[:, 0], smooth(ref[:, 0], ref[:, 3]), "k-", lw=0.8)
    for rd in runs:
        run = sphehd.load(rd)
        s = run["series"]
        met = run["metrics"]
        res = met["params"]["resolution"]
        changed = [f"{k}={v}" for k, v in non_default(met["numerics"]).items()]
        label = f"sphehd {res}" + (f" ({', '.join(changed)})" if changed else "")
        if met["status"] != "ok":
            label += f", failed at t = {met['sim_time']:.2f}"
        a1.plot(s["t"], s["rise_velocity"], label=label)
        a2.plot(s["t"], smooth(s["t"], s["circularity"]))
    a1.plot([0.92], [0.2417], "rx", ms=8, label="benchmark max")
    a2.plot([1.90], [0.9013], "rx", ms=8)
    a1.set_xlabel("t")
    a1.set_ylabel("rise velocity")
    a2.set_xlabel("t")
    a2.set_ylabel("circularity (0.05 window)")
    a1.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=90)
    print(f"figure in {args.out}")


if __name__ == "__main__":
    main()
