"""Particle state as a passive struct of arrays (DESIGN principle 7).

Shapes: ``n`` particles in ``dim`` dimensions.

================  ==========  ====================================================
field             shape       meaning
================  ==========  ====================================================
``x``             (n, dim)    positions [m]
``v``             (n, dim)    velocity [m/s]
``p``             (n,)        pressure [Pa]
``m``             (n,)        mass per particle [kg/m^(3-dim)]; constant per phase
``phase``         (n,)        int32 phase index (0 bulk / continuous, 1 drop)
``id``            (n,)        int64 persistent particle id (survives reordering)
``rho``           (n,)        density from positions, m_i sum_j W_ij [kg/m^dim]
``vol``           (n,)        particle volume 1 / sum_j W_ij [m^dim]
``scalars``       dict        further per-particle fields of shape (n,) or (n, dim)
                              (temperature ``T``, potential ``phi``, ...)
================  ==========  ====================================================

No physics lives here.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Particles:
    x: np.ndarray
    v: np.ndarray
    m: np.ndarray
    phase: np.ndarray
    id: np.ndarray
    p: np.ndarray = None
    rho: np.ndarray = None
    vol: np.ndarray = None
    fields: dict = field(default_factory=dict)

    def __post_init__(self):
        self.x = np.ascontiguousarray(self.x, dtype=np.float64)
        n, dim = self.x.shape
        self.v = np.ascontiguousarray(self.v, dtype=np.float64).reshape(n, dim)
        self.m = np.ascontiguousarray(np.broadcast_to(self.m, (n,)), dtype=np.float64)
        self.phase = np.ascontiguousarray(np.broadcast_to(self.phase, (n,)), dtype=np.int32)
        self.id = np.ascontiguousarray(self.id, dtype=np.int64)
        if self.p is None:
            self.p = np.zeros(n)
        if self.rho is None:
            self.rho = np.zeros(n)
        if self.vol is None:
            self.vol = np.zeros(n)

    @property
    def n(self) -> int:
        return self.x.shape[0]

    @property
    def dim(self) -> int:
        return self.x.shape[1]

    def arrays(self) -> dict:
        """All per-particle arrays by name (for snapshots and checkpoints)."""
        out = {"x": self.x, "v": self.v, "p": self.p, "m": self.m, "phase": self.phase,
               "id": self.id, "rho": self.rho, "vol": self.vol}
        for k, a in self.fields.items():
            out["f_" + k] = a
        return out

    @classmethod
    def from_arrays(cls, arrays: dict) -> "Particles":
        fields = {k[2:]: np.array(a) for k, a in arrays.items() if k.startswith("f_")}
        return cls(x=np.array(arrays["x"]), v=np.array(arrays["v"]), m=np.array(arrays["m"]),
                   phase=np.array(arrays["phase"]), id=np.array(arrays["id"]),
                   p=np.array(arrays["p"]), rho=np.array(arrays["rho"]),
                   vol=np.array(arrays["vol"]), fields=fields)

    def reorder(self, perm: np.ndarray) -> None:
        """Reorder every array by ``perm`` (e.g. for memory locality); ids follow."""
        for name in ("x", "v", "p", "m", "phase", "id", "rho", "vol"):
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[perm]))
        for k in list(self.fields):
            self.fields[k] = np.ascontiguousarray(self.fields[k][perm])


def lattice(lo, hi, dx, offset=0.5):
    """Cartesian lattice of points with spacing ``dx`` filling the box [lo, hi].

    Points sit at lo + (i + offset) dx, so with offset 0.5 the box is tiled by
    cells of side dx centred on the particles (walls lie half a spacing away).
    """
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    counts = np.maximum(np.rint((hi - lo) / dx).astype(int), 1)
    axes = [lo[d] + (np.arange(counts[d]) + offset) * dx for d in range(lo.size)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in mesh], axis=1)
