"""A drop in simple shear between two moving walls (2D), against the small-deformation
theory.

The walls at y = 0 and y = H move at -U and +U (shear rate G = 2 U / H); the box is
periodic in x, so the drop sees its images 8 a apart. At small capillary number
Ca = mu_b G a / gamma a 2D drop takes the Taylor deformation D = (L - B)/(L + B) = Ca
whatever the viscosity ratio M, with its long axis at 45 degrees to the flow (the 2D
counterpart of Taylor's 1934 result; arXiv:2508.13022, 2025). That holds while
Ca (1 + M) << 1: the shape relaxes over (1 + M) mu_b a / gamma while the flow turns it at
G / 2, so a viscous drop (large M) turns more than it stretches and needs t_end of many
relaxation times. The walls, 4 a from the
drop's centre, and the images raise D a little above it. D and the tilt come from the
drop particles' second moments, every t_end / 100.

    sphehd run examples/problems/drop_in_shear.py --set Ca=0.1 --out runs/shear
"""
from dataclasses import dataclass

import numpy as np

from sphehd import diagnostics as dg
from sphehd import problem as pb
from sphehd.cases._common import Tolerance
from sphehd.layout import Circle
from sphehd.materials import Fluid
from sphehd.params import param

NAME = "drop_in_shear"


@dataclass(frozen=True)
class Params:
    Ca: float = param(0.1, low=0.0, low_open=True, high=0.3,
                      doc="capillary number mu_b G a / gamma")
    M: float = param(1.0, low=0.01, high=100.0, doc="viscosity ratio mu_d / mu_b")
    resolution: int = param(80, low=32, high=1000, doc="particles across the box (8 a)")
    t_end: float = param(20.0, unit="s", low=0.0, low_open=True, doc="end time")


A, MU, GAMMA, RHO = 1.0, 1.0, 1.0, 1.0      # a, mu_b, gamma, rho (Re = Ca here)
L = 8.0 * A

TOLERANCES = [Tolerance("D", 0.1, "relative", 0.10, {"resolution": 80, "t_end": 20.0},
                        "D = Ca (2D small-deformation theory)")]


def build(p: Params, numerics=None):
    G = p.Ca * GAMMA / (MU * A)
    U = G * L / 2
    domain = pb.Domain((0.0, 0.0), (L, L), {
        "x-": "periodic", "x+": "periodic",
        "y-": pb.Side("no_slip", wall_velocity=(-U, 0.0)),
        "y+": pb.Side("no_slip", wall_velocity=(U, 0.0))})
    fluids = [Fluid(rho=RHO, mu=MU), Fluid(rho=RHO, mu=p.M * MU)]

    def shape(s):
        D, tilt = dg.deformation_moments(s.model, axis=0)
        return {"D": abs(D), "tilt_deg": float(np.degrees(tilt) % 180.0)}
    return pb.build(domain, L / p.resolution, fluids, p.t_end,
                    shapes=Circle((L / 2, L / 2), A), physics=["surface_tension"],
                    gamma=GAMMA, initial={"v": lambda x: np.stack(
                        [G * (x[:, 1] - L / 2), 0.0 * x[:, 1]], axis=1)},
                    record=(shape, "max_speed"), record_dt=p.t_end / 100,
                    numerics=numerics, params=p)


def reference(p: Params) -> dict:
    return {"D": p.Ca, "tilt_deg": 45.0}


def measure(sim):
    s = sim.series_arrays()
    last = s["t"] >= 0.8 * s["t"][-1]
    D = float(np.mean(s["D"][last]))
    return {"D": D, "tilt_deg": float(np.mean(s["tilt_deg"][last])),
            "D_over_Ca": D / sim.params.Ca}
