"""D / Ca_E against E0 (issue 4: "SD1 and SD4 at E0 = 1, 0.5, 0.25, gamma fixed"), from
finished ``sphehd run ehd_drop`` folders.

    for E in 1 0.5 0.25; do
      sphehd run ehd_drop --set preset=sd1 --set E0=$E --set resolution=80 --out runs/sd1-E$E
    done
    python examples/ehd_dcae.py runs/sd1-E* --out dcae.png

Left: D(t) / D_2D for every run (D_2D of SPEC V3's small-deformation theory, so a run at
any field that agrees with the theory sits at 1). Right: D / Ca_E (the final-period mean,
the ``D`` metric) against E0 with the theory's D_2D / Ca_E as a dashed line per drop and
the same theory in the case's box (``D_2D_box``, :mod:`sphehd.box_theory`: the limit as
E0 -> 0) as a dotted one; runs that share preset, viscosity, resolution and field
gradient are joined. Prints the table of the closing note. The theory is a
small-deformation Stokes result: at E0 = 1 the presets (mu = 1) have Re of 2-25 and Ca_E
of 0.3-0.5, so D / Ca_E may differ there.
"""
import argparse
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import sphehd  # noqa: E402
from sphehd.cases import ehd_drop  # noqa: E402


def group_key(met):
    P, N = met["params"], met["numerics"]
    return (P["preset"].upper(), P["mu_b"], P["resolution"], N.get("electric_gradient", "full"))


def box_limit(met):
    """D_2D_box of a run (computed from its parameters for runs older than the metric)."""
    m = met["metrics"]
    if "D_2D_box" in m:
        return m["D_2D_box"]
    return ehd_drop.reference(ehd_drop.Params(**met["params"]))["D_2D_box"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out", default="ehd_dcae.png")
    args = ap.parse_args(argv)
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(9.0, 3.6))
    groups = defaultdict(list)
    print("| run | preset | mu | resolution | gradient | E0 | Ca_E | D | D/Ca_E | D_2D/Ca_E "
          "| D/D_2D | D_interface/D_2D | D/D_2D_box | D_moments/D_2D_box "
          "| last-period p2p / D | t |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for k, rd in enumerate(sorted(args.runs)):
        run = sphehd.load(rd)
        met, s = run["metrics"], run["series"]
        if not met or not met.get("metrics"):
            print(f"{rd}: no metrics (not finished?), skipped")
            continue
        m, P = met["metrics"], met["params"]
        if not P.get("E0"):
            print(f"{rd}: no metrics or E0 = 0, skipped")
            continue
        key = group_key(met)
        box = box_limit(met)
        groups[key].append((P["E0"], m["D_over_Ca_E"], m["D_2D"] / m["Ca_E"], box / m["Ca_E"]))
        a0.plot(s["t"], s["D"] / m["D_2D"], lw=0.8, label=f"{key[0]} E0 {P['E0']:g} mu {key[1]:g} "
                f"{key[2]} {key[3]}")
        print(f"| {rd} | {key[0]} | {key[1]:g} | {key[2]} | {key[3]} | {P['E0']:g} "
              f"| {m['Ca_E']:.4g} | {m['D']:.5f} | {m['D_over_Ca_E']:.4f} "
              f"| {m['D_2D'] / m['Ca_E']:.4f} | {m['D_over_D2D']:.3f} "
              f"| {m.get('D_interface', np.nan) / m['D_2D']:.3f} "
              f"| {m['D'] / box:.3f} | {m['D_moments'] / box:.3f} "
              f"| {m['D_last_p2p'] / abs(m['D']):.2f} | {met['sim_time']:.0f} |")
    for k, (key, pts) in enumerate(sorted(groups.items())):
        pts.sort()
        E0, r, th, tb = (np.array(c) for c in zip(*pts))
        a1.plot(E0, r, "o-", color=f"C{k}", label=" ".join(str(c) for c in key))
        a1.plot(E0, th, "--", color=f"C{k}", lw=0.8)
        a1.plot(E0, tb, ":", color=f"C{k}", lw=1.0)
    a0.axhline(1.0, color="k", ls="--", lw=0.8)
    a0.set_xlabel("t (s)")
    a0.set_ylabel("D / D_2D")
    a0.legend(fontsize=5)
    a1.set_xlabel("E0 (V/m)")
    a1.set_ylabel("D / Ca_E (dashed: D_2D, dotted: in the box)")
    a1.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
