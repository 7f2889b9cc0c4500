"""EHD circulation profiles against SPEC V4's 2D Stokes solution, from finished ``sphehd run
ehd_drop`` folders (each has a ``profiles.csv`` of its final state).

    sphehd run ehd_drop --set preset=sd4 --set E0=0.25 --set resolution=80 \\
        --set t_end=1500 --set steady_stop=false --out runs/sd4-E025-80
    python examples/ehd_circulation.py runs/sd4-E025-80 ... --out circulation.png

Left: v_r along the field axis (theta = 0); right: v_theta along theta = 45 degrees; both
scaled by 1/E0^2 against r/a, the four symmetric rays averaged. The Stokes profiles
(dashed) are for an unbounded fluid; the runs have no-slip walls at 4a. A folder from an
older run without ``profiles.csv`` is profiled from its ``final.npz``.
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import sphehd  # noqa: E402
from sphehd.cases import ehd_drop  # noqa: E402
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
    return ehd_drop.circulation_profiles(final["x"], final["v"], c, a, h, U), met


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out", default="ehd_circulation.png")
    args = ap.parse_args(argv)
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(8.0, 3.2))
    for k, rd in enumerate(args.runs):
        pr, met = profiles(rd)
        P = met["params"]
        s = 1.0 / P["E0"] ** 2
        label = f"{P['preset'].upper()} {P['resolution']}, t = {met['sim_time']:.0f} s"
        a0.plot(pr["rho"], s * pr["vr_0"], "-", color=f"C{k}", label=label)
        a1.plot(pr["rho"], s * pr["vt_45"], "-", color=f"C{k}", label=label)
        if k == 0:
            a0.plot(pr["rho"], s * pr["vr_0_stokes"], "k--", lw=1, label="Stokes (SPEC V4)")
            a1.plot(pr["rho"], s * pr["vt_45_stokes"], "k--", lw=1, label="Stokes (SPEC V4)")
        ratio = ehd_drop.circulation_inner_ratio(pr, met["numerics"]["h_over_dx"] * met["dx"],
                                                P["R_drop"])
        print(f"{rd}: u_theta_45 {met['metrics'].get('u_theta_45', np.nan):.5f} "
              f"(Stokes {met['metrics'].get('u_theta_45_theory', np.nan):.5f}), "
              f"circulation_inner_ratio {ratio:.3f}")
    for ax, t in ((a0, "v_r / E0^2 along theta = 0"), (a1, "v_theta / E0^2 along theta = 45 deg")):
        ax.axvline(1.0, color="0.6", lw=0.6)
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_xlabel("r / a")
        ax.set_title(t, fontsize=9)
    a1.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.out, dpi=80)
    print(f"figure: {Path(args.out)}")
    return args.out


if __name__ == "__main__":
    main()
