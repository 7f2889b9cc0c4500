"""Box walls by mirror (ghost) particles and periodic images (Cummins & Rudman 1999; SPEC 3).

Every step, each fluid particle within the kernel support ``rc`` of a side gets an image:
a mirror across a wall side, or a translated copy across a periodic side. Near a corner
the images combine (double mirror, or mirror of a periodic copy), which is the product of
the per-axis choices.

Each ghost ``g`` knows its source ``s`` and, per axis, how it was made (``flags``:
0 none, 1 mirror across the low wall, 2 mirror across the high wall, 3 periodic copy of a
particle near the low side (shifted by +L), 4 near the high side (shifted by -L)).
A field on a ghost is an affine function of its source's value, ``psi_g = sign * psi_s +
offset``: Dirichlet ``psi_g = 2 psi_wall - psi_s``, Neumann ``psi_g = psi_s``, composed
axis by axis in axis order at corners (SPEC 3). Linear systems use the same affine maps to
fold ghosts into their sources' columns (SPEC 4), so ghosts are never unknowns.

Side names are ``"x-", "x+", "y-", "y+"`` (and ``"z-", "z+"`` in 3D).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

AXES = "xyz"
NONE, LO, HI, PER_LO, PER_HI = 0, 1, 2, 3, 4


def side_names(dim):
    return [AXES[d] + s for d in range(dim) for s in "-+"]


@dataclass(frozen=True)
class ScalarBC:
    """Boundary condition of a scalar on one side.

    ``kind`` is ``"dirichlet"`` (wall value ``value + gradient . x_wall``, so a linear
    profile along the wall is exact) or ``"neumann"`` (zero flux; for the pressure, the
    projection-consistent gradient of SPEC 3 is added by the pressure term).
    """
    kind: str = "neumann"
    value: float = 0.0
    gradient: tuple = ()

    def wall_value(self, xw):
        val = np.full(xw.shape[0], float(self.value))
        if self.gradient:
            val += xw @ np.asarray(self.gradient, dtype=float)
        return val


@dataclass(frozen=True)
class VelocityBC:
    """Velocity condition on a wall side: ``"no_slip"`` (Dirichlet on every component,
    wall velocity ``wall_velocity``, e.g. a moving lid) or ``"free_slip"`` (normal
    component Dirichlet 0, tangential components Neumann)."""
    kind: str = "no_slip"
    wall_velocity: tuple = ()


@dataclass(frozen=True)
class Box:
    """Axis-aligned box ``[lo, hi]`` whose sides are ``"wall"`` or ``"periodic"``; the
    wall sides named in ``symmetry`` are symmetry planes (their ghosts are the mirror
    images, as at any wall; the fields' conditions there are the caller's, and the
    diagnostics of :mod:`sphehd.diagnostics` unfold the drop across them).

    An axis is periodic when both of its sides are. Example: a channel periodic in x,
    ``Box((0, 0), (1, 1), {"x-": "periodic", "x+": "periodic", "y-": "wall", "y+": "wall"})``.
    """
    lo: tuple
    hi: tuple
    sides: dict = field(default_factory=dict)
    symmetry: tuple = ()     # wall sides that are symmetry planes (diagnostics unfold there)

    def __post_init__(self):
        dim = len(self.lo)
        sides = {s: self.sides.get(s, "wall") for s in side_names(dim)}
        for s, kind in sides.items():
            if kind not in ("wall", "periodic"):
                raise ValueError(f"box side {s!r}: kind {kind!r} not in ('wall', 'periodic')")
        for s in self.symmetry:
            if sides.get(s) != "wall":
                raise ValueError(f"box symmetry side {s!r} must be a wall side")
        for d in range(dim):
            a, b = sides[AXES[d] + "-"], sides[AXES[d] + "+"]
            if (a == "periodic") != (b == "periodic"):
                raise ValueError(f"box axis {AXES[d]}: both sides must be periodic or neither")
        object.__setattr__(self, "sides", sides)

    @property
    def dim(self):
        return len(self.lo)

    @property
    def length(self):
        return np.asarray(self.hi, float) - np.asarray(self.lo, float)

    def periodic(self, d):
        return self.sides[AXES[d] + "-"] == "periodic"

    def mirrors(self):
        """The symmetry planes as (axis, value) pairs."""
        return [(AXES.index(s[0]), float(self.lo[AXES.index(s[0])] if s[1] == "-" else
                                         self.hi[AXES.index(s[0])])) for s in self.symmetry]

    def wall_sides(self):
        return [s for s, k in self.sides.items() if k == "wall"]

    def wrap(self, x):
        """Map positions on periodic axes back into the box (in place)."""
        lo = np.asarray(self.lo, float)
        L = self.length
        for d in range(self.dim):
            if self.periodic(d):
                x[:, d] = lo[d] + np.mod(x[:, d] - lo[d], L[d])
        return x


@dataclass
class Ghosts:
    """Ghost particles of one step: positions, sources and how each was made."""
    n: int                 # number of fluid particles
    x: np.ndarray          # (ng, dim)
    src: np.ndarray        # (ng,) int64 source index in [0, n)
    flags: np.ndarray      # (ng, dim) int8, see module docstring
    box: Box
    # walks already made this step: order -> (x_src, [visit arguments], end positions)
    _walks: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def ng(self):
        return self.src.shape[0]

    @property
    def src_all(self):
        """Source of every point of the extended set (fluid points are their own)."""
        return np.concatenate([np.arange(self.n, dtype=np.int64), self.src])

    # -- affine maps -----------------------------------------------------------------
    def walk(self, x_src, visit, order=None):
        """Walk the reflections of each ghost in axis order; ``visit(mask, d, side, xw)``
        is called for the ghosts mirrored across wall ``side`` with their wall points ``xw``
        and their current (pre-reflection) positions ``xc``.

        The masks and wall points of a walk are kept: the step walks the same ghosts
        seven times (velocity, PPE, potential, field maps), and replaying the recorded
        visits saves the NumPy mask work of each (``visit`` must not modify its
        arguments)."""
        key = None if order is None else tuple(order)
        hit = self._walks.get(key)
        if hit is not None and hit[0].shape == x_src.shape and np.array_equal(hit[0], x_src):
            for args in hit[1]:
                visit(*args)
            return hit[2].copy()
        record = []
        cur = x_src.copy()
        lo = np.asarray(self.box.lo, float)
        hi = np.asarray(self.box.hi, float)
        L = self.box.length
        for d in (range(self.box.dim) if order is None else order):
            f = self.flags[:, d]
            for code, wall, side in ((LO, lo[d], AXES[d] + "-"), (HI, hi[d], AXES[d] + "+")):
                mask = f == code
                if mask.any():
                    xw = cur[mask].copy()
                    xw[:, d] = wall
                    args = (mask, d, side, xw, cur[mask])
                    record.append(args)
                    visit(*args)
                    cur[mask, d] = 2.0 * wall - cur[mask, d]
            cur[f == PER_LO, d] += L[d]
            cur[f == PER_HI, d] -= L[d]
        self._walks[key] = (x_src.copy(), record, cur.copy())
        return cur

    def scalar_map(self, x, bcs: dict):
        """(sign, offset) of shape (ng,) for a scalar with per-side ``ScalarBC``s."""
        sign = np.ones(self.ng)
        offset = np.zeros(self.ng)

        def visit(mask, d, side, xw, xc):
            bc = bcs.get(side, ScalarBC())
            if bc.kind == "dirichlet":
                sign[mask] *= -1.0
                offset[mask] = 2.0 * bc.wall_value(xw) - offset[mask]
            elif bc.kind != "neumann":
                raise ValueError(f"side {side}: scalar boundary kind {bc.kind!r} not in "
                                 "('dirichlet', 'neumann')")

        self.walk(x[self.src], visit)
        return sign, offset

    def gradient_map(self, x, bcs: dict):
        """(sign, offset) of shape (ng, dim) for the gradient of a scalar with per-side
        ``ScalarBC``s (SPEC 3): across a Dirichlet wall the normal component is kept and
        the tangential ones flip (plus twice the tangential gradient of a wall value that
        varies linearly along the wall); across a Neumann wall the reverse (a reflection).
        E = -grad phi takes the same signs and the negated offset."""
        dim = self.box.dim
        sign = np.ones((self.ng, dim))
        offset = np.zeros((self.ng, dim))

        def visit(mask, d, side, xw, xc):
            bc = bcs.get(side, ScalarBC())
            if bc.kind == "dirichlet":
                g = np.zeros(dim)
                if bc.gradient:
                    g[:] = bc.gradient
                for c in range(dim):
                    if c != d:
                        sign[mask, c] *= -1.0
                        offset[mask, c] = 2.0 * g[c] - offset[mask, c]
            elif bc.kind == "neumann":
                sign[mask, d] *= -1.0
                offset[mask, d] = -offset[mask, d]
            else:
                raise ValueError(f"side {side}: scalar boundary kind {bc.kind!r} not in "
                                 "('dirichlet', 'neumann')")

        self.walk(x[self.src], visit)
        return sign, offset

    def vector_map(self, x, bcs: dict):
        """(sign, offset) of shape (ng, dim) for the velocity with per-side ``VelocityBC``s."""
        dim = self.box.dim
        sign = np.ones((self.ng, dim))
        offset = np.zeros((self.ng, dim))

        def visit(mask, d, side, xw, xc):
            bc = bcs.get(side, VelocityBC())
            uw = np.zeros(dim)
            if bc.wall_velocity:
                uw[:] = bc.wall_velocity
            if bc.kind == "no_slip":
                comps = range(dim)
            elif bc.kind == "free_slip":
                comps = [d]
                uw[d] = 0.0
            else:
                raise ValueError(f"side {side}: velocity boundary kind {bc.kind!r} not in "
                                 "('no_slip', 'free_slip')")
            for c in comps:
                sign[mask, c] *= -1.0
                offset[mask, c] = 2.0 * uw[c] - offset[mask, c]

        return self.walk_both_orders(x, visit, sign, offset)

    def walk_both_orders(self, x, visit, sign, offset):
        """Fill the vector map (``sign``, ``offset``, both starting at 1 and 0) that
        ``visit`` builds, walking the reflections in axis order and in reverse order.

        At a corner the composed mirror depends on the order of the two reflections when
        a wall moves (lid meeting a resting wall): one order drags fluid into the resting
        wall. The offset is the mean of the forward and reverse orders, which for two
        resting walls is the same as either (point reflection)."""
        self.walk(x[self.src], visit)
        fwd = offset.copy()
        sign[:] = 1.0
        offset[:] = 0.0
        self.walk(x[self.src], visit, order=list(range(self.box.dim))[::-1])
        offset[:] = 0.5 * (fwd + offset)
        return sign, offset

    def reflection_signs(self):
        """(ng, dim) signs of the reflection R of each ghost (-1 on mirrored axes):
        a reflected vector (interface normal) is ``R v``, a tensor ``R T R``."""
        return np.where((self.flags == LO) | (self.flags == HI), -1.0, 1.0)

    def extend(self, f, sign, offset):
        """Concatenate fluid values ``f`` with ghost values ``sign * f[src] + offset``."""
        return np.concatenate([f, sign * f[self.src] + offset], axis=0)


def make_ghosts(x, box: Box, rc: float) -> Ghosts:
    """Ghost particles of the fluid particles ``x`` within ``rc`` of each side of ``box``."""
    n, dim = x.shape
    lo = np.asarray(box.lo, float)
    hi = np.asarray(box.hi, float)
    L = box.length
    near_lo = x - lo < rc
    near_hi = hi - x < rc
    xs, srcs, flags = [], [], []
    for combo in itertools.product((NONE, LO, HI), repeat=dim):
        if all(c == NONE for c in combo):
            continue
        mask = np.ones(n, dtype=bool)
        for d, c in enumerate(combo):
            if c == LO:
                mask &= near_lo[:, d]
            elif c == HI:
                mask &= near_hi[:, d]
        idx = np.nonzero(mask)[0]
        if idx.size == 0:
            continue
        g = x[idx].copy()
        fl = np.zeros((idx.size, dim), dtype=np.int8)
        for d, c in enumerate(combo):
            if c == NONE:
                continue
            if box.periodic(d):
                if c == LO:
                    g[:, d] += L[d]
                    fl[:, d] = PER_LO
                else:
                    g[:, d] -= L[d]
                    fl[:, d] = PER_HI
            else:
                wall = lo[d] if c == LO else hi[d]
                g[:, d] = 2.0 * wall - g[:, d]
                fl[:, d] = c
        xs.append(g)
        srcs.append(idx)
        flags.append(fl)
    if xs:
        gx = np.concatenate(xs)
        src = np.concatenate(srcs).astype(np.int64)
        fl = np.concatenate(flags)
    else:
        gx = np.zeros((0, dim))
        src = np.zeros(0, dtype=np.int64)
        fl = np.zeros((0, dim), dtype=np.int8)
    return Ghosts(n=n, x=gx, src=src, flags=fl, box=box)
