"""Lid-driven cavity at Re = 100 against Ghia, Ghia & Shin (1982).

    python examples/lid_cavity.py                  # resolution 40, about a minute
    python examples/lid_cavity.py --resolution 100 # the validation size

Writes the run folder (metrics.json, series.csv) and a plot of the centre-line velocity
beside Ghia's points, and prints each metric beside its reference and tolerance.
"""
import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sphehd.cases import lid_cavity  # noqa: E402
from sphehd.params import resolve  # noqa: E402
from sphehd.runner import prepare_out  # noqa: E402
from sphehd.output import write_json, write_series_csv  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--resolution", type=int, default=40)
    ap.add_argument("--out", default="runs/lid_cavity-example")
    args = ap.parse_args()
    p = resolve(lid_cavity.Params, {"resolution": args.resolution})
    out = prepare_out("lid_cavity", args.out, overwrite=True)
    print(f"lid-driven cavity, Re = {p.U * p.L / p.nu:g}, {p.resolution}^2 particles ...")
    sim = lid_cavity.build(p)
    sim.run()
    m = lid_cavity.measure(sim)
    y = np.linspace(0.01, 0.99, 99)
    u = lid_cavity.centreline_u(sim.model, y)
    write_series_csv(out / "series.csv", sim.series)
    write_json(out / "metrics.json", {"case": "lid_cavity", "params": vars(p) | {}, **m,
                                      "steps": sim.model.step_count, "wall_s": sim.wall_s})
    fig, ax = plt.subplots(figsize=(4, 4))
    ax.plot(u, y, label=f"sphehd, {p.resolution}$^2$")
    ax.plot(lid_cavity.GHIA_U, lid_cavity.GHIA_Y, "ko", mfc="none", label="Ghia et al. 1982")
    ax.set_xlabel("u / U")
    ax.set_ylabel("y / L")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "centreline.png", dpi=100)
    tol = lid_cavity.TOLERANCES[0]
    print(f"max |u - u_Ghia| / U = {m['max_dev_ghia']:.4f} (bound {tol.bound} at {tol.at_text()}); "
          f"steady: {m['steady']} at t = {sim.model.time:.2f} s; "
          f"{sim.model.step_count} steps in {sim.wall_s:.1f} s")
    print(f"outputs in {out}")


if __name__ == "__main__":
    main()
