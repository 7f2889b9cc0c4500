"""Shapes and interface-resolving initial particle layouts (2D).

A shape is a level set phi(x) < 0 inside: :class:`Circle`, :class:`Ellipse`,
:class:`Rectangle`, any function (:class:`LevelSet`), and their :class:`Union`,
:class:`Intersection` and :class:`Difference` (min / max of the level sets).

:func:`interface_rows` lays particles out so that the interface is resolved for any
smooth level set, as the ring lattice does for a circle (:func:`sphehd.cases._common.
ring_lattice`): ``rows`` rows of spacing dx on each side run parallel to the zero level
set, at signed distances (k + 1/2) dx, k = 0 .. rows - 1, so the interface lies midway
between the two first rows and its normals turn smoothly; the Cartesian lattice fills
the rest, and the seam between rows and lattice is relaxed by Fickian shifting
(:func:`sphehd.physics.shifting.fickian_relax`). A lattice staircase instead turns the
normals by tens of degrees over a kernel width (the curvature noise that the rings
remove).

The rows are the level curves of the signed distance to the zero contour (computed on a
grid of spacing dx/4 from a dense sampling of that contour, so phi need not be a
distance function), resampled at arc-length spacing as close to dx as a whole number of
points allows.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.spatial import cKDTree

from .params import ConfigError
from .state import lattice


# --- shapes -----------------------------------------------------------------------------
class Shape:
    """A region phi(x) < 0; ``phi`` takes an (n, dim) array and returns (n,)."""

    def phi(self, x: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def contains(self, x) -> np.ndarray:
        return self.phi(np.atleast_2d(np.asarray(x, float))) < 0.0

    def extent(self) -> float:
        """The smallest feature's size (for the resolution check); inf when unknown."""
        return np.inf

    def __or__(self, other):
        return Union(self, other)

    def __and__(self, other):
        return Intersection(self, other)

    def __sub__(self, other):
        return Difference(self, other)


def _positive(shape, **values):
    for k, v in values.items():
        if not (np.isfinite(v) and v > 0):
            raise ConfigError(f"{shape}: {k} = {v!r} must be > 0 (m)")


@dataclass(frozen=True)
class Circle(Shape):
    center: tuple
    R: float

    def __post_init__(self):
        _positive("Circle", R=self.R)

    def phi(self, x):
        return np.linalg.norm(x - np.asarray(self.center, float), axis=1) - self.R

    def extent(self):
        return 2.0 * self.R


class Sphere(Circle):
    """A sphere (3D) of radius ``R`` about ``center``; the same level set as a circle."""


@dataclass(frozen=True)
class Ellipse(Shape):
    """Semi-axes ``a`` along x and ``b`` along y, turned by ``angle`` (radians)."""
    center: tuple
    a: float
    b: float
    angle: float = 0.0

    def __post_init__(self):
        _positive("Ellipse", a=self.a, b=self.b)

    def phi(self, x):
        d = x - np.asarray(self.center, float)
        c, s = np.cos(self.angle), np.sin(self.angle)
        u = c * d[:, 0] + s * d[:, 1]
        v = -s * d[:, 0] + c * d[:, 1]
        return (np.sqrt((u / self.a) ** 2 + (v / self.b) ** 2) - 1.0) * min(self.a, self.b)

    def extent(self):
        return 2.0 * min(self.a, self.b)


@dataclass(frozen=True)
class Ellipsoid(Shape):
    """Semi-axes ``axes`` (one per dimension) along the coordinate axes about ``center``."""
    center: tuple
    axes: tuple

    def __post_init__(self):
        for k, a in enumerate(self.axes):
            _positive("Ellipsoid", **{f"axes[{k}]": a})

    def phi(self, x):
        q = (x - np.asarray(self.center, float)) / np.asarray(self.axes, float)
        return (np.linalg.norm(q, axis=1) - 1.0) * min(self.axes)

    def extent(self):
        return 2.0 * min(self.axes)


@dataclass(frozen=True)
class Rectangle(Shape):
    """The box [lo, hi], in any dimension."""
    lo: tuple
    hi: tuple

    def __post_init__(self):
        if not all(h > l for l, h in zip(self.lo, self.hi)):
            raise ConfigError(f"Rectangle: hi = {self.hi!r} must exceed lo = {self.lo!r} "
                              "on every axis")

    def phi(self, x):
        lo = np.asarray(self.lo, float)
        hi = np.asarray(self.hi, float)
        c = 0.5 * (lo + hi)
        q = np.abs(x - c) - 0.5 * (hi - lo)
        out = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return out + np.minimum(q.max(axis=1), 0.0)

    def extent(self):
        return float(np.min(np.asarray(self.hi, float) - np.asarray(self.lo, float)))


@dataclass(frozen=True)
class LevelSet(Shape):
    """Any function phi(x) (vectorised over rows of x), negative inside."""
    fn: Callable
    size: float = np.inf        # smallest feature, for the resolution check

    def phi(self, x):
        return np.asarray(self.fn(x), dtype=float)

    def extent(self):
        return self.size


class Union(Shape):
    def __init__(self, *shapes):
        self.shapes = shapes

    def phi(self, x):
        return np.min([s.phi(x) for s in self.shapes], axis=0)

    def extent(self):
        return min(s.extent() for s in self.shapes)


class Intersection(Union):
    def phi(self, x):
        return np.max([s.phi(x) for s in self.shapes], axis=0)

    def extent(self):
        return np.inf       # not known from the parts (a lens is thinner than both)


class Difference(Shape):
    def __init__(self, a, b):
        self.a, self.b = a, b

    def phi(self, x):
        return np.maximum(self.a.phi(x), -self.b.phi(x))

    def extent(self):
        return np.inf       # not known from the parts (an annulus is thinner than both)


# --- layout -----------------------------------------------------------------------------
def _contours(X, Y, F, level):
    """Polylines of F = level on the grid (X, Y): a list of (m, 2) arrays, closed ones
    with their first point repeated at the end."""
    import contourpy
    gen = contourpy.contour_generator(X, Y, F, line_type=contourpy.LineType.Separate)
    return [np.asarray(line, float) for line in gen.lines(level) if len(line) >= 2]


def _resample(line, dx, stagger):
    """Points along a polyline at arc-length spacing near dx (a whole number of them);
    ``stagger`` shifts them by half a spacing (alternate rows, as the rings do)."""
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    length = s[-1]
    if length < 0.25 * dx:
        return np.empty((0, 2))
    closed = np.linalg.norm(line[0] - line[-1]) < 1e-9 * max(length, 1.0)
    m = max(int(round(length / dx)), 1)
    t = (np.arange(m) + (0.5 * stagger if closed else 0.5)) * length / m
    return np.stack([np.interp(t, s, line[:, 0]), np.interp(t, s, line[:, 1])], axis=1)


def interface_rows(lo, hi, dx, shape: Shape, rows: int = 4, relax: bool = True):
    """Particles filling the box [lo, hi] (2D) with ``rows`` rows of spacing dx on each
    side of the zero level set of ``shape`` (module docstring); returns (x, inside),
    ``inside`` True where phi < 0."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    if lo.size != 2:
        raise ConfigError("interface_rows: 2D only (lo and hi of length 2)")
    g = 0.25 * dx
    # the grid reaches past the box, so that a shape flush with a wall or crossing it
    # has its own level curves there, not the grid's edge
    pad = (rows + 2) * dx
    glo, ghi = lo - pad, hi + pad
    nx = max(int(np.ceil((ghi[0] - glo[0]) / g)) + 1, 2)
    ny = max(int(np.ceil((ghi[1] - glo[1]) / g)) + 1, 2)
    xs = np.linspace(glo[0], ghi[0], nx)
    ys = np.linspace(glo[1], ghi[1], ny)
    X, Y = np.meshgrid(xs, ys)
    grid = np.stack([X.ravel(), Y.ravel()], axis=1)
    F = shape.phi(grid).reshape(X.shape)
    zero = _contours(X, Y, F, 0.0)
    lat = lattice(lo, hi, dx)
    if not zero:
        return lat, shape.phi(lat) < 0.0
    dense = np.concatenate([_resample(z, 0.1 * g, 0) for z in zero] + [z for z in zero])
    tree = cKDTree(dense)

    def signed_distance(pts):
        return np.sign(shape.phi(pts)) * tree.query(pts)[0]

    D = signed_distance(grid).reshape(X.shape)
    pts = []
    for k in range(rows):
        for sgn in (1.0, -1.0):
            for line in _contours(X, Y, D, sgn * (k + 0.5) * dx):
                pts.append(_resample(line, dx, k % 2))
    d_lat = signed_distance(lat)
    keep = np.abs(d_lat) >= rows * dx
    x = np.concatenate(pts + [lat[keep]])
    x = x[np.all((x > lo) & (x < hi), axis=1)]
    if relax:
        from .physics.shifting import fickian_relax
        # every particle but the two first rows and those within 3 dx of the box (whose
        # kernel sums lack the wall's images) evens out its number density: the seam with
        # the lattice, and the rows of two shapes where they meet
        d = np.abs(signed_distance(x))
        wall = np.min(np.concatenate([x - lo, hi - x], axis=1), axis=1)
        move = np.flatnonzero((d > dx) & (wall > 3.0 * dx) & (d < (rows + 2.0) * dx))
        x = fickian_relax(x, move, dx)
        x = x[np.all((x > lo) & (x < hi), axis=1)]
    return x, shape.phi(x) < 0.0


def shell_points(center, r, dx):
    """Points at spacing near dx on the circle (2D) or sphere (3D) of radius ``r`` about
    ``center``, mirror-symmetric about each coordinate plane through the centre and off
    those planes: a ring of 4k points at angles (i + 1/2) 2 pi / 4k; on a sphere, an even
    number of latitude bands at polar angles (j + 1/2) pi / nb, each a ring of 4k points."""
    center = np.asarray(center, float)
    if center.size == 2:
        m = 4 * max(int(round(2.0 * np.pi * r / dx / 4.0)), 1)
        th = (np.arange(m) + 0.5) * 2.0 * np.pi / m
        return center + r * np.stack([np.cos(th), np.sin(th)], axis=1)
    nb = 2 * max(int(round(np.pi * r / dx / 2.0)), 1)
    pts = []
    for j in range(nb):
        th = (j + 0.5) * np.pi / nb
        m = 4 * max(int(round(2.0 * np.pi * r * np.sin(th) / dx / 4.0)), 1)
        ph = (np.arange(m) + 0.5) * 2.0 * np.pi / m
        st = np.sin(th)
        pts.append(center + r * np.stack([st * np.cos(ph), st * np.sin(ph),
                                          np.full(m, np.cos(th))], axis=1))
    return np.concatenate(pts)


def sphere_rows(lo, hi, dx, center, R, rows: int = 4, mirrors=(), relax: bool = True):
    """Particles filling the box [lo, hi] (2D or 3D) with ``rows`` shells of spacing dx on
    each side of the circle or sphere of radius ``R`` about ``center``, at radii
    R +- (k + 1/2) dx (:func:`shell_points`), and the lattice elsewhere; the seam is
    relaxed as in :func:`interface_rows`. ``mirrors``: the symmetry planes ((axis, value)
    pairs) that cut the box; the centre lies on each, the layout is the part of the whole
    symmetric one inside the box, and the relaxation sees the mirror images. Returns
    (x, inside)."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    center = np.asarray(center, float)
    for a, v in mirrors:
        if abs(center[a] - v) > 1e-9 * max(R, dx):
            raise ConfigError(f"sphere_rows: the centre {tuple(center)} must lie on the "
                              f"symmetry plane {'xyz'[a]} = {v}")
    pts, radii = [], []
    for k in range(rows):
        for sgn in (1.0, -1.0):
            r = R + sgn * (k + 0.5) * dx
            if r > 0.25 * dx:
                pts.append(shell_points(center, r, dx))
                radii.append(np.full(len(pts[-1]), r))
    lat = lattice(lo, hi, dx)
    d_lat = np.linalg.norm(lat - center, axis=1) - R
    far = lat[np.abs(d_lat) >= rows * dx]
    x = np.concatenate(pts + [far])
    shell_r = np.concatenate(radii + [np.full(len(far), np.nan)])
    inside_box = np.all((x > lo) & (x < hi), axis=1)
    x, shell_r = x[inside_box], shell_r[inside_box]
    if relax:
        from .physics.shifting import fickian_relax
        # the shells even out along themselves, the seam with the lattice freely; the
        # particles within 3 dx of a wall (not a symmetry plane) stay
        d = np.abs(np.linalg.norm(x - center, axis=1) - R)
        wall = np.full(len(x), np.inf)
        for a in range(lo.size):
            for v in (lo[a], hi[a]):
                if not any(ma == a and abs(mv - v) < 1e-9 * dx for ma, mv in mirrors):
                    wall = np.minimum(wall, np.abs(x[:, a] - v))
        move = np.flatnonzero((wall > 3.0 * dx) & (d < (rows + 2.0) * dx))
        x = fickian_relax(x, move, dx, mirrors=tuple(mirrors),
                          shells=(center, shell_r[move]))
        x = x[np.all((x > lo) & (x < hi), axis=1)]
    return x, np.linalg.norm(x - center, axis=1) < R
