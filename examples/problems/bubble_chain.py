"""A chain of bubbles rising in line in a liquid column (2D), with the fluids of Hysing
et al.'s (2009) test case 1 (rho 1000 / 100, mu 10 / 1, gamma 24.5, g = 0.98: Re = 35,
Eo = 10).

The lowest bubble sits where Hysing's does, r = 0.25 at (0.5, 0.5) in a column of width
1 with free-slip sides and no-slip top and bottom; the others sit above it, ``spacing``
diameters apart, and the column is as much taller than Hysing's (height 2) as the chain
is long, rounded up to whole spacings. Each bubble rises in the wake of the one above
it, and a trailing bubble that drafts behind its leader catches up with it. With
``n_bubbles = 1`` the problem is Hysing's test case 1, and its rise velocity maximum is
judged against the benchmark's 0.2417 (1.5 %, at h = 1/80 as SPEC states it). Each bubble's centroid and velocity (the
highest first) and the bubble count go to series.csv every 0.02 s.

    sphehd run examples/problems/bubble_chain.py --set n_bubbles=3 --out runs/chain
"""
from dataclasses import dataclass

import numpy as np

from sphehd import problem as pb
from sphehd.cases._common import Tolerance
from sphehd.layout import Circle
from sphehd.materials import Fluid
from sphehd.params import param

R, G, GAMMA = 0.25, 0.98, 24.5
LIQUID, GAS = Fluid(rho=1000.0, mu=10.0), Fluid(rho=100.0, mu=1.0)
V_SINGLE = 0.2417          # Hysing et al. (2009) TC1 rise velocity maximum, one bubble


@dataclass(frozen=True)
class Params:
    n_bubbles: int = param(2, low=1, high=4, doc="bubbles in the chain")
    spacing: float = param(1.4, low=1.2, high=4.0,
                           doc="distance between neighbouring centres, in diameters")
    resolution: int = param(60, low=16, high=400,
                            doc="particles across the column (h = 1/resolution)")
    t_end: float = param(4.0, unit="s", low=0.0, low_open=True, doc="end time")


TOLERANCES = [Tolerance("drop1_rise_velocity_max", V_SINGLE, "relative", 0.015,
                        {"n_bubbles": 1, "resolution": 80, "t_end": 3.0},
                        "Hysing et al. 2009, test case 1")]


def build(p: Params, numerics=None):
    step = p.spacing * 2 * R
    dx = 1.0 / p.resolution
    height = np.ceil((2.0 + (p.n_bubbles - 1) * step) / dx - 1e-9) * dx  # whole spacings
    domain = pb.Domain((0.0, 0.0), (1.0, height), {"x-": "free_slip", "x+": "free_slip"})
    bubbles = [Circle((0.5, 0.5 + k * step), R) for k in range(p.n_bubbles)]
    shapes = bubbles[0]
    for b in bubbles[1:]:
        shapes = shapes | b
    return pb.build(domain, dx, [LIQUID, GAS], p.t_end, shapes=shapes,
                    physics=["surface_tension", "gravity"], gamma=GAMMA, g=(0.0, -G),
                    record=(pb.Drops(p.n_bubbles), "max_speed"), record_dt=0.02,
                    numerics=numerics, params=p)


def measure(sim):
    """Per bubble (1 the highest): the rise velocity maximum and its time before the
    first merge, the leader's against the single bubble's; the time the bubble count
    first falls (NaN if it does not) and the count at the end."""
    s = sim.series_arrays()
    t, n = s["t"], sim.params.n_bubbles
    fewer = np.flatnonzero(s["drop_count"] < n)
    before = t < t[fewer[0]] if fewer.size else np.ones(t.size, bool)
    out = {"drop_count": float(s["drop_count"][-1]),
           "t_merge": float(t[fewer[0]]) if fewer.size else float("nan")}
    for k in range(1, n + 1):
        vy = np.where(before, s[f"drop{k}_vy"], np.nan)
        if np.isfinite(vy).any():
            i = int(np.nanargmax(vy))
            vmax, tmax = float(vy[i]), float(t[i])
        else:
            vmax = tmax = float("nan")
        out[f"drop{k}_rise_velocity_max"] = vmax
        out[f"t_drop{k}_rise_velocity_max"] = tmax
    out["leader_over_single"] = out["drop1_rise_velocity_max"] / V_SINGLE
    return out
