"""Body-force driven plane Poiseuille flow, periodic in x (Morris, Fox & Zhu 1997).

Setup: no-slip plates at y = 0 and y = d, body force g_x, fluid at rest at t = 0;
d = 1e-3 m, rho = 1000, nu = 1e-6 m^2/s, g_x = 2e-4 m/s^2 (u_max = 2.5e-5 m/s, Re = 0.025),
t_end = 1 s (one viscous time d^2/nu). Reference length: the channel width d.
Reference: the start-up series
u(y, t) = g_x y (d - y)/(2 nu) - sum_{{n odd}} 4 g_x d^2/(nu pi^3 n^3) sin(n pi y/d) exp(-n^2 pi^2 nu t/d^2)
at t_end; ``l2_error`` = sqrt(mean((u - u_exact)^2)) / max|u_exact| over all particles
(``l2_error_steady`` against the parabola). The box is max(resolution/2, 8) particles long;
in 3D (``dim = 3``) it is periodic in z too, 8 particles deep.

Tolerances:

{TOLERANCES}
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import problem as pb
from ..materials import Fluid
from ..params import param
from ..simulation import Simulation
from ._common import Tolerance, tolerance_table_doc

NAME = "poiseuille"
REFERENCE_LENGTH = "channel width d"
TIME_DEPENDENT = True


@dataclass(frozen=True)
class Params:
    d: float = param(1e-3, unit="m", low=0.0, low_open=True, doc="channel width")
    rho: float = param(1000.0, unit="kg/m^3", low=0.0, low_open=True, doc="density")
    nu: float = param(1e-6, unit="m^2/s", low=0.0, low_open=True, doc="kinematic viscosity")
    g_x: float = param(2e-4, unit="m/s^2", low=0.0, low_open=True, doc="body force along x")
    resolution: int = param(40, low=6, high=4000, doc="particles across d")
    t_end: float = param(1.0, unit="s", low=0.0, low_open=True, doc="end time")
    dim: int = param(2, low=2, high=3, doc="dimensions (3: periodic in x and z)")


TOLERANCES = [
    Tolerance("l2_error", 0.0, "max", 0.01, {"resolution": 40}),
    Tolerance("l2_error", 0.0, "max", 0.01, {"resolution": 20, "dim": 3}),
]
__doc__ = __doc__.format(TOLERANCES=tolerance_table_doc(TOLERANCES))


def tolerances(p: Params):
    """The rows of this run's dimension."""
    return [t for t in TOLERANCES if t.at.get("dim", 2) == p.dim]


def exact(y, t, d, nu, g_x, nterms=200):
    u = g_x * y * (d - y) / (2 * nu)
    for n in range(1, 2 * nterms, 2):
        u -= 4 * g_x * d**2 / (nu * np.pi**3 * n**3) * np.sin(n * np.pi * y / d) \
            * np.exp(-(n**2) * np.pi**2 * nu * t / d**2)
    return u


def channel(p, nx_min=8, top=None):
    """The periodic channel of height d, half as long as it is resolved (at least
    ``nx_min`` spacings), no-slip walls (``top`` the upper one's Side); in 3D
    (``p.dim``) periodic in z too, ``nx_min`` spacings deep; (domain, dx)."""
    dx = p.d / p.resolution
    Lx = max(p.resolution // 2, nx_min) * dx
    sides = {"x-": "periodic", "x+": "periodic", "y+": top or pb.Side()}
    if getattr(p, "dim", 2) == 3:
        sides.update({"z-": "periodic", "z+": "periodic"})
        return pb.Domain((0.0, 0.0, 0.0), (Lx, p.d, nx_min * dx), sides), dx
    return pb.Domain((0.0, 0.0), (Lx, p.d), sides), dx


def build(p: Params, numerics=None) -> Simulation:
    domain, dx = channel(p)
    u_max = lambda s: {"u_max": float(s.model.particles.v[:, 0].max())}
    return pb.build(domain, dx, [Fluid(rho=p.rho, mu=p.rho * p.nu)], p.t_end,
                    physics=["gravity"], g=(p.g_x, 0.0, 0.0)[:p.dim], numerics=numerics,
                    params=p,
                    record=(u_max,), record_dt=p.t_end / 100)


def reference(p: Params) -> dict:
    return {"l2_error": 0.0, "u_max": p.g_x * p.d**2 / (8 * p.rho * p.nu / p.rho)}


def measure(sim) -> dict:
    p = sim.params
    parts = sim.model.particles
    y = parts.x[:, 1]
    ue = exact(y, sim.model.time, p.d, p.nu, p.g_x)
    us = p.g_x * y * (p.d - y) / (2 * p.nu)
    u = parts.v[:, 0]
    return {"l2_error": float(np.sqrt(np.mean((u - ue) ** 2)) / np.abs(ue).max()),
            "l2_error_steady": float(np.sqrt(np.mean((u - us) ** 2)) / np.abs(us).max()),
            "u_max": float(u.max())}
