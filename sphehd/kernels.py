"""SPH smoothing kernels: W(r, h) and its radial derivative dW/dr.

Both kernels have compact support of radius 2h (q = r/h <= 2).

* Wendland C2 (default; thesis eq. 2.32, Wendland 1995, Dehnen & Aly 2012):
  W = C_w / h^d (1 - q/2)^4 (1 + 2 q), C_w = 3/4, 7/(4 pi), 21/(16 pi) for d = 1, 2, 3.
  dW/dr = C_w / h^(d+1) (-5 q) (1 - q/2)^3 (the thesis omits the 1/h; SPEC 2).
* Cubic B-spline (Monaghan & Lattanzio 1985; first paper, eq. 6):
  W = C_c / h^d {1 - 1.5 q^2 + 0.75 q^3 (q < 1); 0.25 (2 - q)^3 (1 <= q < 2)},
  C_c = 2/3, 10/(7 pi), 1/pi for d = 1, 2, 3.

Kernels are selected by an integer code (``WENDLAND_C2`` or ``CUBIC_SPLINE``) so
that jitted loops never receive Python objects (DESIGN principle 6).

Default h/dx = 1.5 (support 3 dx, about 28 neighbours in 2D): the thesis uses
h = 1.6 dx with the cubic spline; Wendland C2 is free of the pairing instability
at this neighbour count (Dehnen & Aly 2012) and 1.5 keeps the neighbour count,
and so the step cost, about 12 % lower than 1.6.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

WENDLAND_C2 = 0
CUBIC_SPLINE = 1
KERNEL_CODES = {"wendland": WENDLAND_C2, "cubic": CUBIC_SPLINE}
SUPPORT = 2.0  # support radius in units of h, both kernels


@njit(cache=True, inline="always")
def _norm(kind, dim):
    if kind == WENDLAND_C2:
        if dim == 1:
            return 0.75
        elif dim == 2:
            return 7.0 / (4.0 * math.pi)
        return 21.0 / (16.0 * math.pi)
    if dim == 1:
        return 2.0 / 3.0
    elif dim == 2:
        return 10.0 / (7.0 * math.pi)
    return 1.0 / math.pi


@njit(cache=True, inline="always")
def kernel_w(kind, r, h, dim):
    """Kernel value W(r, h) in ``dim`` dimensions."""
    inv_h, cw, _ = kernel_consts(kind, h, dim)
    return w_of_q(kind, r * inv_h, cw)


@njit(cache=True, inline="always")
def kernel_dwdr(kind, r, h, dim):
    """Radial derivative dW/dr (<= 0) in ``dim`` dimensions: r F(r)."""
    return r * kernel_F(kind, r, h, dim)


@njit(cache=True, inline="always")
def kernel_F(kind, r, h, dim):
    """F(r) = (dW/dr) / r (<= 0), the pair factor of every gradient and Laplacian sum
    (grad_i W_ij = F_ij x_ij). For Wendland C2 and the inner cubic branch it is written
    without the division, so it is finite at r = 0 (coincident points)."""
    inv_h, _, cf = kernel_consts(kind, h, dim)
    return F_of_q(kind, r * inv_h, cf)


@njit(cache=True, inline="always")
def kernel_consts(kind, h, dim):
    """(1/h, C/h^dim, C/h^(dim+2)) for :func:`w_of_q` and :func:`F_of_q`: pair loops
    compute them once, not per pair (``h**dim`` with a run-time ``dim`` is a pow call;
    W over 1.5M pairs took 4.3 ms with it and 1.8 ms without)."""
    c = _norm(kind, dim)
    return 1.0 / h, c / h**dim, c / h ** (dim + 2)


@njit(cache=True, inline="always")
def w_of_q(kind, q, cw):
    """W at q = r/h with ``cw = C/h^dim`` (:func:`kernel_w`)."""
    if q >= 2.0:
        return 0.0
    if kind == WENDLAND_C2:
        t = 1.0 - 0.5 * q
        t2 = t * t
        return cw * t2 * t2 * (1.0 + 2.0 * q)
    if q < 1.0:
        return cw * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
    t = 2.0 - q
    return cw * 0.25 * t * t * t


@njit(cache=True, inline="always")
def F_of_q(kind, q, cf):
    """(dW/dr)/r at q = r/h with ``cf = C/h^(dim+2)`` (:func:`kernel_F`)."""
    if q >= 2.0:
        return 0.0
    if kind == WENDLAND_C2:
        t = 1.0 - 0.5 * q
        return cf * (-5.0) * t * t * t
    if q < 1.0:
        return cf * (-3.0 + 2.25 * q)
    t = 2.0 - q
    return cf * (-0.75) * t * t / q


@njit(cache=True)
def _kernel_array(kind, r, h, dim, pair_factor):
    """W (or F with ``pair_factor``) at every r of a flat array."""
    out = np.empty(r.size)
    for i in range(r.size):
        out[i] = kernel_F(kind, r[i], h, dim) if pair_factor else kernel_w(kind, r[i], h, dim)
    return out


def w(r, h, dim=2, kernel="wendland"):
    """Vectorised W(r, h) for NumPy arrays (tests, plotting, diagnostics)."""
    kind = KERNEL_CODES[kernel]
    r = np.asarray(r, dtype=np.float64)
    return _kernel_array(kind, np.ascontiguousarray(r.ravel()), float(h), int(dim),
                         False).reshape(r.shape)


def F(r, h, dim=2, kernel="wendland"):
    """Vectorised F(r) = (dW/dr) / r for NumPy arrays (the pair factor, finite at r = 0)."""
    r = np.asarray(r, dtype=np.float64)
    return _kernel_array(KERNEL_CODES[kernel], np.ascontiguousarray(r.ravel()), float(h),
                         int(dim), True).reshape(r.shape)


def dwdr(r, h, dim=2, kernel="wendland"):
    """Vectorised dW/dr for NumPy arrays (tests, plotting)."""
    kind = KERNEL_CODES[kernel]
    r = np.asarray(r, dtype=np.float64)
    return np.vectorize(lambda x: kernel_dwdr(kind, x, h, dim))(r)
