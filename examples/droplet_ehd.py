"""A leaky-dielectric drop in a uniform electric field (SPEC V3): deformation D(t) against
the Basilisk reference and 2D small-deformation theory, and the final shape with streamlines.

    python examples/droplet_ehd.py                      # SD1, resolution 80 (about 2 minutes)
    python examples/droplet_ehd.py --preset sd4 --resolution 120
    python examples/droplet_ehd.py --runs runs/sd1-120 runs/sd1-240 --out sd1.png

Writes the run folder (metrics.json, series.csv, final.npz, run.log; snapshots and
ParaView files with --snapshot-dt) and a PNG. ``--runs`` plots existing run folders of
``sphehd run ehd_drop`` instead of running.
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import sphehd  # noqa: E402
from sphehd import plotting  # noqa: E402
from sphehd.runner import run_case  # noqa: E402

REF = Path(__file__).resolve().parents[2] / "shared" / "reference"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="sd1", choices=["sd1", "sd2", "sd3", "sd4", "sd5"])
    ap.add_argument("--resolution", type=int, default=80)
    ap.add_argument("--t-end", type=float, default=150.0)
    ap.add_argument("--E0", type=float, default=1.0)
    ap.add_argument("--snapshot-dt", type=float, default=0.0)
    ap.add_argument("--runs", nargs="*", default=None)
    ap.add_argument("--reference", default=None,
                    help="Basilisk D(t) CSV (default: shared/reference for the preset)")
    ap.add_argument("--out", default=None, help="figure file (default RUN/droplet_ehd.png)")
    args = ap.parse_args()
    runs = args.runs
    if not runs:
        out = Path("runs") / f"droplet_ehd-{args.preset}-{args.resolution}"
        run_case("ehd_drop", {"preset": args.preset, "resolution": args.resolution,
                              "t_end": args.t_end, "E0": args.E0}, out=out, overwrite=True,
                 snapshot_dt=args.snapshot_dt)
        runs = [out]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.2))
    met0 = sphehd.load(runs[0])["metrics"]
    preset = met0["params"]["preset"]
    ref_path = Path(args.reference) if args.reference else \
        REF / f"ehd_drop_{preset}_basilisk_64cells.csv"
    if ref_path.exists() and met0["params"]["E0"] == 1.0:
        ref = plotting.read_reference(ref_path)
        a1.plot(ref[:, 0], ref[:, 1], "k-", lw=0.8, label="Basilisk, 64 cells/diameter")
    d2d = met0["reference"]["D_2D"]
    a1.axhline(d2d, color="0.5", ls=":", label=f"D_2D theory = {d2d:.4f}")
    for rd in runs:
        run = sphehd.load(rd)
        s, met = run["series"], run["metrics"]
        lab = f"sphehd {met['params']['resolution']}"
        if met["status"] != "ok":
            lab += " (failed)"
        elif met["metrics"]:
            lab += f": D = {met['metrics']['D']:.4f}" + ("" if met["steady"] else ", not steady")
        a1.plot(s["t"], s["D"], label=lab)
    a1.set_xlabel("t [s]")
    a1.set_ylabel("D = (A - B)/(A + B)")
    a1.set_title(f"{preset.upper()}, E0 = {met0['params']['E0']:g} V/m")
    a1.legend(fontsize=8)
    final = sphehd.load(runs[-1])["final"]
    a = met0["params"]["R_drop"]
    c = np.mean(final["x"][final["phase"] == 1], axis=0)
    win = (c - 2 * a, c + 2 * a)
    plotting.plot_streamlines(a2, final, window=win)
    plotting.plot_interface(a2, final, window=win, colors="C3", linewidths=1.5)
    a2.set_xlim(win[0][0], win[1][0])
    a2.set_ylim(win[0][1], win[1][1])
    a2.set_aspect("equal")
    a2.set_title(f"t = {final['time']:.0f} s (field vertical)")
    fig.tight_layout()
    out = Path(args.out) if args.out else Path(runs[-1]) / "droplet_ehd.png"
    fig.savefig(out, dpi=110)
    print(f"figure: {out}")


if __name__ == "__main__":
    main()
