"""Young-Laplace sweep (SPEC V1, second part): dp against 1/R at a fixed spacing.

R = 0.25, 0.3125, 0.375, 0.625 m, L/R = 8, gamma = 0.1 and 0.2 N/m, dx = 0.025 m, each run
for ``--capillary-times`` (default 5) capillary times sqrt(rho R^3 / gamma). The slope of
dp against 1/R must be gamma within 2 %.

    python examples/laplace_sweep.py [--capillary-times 5] [--jobs 1]
"""
import argparse
import json
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from sphehd.runner import run_case

RADII = (0.25, 0.3125, 0.375, 0.625)
GAMMAS = (0.1, 0.2)


def one(args):
    R, gamma, ncap = args
    t_cap = np.sqrt(1000.0 * R**3 / gamma)
    r = run_case("laplace", {"R": R, "gamma": gamma, "L_over_R": 8.0, "dx": 0.025,
                             "t_end": ncap * t_cap}, write=False, quiet=True)
    return R, gamma, r["status"], r["metrics"].get("dp", np.nan), r["wall_s"], r["reason"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--capillary-times", type=float, default=5.0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    tasks = [(R, g, args.capillary_times) for g in GAMMAS for R in RADII]
    with ProcessPoolExecutor(args.jobs) as ex:
        rows = list(ex.map(one, tasks))
    out = {}
    for r in rows:
        if r[2] != "ok":
            print(f"R = {r[0]}, gamma = {r[1]}: run failed: {r[5]}")
    for gamma in GAMMAS:
        sel = [r for r in rows if r[1] == gamma and r[2] == "ok"]
        inv = np.array([1 / r[0] for r in sel])
        dp = np.array([r[3] for r in sel])
        slope, icpt = np.polyfit(inv, dp, 1)
        out[gamma] = {"slope": slope, "intercept": icpt, "slope_rel_error": slope / gamma - 1,
                      "runs": [{"R": r[0], "dp": r[3], "wall_s": r[4]} for r in sel]}
        print(f"gamma = {gamma}: slope {slope:.5f} ({100 * (slope / gamma - 1):+.2f} %), "
              f"intercept {icpt:.4f} Pa; dp: " + ", ".join(f"R={r[0]}: {r[3]:.4f}" for r in sel))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
