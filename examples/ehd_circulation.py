"""EHD circulation profiles against SPEC V4's 2D Stokes solution, from finished ``sphehd run
ehd_drop`` folders (each has a ``profiles.csv`` of its final state).

    sphehd run ehd_drop --set preset=sd4 --set E0=0.25 --set resolution=80 \\
        --set t_end=1500 --set steady_stop=false --out runs/sd4-E025-80
    python examples/ehd_circulation.py runs/sd4-E025-80 ... --out circulation.png

Left: v_r along the field axis (theta = 0); right: v_theta along theta = 45 degrees,
against r/a, the four symmetric rays averaged. ``--scale U`` (default) divides by each
run's Stokes velocity scale U of SPEC V4 (proportional to E0^2, so runs with different
fields, viscosities or drops share one Stokes curve); ``--scale E0`` divides by E0^2 as
SPEC V4 writes it (one Stokes curve per run). The Stokes profiles (dashed) are for an
unbounded fluid; the runs have no-slip walls at L/2 = 4a unless L_over_R is larger. A
folder from an older run without ``profiles.csv`` is profiled from its ``final.npz``.
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import sphehd  # noqa: E402
from sphehd import circulation  # noqa: E402
from sphehd.output import read_series_csv  # noqa: E402


def profiles(rd):
    """(profiles, metrics.json dict) of a run folder."""
    run = sphehd.load(rd)
    met = run["metrics"]
    path = Path(rd) / "profiles.csv"
    if path.exists():
        return read_series_csv(path), met
    final = run["final"]
    a = met["params"]["R_drop"]
    U = -met["reference"]["u_theta_45"]
    c = np.mean(final["x"][final["phase"] == 1], axis=0)
    h = met["numerics"]["h_over_dx"] * met["dx"]
    return circulation.circulation_profiles(final["x"], final["v"], c, a, h, U), met


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out", default="ehd_circulation.png")
    ap.add_argument("--scale", choices=("U", "E0"), default="U")
    args = ap.parse_args(argv)
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(8.6, 3.4))
    for k, rd in enumerate(args.runs):
        pr, met = profiles(rd)
        P = met["params"]
        U = -met["reference"]["u_theta_45"]
        s = 1.0 / U if args.scale == "U" else 1.0 / P["E0"] ** 2
        a_dx = P["R_drop"] / met["dx"]
        label = f"{P['preset'].upper()} E0 {P['E0']:g}, a = {a_dx:.0f} dx, L/a {P['L_over_R']:g}" \
            + (f", mu {P['mu_b']:g}" if P["mu_b"] != 1.0 else "") + f", t {met['sim_time']:.0f} s"
        eg = met["numerics"].get("electric_gradient", "full")
        if eg != "full":
            label += f", grad {eg}"
        a0.plot(pr["rho"], s * pr["vr_0"], "-", color=f"C{k}", label=label)
        a1.plot(pr["rho"], s * pr["vt_45"], "-", color=f"C{k}", label=label)
        if k == 0 or args.scale == "E0":
            st = dict(color="k" if args.scale == "U" else f"C{k}", ls="--", lw=1)
            a0.plot(pr["rho"], s * pr["vr_0_stokes"], **st)
            a1.plot(pr["rho"], s * pr["vt_45_stokes"], **st,
                    label="Stokes, unbounded (SPEC V4)" if k == 0 else None)
        h = met["numerics"]["h_over_dx"] * met["dx"]
        ratio = circulation.circulation_inner_ratio(pr, h, P["R_drop"])
        print(f"{rd}: u_theta_45 {met['metrics'].get('u_theta_45', np.nan):.5f} "
              f"(Stokes {met['metrics'].get('u_theta_45_theory', np.nan):.5f}), "
              f"circulation_inner_ratio {ratio:.3f}")
    unit = "U" if args.scale == "U" else "E0^2"
    for ax, t in ((a0, f"v_r / {unit} along theta = 0"),
                  (a1, f"v_theta / {unit} along theta = 45 deg")):
        ax.axvline(1.0, color="0.6", lw=0.6)
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_xlabel("r / a")
        ax.set_title(t, fontsize=9)
    a1.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(args.out, dpi=80)
    print(f"figure: {Path(args.out)}")
    return args.out


if __name__ == "__main__":
    main()
