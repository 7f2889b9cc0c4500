"""SPH differential operators on a CSR neighbour list (arrays in, arrays out).

All loops are ``prange`` over rows writing only row ``i`` (gather). Columns index the
extended set (fluid + ghosts); field arrays passed here are extended arrays.

* Difference gradient (SPEC 2): grad f_i = sum_j V_j (f_j - f_i) grad_i W_ij with
  grad_i W_ij = dW/dr (x_i - x_j)/r_ij; optionally multiplied by the Bonet & Lok (1999)
  correction matrix B_i^-1, B_i = sum_j V_j grad_i W_ij (x_j - x_i)^T, which makes the
  gradient of a linear field exact wherever B_i is invertible.
* Divergence: div v_i = sum_j V_j (v_j - v_i) . grad_i W_ij (same correction).
* Laplacian-type operator for div(a grad f) (Morris, Fox & Zhu 1997; Hu & Adams 2006):
  L_i(f) = (1/V_i) sum_j (V_i^2 + V_j^2) a~_ij (f_i - f_j) F_ij, F_ij = (dW/dr)/r_ij < 0,
  a~_ij = 2 a_i a_j / (a_i + a_j) (harmonic mean, required across interfaces: thesis 2.2.1).
  On a uniform lattice it reduces to 2 a sum_j V_j (f_i - f_j) F_ij, exact for quadratics.
* Weighted gradient G_i(f; a) = (1/V_i) sum_j (V_i^2 + V_j^2) (a~_ij / 2) (f_j - f_i) grad_i W_ij:
  with a = 1/rho this is the Hu & Adams (2006) inter-particle pressure force with the
  density-weighted pressure p~_ij = (rho_j p_i + rho_i p_j)/(rho_i + rho_j), written in
  difference form (the term p_i sum_j (V_i^2 + V_j^2) grad W_ij, zero on a regular lattice,
  is dropped) so that adding a constant to p changes nothing. It uses the same harmonic
  coefficient as the PPE, so the projection is consistent across density jumps.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .kernels import kernel_consts, w_of_q


@njit(parallel=True, cache=True)
def sum_kernel_r(ptr, col, x_all, n, w0, h, kind, dim):
    """sum_j W(r_ij) including the self term ``w0 = W(0)``."""
    out = np.empty(n)
    inv_h, cw, _ = kernel_consts(kind, h, dim)
    for i in prange(n):
        s = w0
        for k in range(ptr[i], ptr[i + 1]):
            s += w_of_q(kind, pair_r(x_all, i, col[k]) * inv_h, cw)
        out[i] = s
    return out


@njit(cache=True, inline="always")
def pair_r2(x_all, i, j):
    """|x_i - x_j|^2. The neighbour list stores no pair vectors (16 + 8 bytes per pair
    for x_ij and r_ij): the pair loops take them from the positions, which was also
    faster (a 2D gradient at 58k: 1.80 ms with stored x_ij, r_ij; 1.18 ms without)."""
    if x_all.shape[1] == 2:
        t0 = x_all[i, 0] - x_all[j, 0]
        t1 = x_all[i, 1] - x_all[j, 1]
        return t0 * t0 + t1 * t1
    s = 0.0
    for a in range(x_all.shape[1]):
        t = x_all[i, a] - x_all[j, a]
        s += t * t
    return s


@njit(cache=True, inline="always")
def pair_r(x_all, i, j):
    return np.sqrt(pair_r2(x_all, i, j))


@njit(cache=True, inline="always")
def _inv_small(B, out):
    """Invert a 1x1, 2x2 or 3x3 matrix into ``out``; identity if (near) singular."""
    dim = B.shape[0]
    if dim == 1:
        if abs(B[0, 0]) > 1e-12:
            out[0, 0] = 1.0 / B[0, 0]
        else:
            out[0, 0] = 1.0
        return
    if dim == 2:
        det = B[0, 0] * B[1, 1] - B[0, 1] * B[1, 0]
        tr = abs(B[0, 0]) + abs(B[1, 1])
        if abs(det) <= 1e-6 * tr * tr or tr == 0.0:
            out[0, 0] = 1.0; out[1, 1] = 1.0; out[0, 1] = 0.0; out[1, 0] = 0.0
            return
        out[0, 0] = B[1, 1] / det
        out[1, 1] = B[0, 0] / det
        out[0, 1] = -B[0, 1] / det
        out[1, 0] = -B[1, 0] / det
        return
    c00 = B[1, 1] * B[2, 2] - B[1, 2] * B[2, 1]
    c01 = B[1, 2] * B[2, 0] - B[1, 0] * B[2, 2]
    c02 = B[1, 0] * B[2, 1] - B[1, 1] * B[2, 0]
    det = B[0, 0] * c00 + B[0, 1] * c01 + B[0, 2] * c02
    tr = abs(B[0, 0]) + abs(B[1, 1]) + abs(B[2, 2])
    if abs(det) <= 1e-6 * tr * tr * tr or tr == 0.0:
        for a in range(3):
            for b in range(3):
                out[a, b] = 1.0 if a == b else 0.0
        return
    out[0, 0] = c00 / det
    out[1, 0] = c01 / det
    out[2, 0] = c02 / det
    out[0, 1] = (B[0, 2] * B[2, 1] - B[0, 1] * B[2, 2]) / det
    out[1, 1] = (B[0, 0] * B[2, 2] - B[0, 2] * B[2, 0]) / det
    out[2, 1] = (B[0, 1] * B[2, 0] - B[0, 0] * B[2, 1]) / det
    out[0, 2] = (B[0, 1] * B[1, 2] - B[0, 2] * B[1, 1]) / det
    out[1, 2] = (B[0, 2] * B[1, 0] - B[0, 0] * B[1, 2]) / det
    out[2, 2] = (B[0, 0] * B[1, 1] - B[0, 1] * B[1, 0]) / det


@njit(cache=True, inline="always")
def store_corrected(Linv, i, g, use_corr, out):
    """out[i] = Linv[i] @ g (Bonet-Lok corrected) or g."""
    dim = g.shape[0]
    for a in range(dim):
        if use_corr:
            s = 0.0
            for b in range(dim):
                s += Linv[i, a, b] * g[b]
            out[i, a] = s
        else:
            out[i, a] = g[a]


@njit(cache=True, inline="always")
def store_corrected_2d(Linv, i, g0, g1, use_corr, out):
    """out[i] = Linv[i] @ (g0, g1) (Bonet-Lok corrected) or (g0, g1): the 2D paths."""
    if use_corr:
        out[i, 0] = Linv[i, 0, 0] * g0 + Linv[i, 0, 1] * g1
        out[i, 1] = Linv[i, 1, 0] * g0 + Linv[i, 1, 1] * g1
    else:
        out[i, 0] = g0
        out[i, 1] = g1


def correction_matrices(ptr, col, x_all, Fij, vol_all, n):
    """Bonet-Lok matrices B_i^-1, shape (n, dim, dim)."""
    if x_all.shape[1] == 2:
        return _correction_matrices_2d(ptr, col, x_all, Fij, vol_all, n)
    return _correction_matrices_nd(ptr, col, x_all, Fij, vol_all, n)


@njit(parallel=True, cache=True)
def _correction_matrices_2d(ptr, col, x_all, Fij, vol_all, n):
    """2D path of :func:`correction_matrices`: scalar accumulators, same sums and order."""
    out = np.empty((n, 2, 2))
    for i in prange(n):
        b00 = 0.0
        b01 = 0.0
        b10 = 0.0
        b11 = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            f = vol_all[j] * Fij[k]
            d0 = (x_all[i, 0] - x_all[col[k], 0])
            d1 = (x_all[i, 1] - x_all[col[k], 1])
            b00 -= f * d0 * d0
            b01 -= f * d0 * d1
            b10 -= f * d1 * d0
            b11 -= f * d1 * d1
        det = b00 * b11 - b01 * b10
        tr = abs(b00) + abs(b11)
        if abs(det) <= 1e-6 * tr * tr or tr == 0.0:
            out[i, 0, 0] = 1.0
            out[i, 1, 1] = 1.0
            out[i, 0, 1] = 0.0
            out[i, 1, 0] = 0.0
        else:
            out[i, 0, 0] = b11 / det
            out[i, 1, 1] = b00 / det
            out[i, 0, 1] = -b01 / det
            out[i, 1, 0] = -b10 / det
    return out


@njit(parallel=True, cache=True)
def _correction_matrices_nd(ptr, col, x_all, Fij, vol_all, n):
    dim = x_all.shape[1]
    out = np.empty((n, dim, dim))
    for i in prange(n):
        B = np.zeros((dim, dim))
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            f = vol_all[j] * Fij[k]
            for a in range(dim):
                for b in range(dim):
                    # grad_i W_ij (a) times (x_j - x_i)(b) = f dx_a * (-dx_b)
                    B[a, b] -= f * (x_all[i, a] - x_all[col[k], a]) * (x_all[i, b] - x_all[col[k], b])
        _inv_small(B, out[i])
    return out


def gradient(ptr, col, x_all, Fij, f_all, vol_all, n, Linv, use_corr):
    """Difference gradient of the scalar ``f_all``; shape (n, dim)."""
    if x_all.shape[1] == 2:
        return _gradient_2d(ptr, col, x_all, Fij, f_all, vol_all, n, Linv, use_corr)
    return _gradient_nd(ptr, col, x_all, Fij, f_all, vol_all, n, Linv, use_corr)


@njit(parallel=True, cache=True)
def _gradient_2d(ptr, col, x_all, Fij, f_all, vol_all, n, Linv, use_corr):
    """2D path of :func:`gradient`: scalar accumulators, the same sums in the same order."""
    out = np.zeros((n, 2))
    for i in prange(n):
        g0 = 0.0
        g1 = 0.0
        fi = f_all[i]
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            f = vol_all[j] * (f_all[j] - fi) * Fij[k]
            g0 += f * (x_all[i, 0] - x_all[col[k], 0])
            g1 += f * (x_all[i, 1] - x_all[col[k], 1])
        store_corrected_2d(Linv, i, g0, g1, use_corr, out)
    return out


@njit(parallel=True, cache=True)
def _gradient_nd(ptr, col, x_all, Fij, f_all, vol_all, n, Linv, use_corr):
    dim = x_all.shape[1]
    out = np.zeros((n, dim))
    for i in prange(n):
        g = np.zeros(dim)
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            f = vol_all[j] * (f_all[j] - f_all[i]) * Fij[k]
            for a in range(dim):
                g[a] += f * (x_all[i, a] - x_all[col[k], a])
        store_corrected(Linv, i, g, use_corr, out)
    return out


@njit(parallel=True, cache=True)
def gradient_same_phase_2d(ptr, col, x_all, Fij, f_all, vol_all, phase_all, rows, base):
    """One-sided corrected gradient: on the ``rows`` (e.g. the band where a material
    property jumps) the Bonet-Lok corrected difference gradient of ``f_all`` over the
    neighbours of the row's own phase only, with its own correction matrix, so a field
    whose gradient jumps at the interface (the potential: E_n jumps by the ratio of the
    conductivities) keeps each phase's value up to the interface instead of being
    averaged across it over the kernel support. A row with a degenerate one-sided
    support (det B below 1e-6 tr(B)^2) keeps ``base`` (the full gradient); so do rows
    outside ``rows``. 2D; shape (n, 2)."""
    n = base.shape[0]
    out = np.empty((n, 2))
    for i in prange(n):
        out[i, 0] = base[i, 0]
        out[i, 1] = base[i, 1]
        if not rows[i]:
            continue
        b00 = 0.0
        b01 = 0.0
        b10 = 0.0
        b11 = 0.0
        g0 = 0.0
        g1 = 0.0
        fi = f_all[i]
        pi = phase_all[i]
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            if phase_all[j] != pi:
                continue
            w = vol_all[j] * Fij[k]
            d0 = x_all[i, 0] - x_all[j, 0]
            d1 = x_all[i, 1] - x_all[j, 1]
            b00 -= w * d0 * d0
            b01 -= w * d0 * d1
            b10 -= w * d1 * d0
            b11 -= w * d1 * d1
            f = w * (f_all[j] - fi)
            g0 += f * d0
            g1 += f * d1
        det = b00 * b11 - b01 * b10
        tr = abs(b00) + abs(b11)
        if tr == 0.0 or abs(det) <= 1e-6 * tr * tr:
            continue
        out[i, 0] = (b11 * g0 - b01 * g1) / det
        out[i, 1] = (-b10 * g0 + b00 * g1) / det
    return out


def divergence(ptr, col, x_all, Fij, v_all, vol_all, n, Linv, use_corr):
    """Difference divergence of the vector field ``v_all`` (n_all, dim); shape (n,)."""
    if x_all.shape[1] == 2:
        return _divergence_2d(ptr, col, x_all, Fij, v_all, vol_all, n, Linv, use_corr)
    return _divergence_nd(ptr, col, x_all, Fij, v_all, vol_all, n, Linv, use_corr)


@njit(parallel=True, cache=True)
def _divergence_2d(ptr, col, x_all, Fij, v_all, vol_all, n, Linv, use_corr):
    """2D path of :func:`divergence`: scalar accumulators, the same sums in the same order."""
    out = np.zeros(n)
    for i in prange(n):
        g00 = 0.0
        g01 = 0.0
        g10 = 0.0
        g11 = 0.0
        vi0 = v_all[i, 0]
        vi1 = v_all[i, 1]
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            f = vol_all[j] * Fij[k]
            d0 = v_all[j, 0] - vi0
            d1 = v_all[j, 1] - vi1
            g00 += f * (x_all[i, 0] - x_all[col[k], 0]) * d0
            g01 += f * (x_all[i, 0] - x_all[col[k], 0]) * d1
            g10 += f * (x_all[i, 1] - x_all[col[k], 1]) * d0
            g11 += f * (x_all[i, 1] - x_all[col[k], 1]) * d1
        if use_corr:
            # sum_a sum_b Linv[a, b] G[b, a], a then b
            out[i] = Linv[i, 0, 0] * g00 + Linv[i, 0, 1] * g10 + Linv[i, 1, 0] * g01 \
                + Linv[i, 1, 1] * g11
        else:
            out[i] = g00 + g11
    return out


@njit(parallel=True, cache=True)
def _divergence_nd(ptr, col, x_all, Fij, v_all, vol_all, n, Linv, use_corr):
    dim = x_all.shape[1]
    out = np.zeros(n)
    for i in prange(n):
        G = np.zeros((dim, dim))  # G[a, b] = sum V_j (v_j,b - v_i,b) dW_a
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            f = vol_all[j] * Fij[k]
            for a in range(dim):
                for b in range(dim):
                    G[a, b] += f * (x_all[i, a] - x_all[col[k], a]) * (v_all[j, b] - v_all[i, b])
        s = 0.0
        if use_corr:
            for a in range(dim):
                for b in range(dim):
                    s += Linv[i, a, b] * G[b, a]
        else:
            for a in range(dim):
                s += G[a, a]
        out[i] = s
    return out


@njit(parallel=True, cache=True)
def laplacian(ptr, col, x_all, Fij, f_all, vol_all, a_all, n, dim, normalize):
    """L_i(f) for every column of ``f_all`` (n_all, ncomp) with harmonic means of ``a``.

    With ``normalize`` each row is divided by its second-moment sum
    m_i = -(1/d) (1/V_i) sum_j (V_i^2 + V_j^2)/2 F_ij r_ij^2 (1 in the continuum), which
    removes the kernel-sum quadrature error (0.8 % on a lattice at h = 1.5 dx) so that
    quadratic fields are exact on a lattice (Schwaiger 2008 style renormalisation). The
    PPE matrix is not normalised (that would break its symmetry).
    """
    ncomp = f_all.shape[1]
    out = np.zeros((n, ncomp))
    for i in prange(n):
        vi2 = vol_all[i] * vol_all[i]
        mom = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            aij = 2.0 * a_all[i] * a_all[j] / (a_all[i] + a_all[j])
            vv = vi2 + vol_all[j] * vol_all[j]
            fij = Fij[k]
            wgt = vv * aij * fij
            mom -= 0.5 * vv * fij * pair_r2(x_all, i, j)
            for c in range(ncomp):
                out[i, c] += wgt * (f_all[i, c] - f_all[j, c])
        scale = vol_all[i]
        if normalize and mom > 0.0:
            scale = mom / dim
        for c in range(ncomp):
            out[i, c] /= scale
    return out


@njit(parallel=True, cache=True)
def moment_ratio(ptr, col, x_all, Fij, vol_all, n, dim):
    """Per row, V_i / (m_i / d) with m_i the second-moment sum of :func:`laplacian`: the
    factor by which its ``normalize`` option rescales row i (1.008 on a lattice at
    h = 1.5 dx)."""
    out = np.empty(n)
    for i in prange(n):
        vi2 = vol_all[i] * vol_all[i]
        mom = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            mom -= 0.5 * (vi2 + vol_all[j] * vol_all[j]) * Fij[k] * pair_r2(x_all, i, j)
        out[i] = dim * vol_all[i] / mom if mom > 0.0 else 1.0
    return out


def weighted_gradient(ptr, col, x_all, Fij, f_all, vol_all, a_all, n, Linv, use_corr):
    """G_i(f; a), the pressure-force gradient (module docstring); shape (n, dim)."""
    if x_all.shape[1] == 2:
        return _weighted_gradient_2d(ptr, col, x_all, Fij, f_all, vol_all, a_all, n, Linv,
                                     use_corr)
    return _weighted_gradient_nd(ptr, col, x_all, Fij, f_all, vol_all, a_all, n, Linv,
                                 use_corr)


@njit(parallel=True, cache=True)
def _weighted_gradient_2d(ptr, col, x_all, Fij, f_all, vol_all, a_all, n, Linv, use_corr):
    out = np.empty((n, 2))
    for i in prange(n):
        vi2 = vol_all[i] * vol_all[i]
        ai = a_all[i]
        fi = f_all[i]
        g0 = 0.0
        g1 = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            aij = ai * a_all[j] / (ai + a_all[j])  # half the harmonic mean
            f = (vi2 + vol_all[j] * vol_all[j]) * aij * (f_all[j] - fi) * Fij[k]
            g0 += f * (x_all[i, 0] - x_all[col[k], 0])
            g1 += f * (x_all[i, 1] - x_all[col[k], 1])
        g0 /= vol_all[i]
        g1 /= vol_all[i]
        store_corrected_2d(Linv, i, g0, g1, use_corr, out)
    return out


@njit(parallel=True, cache=True)
def _weighted_gradient_nd(ptr, col, x_all, Fij, f_all, vol_all, a_all, n, Linv, use_corr):
    dim = x_all.shape[1]
    out = np.zeros((n, dim))
    for i in prange(n):
        vi2 = vol_all[i] * vol_all[i]
        g = np.zeros(dim)
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            aij = a_all[i] * a_all[j] / (a_all[i] + a_all[j])  # half the harmonic mean
            f = (vi2 + vol_all[j] * vol_all[j]) * aij * (f_all[j] - f_all[i]) * Fij[k]
            for a in range(dim):
                g[a] += f * (x_all[i, a] - x_all[col[k], a])
        for a in range(dim):
            g[a] /= vol_all[i]
        store_corrected(Linv, i, g, use_corr, out)
    return out


@njit(parallel=True, cache=True)
def _laplacian_pattern(ptr, col, src_all, n):
    """Sparsity pattern of the folded Laplacian: row i holds i and the sources of its
    neighbours without duplicates. Returns (indices, indptr, pos, dpos): entry k of the
    neighbour list adds into data[pos[k]], the diagonal into data[dpos[i]].

    A row whose neighbours are all fluid particles has no duplicate to fold: it is
    i followed by its neighbours in the neighbour list's order (not sorted). A row
    with a ghost neighbour is folded: its (source << 16 | slot) keys are insertion-
    sorted in a scratch buffer of its chunk of rows and merged, so it comes sorted. The
    matrix rows are then not all sorted (building and sorting every row took 7.3 ms of
    the 58k ``ehd_drop`` step; without the sort for the fluid rows 2 ms)."""
    nnz = ptr[n]
    rowlen = np.empty(n, dtype=np.int64)
    ghostrow = np.zeros(n, dtype=np.bool_)
    tcol = np.empty(nnz + n, dtype=np.int32)     # unique columns of row i at ptr[i] + i
    loc = np.empty(nnz + n, dtype=np.int32)      # slot -> index among the unique columns
    maxlen = 0
    for i in range(n):
        maxlen = max(maxlen, ptr[i + 1] - ptr[i] + 1)
    if maxlen >= 65536:
        raise ValueError("more than 65535 neighbours in a row")
    nchunk = max(1, min(n, 512))
    for ch in prange(nchunk):
        keys = np.empty(maxlen, dtype=np.int64)
        for i in range(ch * n // nchunk, (ch + 1) * n // nchunk):
            m = ptr[i + 1] - ptr[i] + 1
            g = False
            for k in range(ptr[i], ptr[i + 1]):
                g |= col[k] >= n
            if not g:
                rowlen[i] = m
                continue
            ghostrow[i] = True
            base = ptr[i] + i
            keys[0] = i << 16
            for k in range(ptr[i], ptr[i + 1]):
                keys[1 + k - ptr[i]] = (np.int64(src_all[col[k]]) << 16) | (1 + k - ptr[i])
            for a in range(1, m):
                v = keys[a]
                b = a - 1
                while b >= 0 and keys[b] > v:
                    keys[b + 1] = keys[b]
                    b -= 1
                keys[b + 1] = v
            w = 0
            tcol[base] = keys[0] >> 16
            loc[base + (keys[0] & 0xFFFF)] = 0
            for a in range(1, m):
                c = keys[a] >> 16
                if c != tcol[base + w]:
                    w += 1
                    tcol[base + w] = c
                loc[base + (keys[a] & 0xFFFF)] = w
            rowlen[i] = w + 1
    indptr = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        indptr[i + 1] = indptr[i] + rowlen[i]
    if indptr[n] >= 2**31:
        raise ValueError("more than 2^31 matrix entries")
    indices = np.empty(indptr[n], dtype=np.int32)
    pos = np.empty(nnz, dtype=np.uint32)
    dpos = np.empty(n, dtype=np.int64)
    for i in prange(n):
        start = indptr[i]
        if not ghostrow[i]:
            indices[start] = i
            dpos[i] = start
            for k in range(ptr[i], ptr[i + 1]):
                t = start + 1 + k - ptr[i]
                indices[t] = col[k]
                pos[k] = t
            continue
        base = ptr[i] + i
        for a in range(rowlen[i]):
            indices[start + a] = tcol[base + a]
        dpos[i] = start + loc[base]
        for k in range(ptr[i], ptr[i + 1]):
            pos[k] = start + loc[base + 1 + k - ptr[i]]
    return indices, indptr, pos, dpos


@njit(parallel=True, cache=True)
def _laplacian_values(ptr, col, Fij, vol_all, a_all, sign_all, offset_all, n,
                      indptr, pos, dpos):
    data = np.empty(indptr[n])
    rhs_extra = np.empty(n)
    for i in prange(n):
        for a in range(indptr[i], indptr[i + 1]):
            data[a] = 0.0
        vi2 = vol_all[i] * vol_all[i]
        diag = 0.0
        extra = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            aij = 2.0 * a_all[i] * a_all[j] / (a_all[i] + a_all[j])
            wgt = (vi2 + vol_all[j] * vol_all[j]) * aij * Fij[k]   # < 0
            diag -= wgt
            data[pos[k]] += wgt * sign_all[j]
            extra += wgt * offset_all[j]
        data[dpos[i]] += diag
        rhs_extra[i] = extra
    return data, rhs_extra


def assemble_laplacian(ptr, col, Fij, vol_all, a_all, src_all, sign_all, offset_all, n,
                       cache=None):
    """CSR arrays of A = -V_i L_i (symmetric positive semi-definite) with ghosts folded in.

    A ghost value is ``sign * f_src + offset``: its weight goes into its source's column
    with that sign, and the constant part into ``rhs_extra`` (SPEC 3-4). The system
    L(f) = g becomes ``A f = -(V g) - rhs_extra``. Duplicate columns (a ghost whose source
    is also a neighbour, or the row itself) are summed; the rows are not all sorted
    (:func:`_laplacian_pattern`). ``indices`` and ``indptr`` are shared by every matrix
    of the step and read-only, so nothing can sort one matrix in place under another.

    The pattern depends only on the neighbour list and the ghosts' sources; with a
    ``cache`` dict (the neighbour list's ``patterns``) it is built once per step and
    shared by every Laplacian of the step (PPE, potential, implicit heat and viscosity):
    on the 58k ``ehd_drop`` step the PPE and potential assemblies went from 22 and 16 ms
    to about 7 each. Returns ``(data, indices, indptr, rhs_extra)``.
    """
    pat = None
    if cache is not None:
        hit = cache.get("laplacian")
        if hit is not None and hit[0] is src_all and hit[1] is ptr:
            pat = hit[2]
    if pat is None:
        pat = _laplacian_pattern(ptr, col, src_all, n)
        for arr in pat[:2]:
            arr.flags.writeable = False
        if cache is not None:
            cache["laplacian"] = (src_all, ptr, pat)
    indices, indptr, pos, dpos = pat
    data, extra = _laplacian_values(ptr, col, Fij, vol_all, a_all, sign_all, offset_all, n,
                                    indptr, pos, dpos)
    return data, indices, indptr, extra


def backward_euler_system(nl, vol_all, a_all, src_all, ghost_sign, ghost_offset, diag, dim):
    """(A, extra, d) of the backward-Euler Helmholtz system diag f - V L(f; a) = rhs with
    the ghosts of ``f`` (per-ghost ``ghost_sign``, ``ghost_offset``) folded in and L
    renormalised row by row as the explicit :func:`laplacian` (``normalize``): row i,
    divided by its renormalisation factor s_i (:func:`moment_ratio`), reads
    (diag_i / s_i) f_i - K_i f = rhs_i / s_i with K the symmetric unnormalised operator,
    so A = K + diag(d), d = diag / s, is SPD and the caller's right-hand side is
    ``d * f_old - extra``. (Measured on V8 at 40, D at t = 1 s with the implicit viscous
    step at the explicit run's dt: 0.0126 with one median factor for all rows, 0.0131
    with the row factors, 0.0141 explicit; the rest is backward Euler's lag. Session 7.)
    Used by the implicit heat and viscous steps."""
    import scipy.sparse as sp

    from .linalg import csr_from_arrays
    n = nl.n
    sign_all = np.concatenate([np.ones(n), ghost_sign])
    off_all = np.concatenate([np.zeros(n), ghost_offset])
    data, indices, indptr, extra = assemble_laplacian(nl.ptr, nl.col, nl.Fij, vol_all,
                                                      a_all, src_all, sign_all, off_all, n,
                                                      cache=nl.patterns)
    d = diag / moment_ratio(nl.ptr, nl.col, nl.x_all, nl.Fij, vol_all, n, dim)
    A = csr_from_arrays(data, indices, indptr, n) + sp.diags(d, format="csr")
    return A, extra, d


@njit(parallel=True, cache=True)
def xu_shift_sum(ptr, col, x_all, n):
    """sum_j (x_i - x_j) / r_ij^3 over neighbours (Xu, Stansby & Laurence 2009)."""
    dim = x_all.shape[1]
    out = np.empty((n, dim))
    for i in prange(n):
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            r2 = pair_r2(x_all, i, col[k])
            ir3 = 1.0 / (r2 * np.sqrt(r2))
            s0 += (x_all[i, 0] - x_all[col[k], 0]) * ir3
            if dim > 1:
                s1 += (x_all[i, 1] - x_all[col[k], 1]) * ir3
            if dim > 2:
                s2 += (x_all[i, 2] - x_all[col[k], 2]) * ir3
        out[i, 0] = s0
        if dim > 1:
            out[i, 1] = s1
        if dim > 2:
            out[i, 2] = s2
    return out


def max_norm(v):
    """max_i |v_i| of an (n, dim) array (0 for n = 0); NaN if any entry is NaN."""
    return _nan_max(row_norm(v))


@njit(cache=True)
def _nan_max(m):
    """max of a non-negative 1D array (0 if empty); NaN as soon as one entry is NaN."""
    best = 0.0
    for i in range(m.shape[0]):
        if not (m[i] <= best):      # also catches NaN
            best = m[i]
            if best != best:
                return best
    return best


@njit(parallel=True, cache=True)
def row_norm(v):
    """|v_i| of each row of an (n, dim) array (NumPy's ``sum(axis=1)`` over the short
    axis took about 0.6 ms at 58k rows, five times per step)."""
    n, dim = v.shape
    out = np.empty(n)
    for i in prange(n):
        s = 0.0
        for a in range(dim):
            s += v[i, a] * v[i, a]
        out[i] = np.sqrt(s)
    return out


@njit(parallel=True, cache=True)
def max_abs(a):
    """max |a_k| of a 1D array (0 for an empty one) without the temporary of
    ``np.abs(a).max()``."""
    nb = 16
    m = a.shape[0]
    part = np.zeros(nb)
    for b in prange(nb):
        best = 0.0
        for k in range(b * m // nb, (b + 1) * m // nb):
            v = abs(a[k])
            if v > best:
                best = v
        part[b] = best
    return part.max()
