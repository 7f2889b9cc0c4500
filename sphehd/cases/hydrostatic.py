"""Hydrostatic column in a closed box.

Setup: 1 m x 1 m box of water at rest, rho = 1000, mu = 10 Pa s, g = 9.81 m/s^2 downwards,
no-slip walls (``dim = 3``: a cube, y up), pressure Dirichlet p = 0 on the top wall and Neumann (projection-consistent,
SPEC 3: under gravity the ghost carries the hydrostatic jump) on the others;
t_end = 1 s. Reference length: the box width. Reference: p = rho g (H - y);
``p_l2_error`` = sqrt(mean((p - rho g (H - y))^2)) / (rho g H), ``max_speed`` the largest
spurious velocity.

Tolerances:

{TOLERANCES}
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import problem as pb
from ..materials import Fluid
from ..params import ConfigError, param
from ..simulation import Simulation
from ._common import Tolerance, tolerance_table_doc

NAME = "hydrostatic"
REFERENCE_LENGTH = "box width"
TIME_DEPENDENT = True


@dataclass(frozen=True)
class Params:
    width: float = param(1.0, unit="m", low=0.0, low_open=True, doc="box width")
    H: float = param(1.0, unit="m", low=0.0, low_open=True, doc="column height")
    rho: float = param(1000.0, unit="kg/m^3", low=0.0, low_open=True, doc="density")
    mu: float = param(10.0, unit="Pa s", low=0.0, low_open=True, doc="viscosity")
    g: float = param(9.81, unit="m/s^2", low=0.0, doc="gravity (downwards)")
    resolution: int = param(40, low=6, high=4000, doc="particles across the width")
    t_end: float = param(1.0, unit="s", low=0.0, low_open=True, doc="end time")
    dim: int = param(2, low=2, high=3, doc="dimensions (3: width x H x width, y up)")

    def validate(self):
        rows = self.H * self.resolution / self.width
        if abs(rows - round(rows)) > 1e-6 * rows or round(rows) < 2:
            raise ConfigError(
                f"parameters 'H' = {self.H!r}, 'width' = {self.width!r} and 'resolution' = "
                f"{self.resolution!r}: the column must hold a whole number of rows of "
                f"spacing width/resolution, at least 2 (H / dx = {rows:.4g})")


TOLERANCES = [
    Tolerance("p_l2_error", 0.0, "max", 0.005, {"resolution": 40}),
    Tolerance("p_l2_error", 0.0, "max", 0.005, {"resolution": 16, "dim": 3}),
]
__doc__ = __doc__.format(TOLERANCES=tolerance_table_doc(TOLERANCES))


def tolerances(p: Params):
    """The rows of this run's dimension."""
    return [t for t in TOLERANCES if t.at.get("dim", 2) == p.dim]


def build(p: Params, numerics=None) -> Simulation:
    hi = (p.width, p.H) if p.dim == 2 else (p.width, p.H, p.width)
    domain = pb.Domain((0.0,) * p.dim, hi, {"y+": pb.Side(pressure=0.0)})
    return pb.build(domain, p.width / p.resolution, [Fluid(rho=p.rho, mu=p.mu)], p.t_end,
                    physics=["gravity"], g=(0.0, -p.g, 0.0)[:p.dim], numerics=numerics,
                    params=p,
                    record=(lambda s: measure(s),), record_dt=p.t_end / 50)


def reference(p: Params) -> dict:
    return {"p_l2_error": 0.0, "p_bottom": p.rho * p.g * p.H}


def measure(sim) -> dict:
    p = sim.params
    parts = sim.model.particles
    pe = p.rho * p.g * (p.H - parts.x[:, 1])
    scale = p.rho * p.g * p.H if p.g > 0 else 1.0
    return {"p_l2_error": float(np.sqrt(np.mean((parts.p - pe) ** 2)) / scale),
            "max_speed": float(np.sqrt((parts.v**2).sum(1)).max())}
