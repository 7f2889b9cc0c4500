"""Thermocapillary migration (Ma & Bothe 2011 setup): U/U_r against t/t_r beside the Basilisk reference.

    python examples/thermocapillary.py                        # resolution 48 (a few minutes)
    python examples/thermocapillary.py --runs runs/tc-48 runs/tc-64 --out tc.png
"""
import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import sphehd  # noqa: E402
from sphehd import data  # noqa: E402
from sphehd.runner import run_case  # noqa: E402



def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--resolution", type=int, default=48)
    ap.add_argument("--runs", nargs="*", default=None)
    ap.add_argument("--out", default="tc_migration.png")
    args = ap.parse_args()
    runs = args.runs
    if not runs:
        out = f"runs/tc_migration-{args.resolution}"
        run_case("tc_migration", {"resolution": args.resolution}, out=out, overwrite=True)
        runs = [out]
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    r = data.load("tc_migration_box4a_basilisk_ah64")
    ax.plot(r[:, 0], r[:, 1], "k-", lw=0.8, label="Basilisk, a/h = 64")
    for rd in runs:
        run = sphehd.load(rd)
        s, met = run["series"], run["metrics"]
        res = met["params"]["resolution"]
        a_dx = res / met["params"]["box_over_a"]
        lab = f"sphehd a/dx = {a_dx:g}"
        if met["metrics"]:
            lab += f": plateau {met['metrics']['U_plateau']:.4f}"
        ax.plot(s["t_over_tr"], s["U_over_Ur"], label=lab)
    ax.axvspan(0.9, 1.9, color="0.9", zorder=0)
    ax.set_xlabel("t / t_r")
    ax.set_ylabel("U / U_r")
    ax.set_xlim(0, 2)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print(f"figure: {args.out}")


if __name__ == "__main__":
    main()
