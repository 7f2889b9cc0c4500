"""Two conducting drops in a weakly conducting liquid, aligned with a uniform field
(the electrocoalescence of water drops in oil, as in electrostatic demulsification).

Each drop is polarised by the field; aligned with it, the two induced dipoles attract
and the drops approach, deform toward each other and merge. Units are those of the EHD
drop cases (SPEC V3, Basilisk): a = 1, gamma = 1, mu = 1, rho = 1. The drops are more
conducting and more polarisable than the bulk (R = cond_d / cond_b = 10, S = eps_d /
eps_b = 2). The gap between the drops along the axis, the drop count and the largest
speed go to series.csv.

At the default field (E0 = 0.5, electric capillary number eps_b E0^2 a / gamma = 0.25)
the drops approach, merge and relax to one prolate drop. Stronger fields stretch them
toward the electrodes: at E0 = 1.5 they join into a column that bridges the electrodes,
and a drop that reaches an electrode is outside this model (no charge exchange at the
contact; the run may stop there with the blow-up guard's message).

    sphehd run examples/problems/two_drops.py --set E0=0.7 --out runs/two
"""
from dataclasses import dataclass

import numpy as np

from sphehd import diagnostics as dg
from sphehd import problem as pb
from sphehd.layout import Circle
from sphehd.materials import Fluid
from sphehd.params import param


@dataclass(frozen=True)
class Params:
    E0: float = param(0.5, unit="V/m", low=0.0, doc="applied field (along y)")
    gap: float = param(1.0, unit="m", low=0.0, low_open=True,
                       doc="initial gap between the drops' surfaces")
    resolution: int = param(48, low=16, high=1000, doc="particles across the box")
    t_end: float = param(40.0, unit="s", low=0.0, low_open=True, doc="end time")


A = 1.0            # drop radius
L = 8.0 * A        # box side


def build(p: Params, numerics=None):
    c = L / 2
    dy = A + p.gap / 2
    domain = pb.Domain((0.0, 0.0), (L, L), {
        "x-": "free_slip", "x+": "free_slip",
        "y-": pb.Side("no_slip", potential=0.0),
        "y+": pb.Side("no_slip", potential=p.E0 * L)})
    oil = Fluid(rho=1.0, mu=1.0, eps=1.0, cond=1.0)
    water = Fluid(rho=1.0, mu=1.0, eps=2.0, cond=10.0)
    drops = Circle((c, c - dy), A) | Circle((c, c + dy), A)
    sim = pb.build(domain, L / p.resolution, [oil, water], p.t_end, shapes=drops,
                   physics=["surface_tension", "ehd"], gamma=1.0,
                   record=("drop_count", "max_speed", lambda s: {"gap": gap(s.model)}),
                   record_dt=p.t_end / 100, numerics=numerics, params=p)
    return sim


def gap(model):
    """The smallest distance along the axis between drop particles above and below the
    box centre, less one spacing (0 once the drops touch)."""
    x = model.particles.x[model.particles.phase == 1]
    on_axis = np.abs(x[:, 0] - L / 2) < model.dx
    lower = x[on_axis & (x[:, 1] < L / 2), 1]
    upper = x[on_axis & (x[:, 1] >= L / 2), 1]
    if lower.size == 0 or upper.size == 0:
        return 0.0
    return max(float(upper.min() - lower.max()) - model.dx, 0.0)


def measure(sim):
    out = pb.last_values(sim)
    out["gap"] = gap(sim.model)
    out["drop_count"] = dg.count_fragments(sim.model)
    return out
