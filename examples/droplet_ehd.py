"""A drop in an electric field and a temperature gradient (case ``ehd_tc``): the
leaky-dielectric stresses deform it while the Marangoni stresses from the heated top wall
pull it along; or (``--case ehd_drop``) the isothermal SD1-SD5 drops against the Basilisk
reference and 2D small-deformation theory. It prints whether the migration direction and
the shape match what the physics expects.

    python examples/droplet_ehd.py                      # V8 case 1 at 40 x 40 to t = 1 s (1-2 minutes)
    python examples/droplet_ehd.py --tc-case 3 --resolution 60 --t-end 4
    python examples/droplet_ehd.py --case ehd_drop --preset sd4 --resolution 120
    python examples/droplet_ehd.py --variant 2 --out runs/v8-2   # run folder, as sphehd run --out
    python examples/droplet_ehd.py --case ehd_drop --runs runs/sd1-120 --figure sd1.png

Writes the run folder (metrics.json, series.csv, final.npz, run.log, snapshots and the
ParaView collection run.pvd) and a PNG in it (or at ``--figure``). ``--runs`` plots
existing run folders instead of running. From a notebook: ``from examples.droplet_ehd
import main; main(["--resolution", "32"])``.
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import sphehd  # noqa: E402
from sphehd import data, plotting  # noqa: E402
from sphehd.numerics import Numerics  # noqa: E402
from sphehd.runner import run_case  # noqa: E402


def check_line(what, measured, expected, why):
    """One line saying whether a measured outcome matches what the physics expects."""
    verdict = "as expected" if measured == expected else "NOT as expected"
    return f"check: {what}: {measured} ({verdict}: {why} gives {expected})"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--case", default="ehd_tc", choices=["ehd_tc", "ehd_drop"])
    ap.add_argument("--variant", "--tc-case", dest="tc_case", type=int, default=1,
                    choices=[1, 2, 3],
                    help="ehd_tc: thesis case (1 vertical field, 2 horizontal, 3 vertical)")
    ap.add_argument("--preset", default="sd1", choices=["sd1", "sd2", "sd3", "sd4", "sd5"])
    ap.add_argument("--resolution", type=int, default=None,
                    help="particles across the box (default 40 for ehd_tc, 80 for ehd_drop)")
    ap.add_argument("--t-end", type=float, default=None,
                    help="end time in s (default 1 for ehd_tc, 150 for ehd_drop)")
    ap.add_argument("--E0", type=float, default=1.0)
    ap.add_argument("--snapshot-dt", type=float, default=None,
                    help="snapshot interval in s (default: 50 over the run; 0: none)")
    ap.add_argument("--runs", nargs="*", default=None)
    ap.add_argument("--reference", default=None,
                    help="Basilisk D(t) CSV (default: the preset's series in sphehd.data)")
    ap.add_argument("--out", default=None,
                    help="run folder, as for sphehd run (default runs/droplet_ehd-...); a "
                         "path ending in .png is taken as --figure")
    ap.add_argument("--figure", default=None, help="figure file (default RUN/droplet_ehd.png)")
    args = ap.parse_args(argv)
    if args.out and args.out.endswith(".png"):
        args.figure, args.out = args.out, None
    runs = args.runs
    if args.case == "ehd_tc":
        return coupled(args)
    if not runs:
        res = args.resolution or 80
        out = Path(args.out or f"runs/droplet_ehd-{args.preset}-{res}")
        run_case("ehd_drop", {"preset": args.preset, "resolution": res,
                              "t_end": args.t_end or 150.0, "E0": args.E0}, out=out,
                 overwrite=True, snapshot_dt=args.snapshot_dt)
        runs = [out]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.2))
    met0 = sphehd.load(runs[0])["metrics"]
    preset = met0["params"]["preset"]
    ref_path = Path(args.reference) if args.reference else \
        data.path(f"ehd_drop_{preset}_basilisk_64cells")
    if ref_path.exists() and met0["params"]["E0"] == 1.0:
        ref = plotting.read_reference(ref_path)
        a1.plot(ref[:, 0], ref[:, 1], "k-", lw=0.8, label="Basilisk, 64 cells/diameter")
    d2d = met0["reference"]["D_2D"]
    a1.axhline(d2d, color="0.5", ls=":", label=f"D_2D theory = {d2d:.4f}")
    if met0["metrics"]:
        shape = lambda d: "prolate" if d > 0 else "oblate"   # noqa: E731
        print(check_line("shape along the field", shape(met0["metrics"]["D"]), shape(d2d),
                         "the small-deformation theory's D_2D"))
        print(check_line("surface circulation", met0["metrics"]["circulation"],
                         met0["reference"]["circulation"], "the sign of R - S"))
    for rd in runs:
        run = sphehd.load(rd)
        s, met = run["series"], run["metrics"]
        lab = f"sphehd {met['params']['resolution']}"
        c_cap = (met.get("numerics") or {}).get("c_cap", Numerics().c_cap)
        if c_cap != Numerics().c_cap:
            lab += f", C_cap {c_cap:g}"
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
    out = Path(args.figure) if args.figure else Path(runs[-1]) / "droplet_ehd.png"
    fig.savefig(out, dpi=110)
    print(f"figure: {out}")


def coupled(args):
    runs = args.runs
    if not runs:
        res = args.resolution or 40
        out = Path(args.out or f"runs/droplet_ehd-tc{args.tc_case}-{res}")
        run_case("ehd_tc", {"variant": args.tc_case, "resolution": res,
                            "t_end": args.t_end or 1.0}, out=out, overwrite=True,
                 snapshot_dt=args.snapshot_dt)
        runs = [out]
    run = sphehd.load(runs[-1])
    s, met, final = run["series"], run["metrics"], run["final"]
    if met["metrics"]:
        print(check_line("migration", met["metrics"]["direction"],
                         met["reference"]["expected_direction"],
                         "thermocapillary migration (gamma falls with T)"))
        print(check_line("shape along the field", met["metrics"]["shape"],
                         met["reference"]["expected_shape"],
                         "the small-deformation theory's sign of D"))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.2))
    a1.plot(s["t"], s["D_field"], label="D along the field")
    R = met["params"]["R_drop"]
    L = met["params"]["L"]
    a1.plot(s["t"], (s["centroid_y"] - L / 2) / R, label="centroid rise / R (hot wall up)")
    a1.set_xlabel("t [s]")
    a1.legend(fontsize=8)
    a1.set_title(f"V8 case {met['params']['case']}: status {met['status']}")
    plotting.plot_particles(a2, final, "T", cmap="coolwarm")
    c = np.mean(final["x"][final["phase"] == 1], axis=0)
    win = (np.maximum(c - 2.5 * R, 0.0), np.minimum(c + 2.5 * R, L))
    plotting.plot_streamlines(a2, final, window=win, density=0.8)
    plotting.plot_interface(a2, final, window=win, colors="k", linewidths=1.5)
    a2.set_xlim(win[0][0], win[1][0])
    a2.set_ylim(win[0][1], win[1][1])
    a2.set_title(f"T [K], interface and streamlines at t = {final['time']:.2f} s")
    fig.tight_layout()
    out = Path(args.figure) if args.figure else Path(runs[-1]) / "droplet_ehd.png"
    fig.savefig(out, dpi=110)
    print(f"figure: {out}")


if __name__ == "__main__":
    main()
