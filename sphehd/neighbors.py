"""Cell-linked-list neighbour search producing a CSR neighbour list.

Rows are the ``n`` fluid particles; columns index the extended set (fluid particles
followed by their ghosts and periodic images, SPEC 3), so periodicity needs no minimum
image convention: periodic partners are present as translated copies. For each pair the
list stores the column and ``F_ij = (dW/dr)/r`` (so grad_i W_ij = F_ij x_ij); the pair
vectors x_ij = x_i - x_j and distances come from the positions ``x_all`` it keeps (the
pair loops are faster that way and a pair costs 12 bytes instead of 36). ``dx``, ``r``,
``dwdr`` and ``w`` are computed on first use (tests, diagnostics).

Algorithm: points are binned into cells of side ``rc`` (the kernel support), sorted by
cell with a stable counting sort, and each row scans the 3^dim surrounding cells twice
(count, then fill) in parallel; each pass writes only its own row (gather, DESIGN
principle 5). In 2D the scan reads a cell-sorted copy of the positions, where the three
cells of a cell row are one contiguous run (count 8.8 -> 2.6 ms, fill 13.8 -> 9.9 ms at
58k particles).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from .kernels import F_of_q, kernel_consts, w_of_q


@dataclass
class NeighborList:
    """CSR neighbour list: the neighbours of row ``i`` are ``col[ptr[i]:ptr[i+1]]``."""
    ptr: np.ndarray   # (n + 1,) int64
    col: np.ndarray   # (nnz,) uint32 into the extended set (unsigned: Numba gathers
                      # x[col[k]] without a negative-index test)
    Fij: np.ndarray   # (nnz,) (dW/dr)(r_ij) / r_ij <= 0
    x_all: np.ndarray  # (n_all, dim) positions of the extended set (not copied)
    sumw: np.ndarray   # (n,) w0 + sum_j W_ij (w0 = the ``w0`` passed to the build)
    xu: np.ndarray     # (n, dim) sum_j x_ij / r_ij^3 (Xu shifting) or None
    n: int
    n_all: int
    h: float = 0.0
    kind: int = 0
    patterns: dict = field(default_factory=dict)   # per-step caches of matrix patterns
    _w: np.ndarray = None
    _w_buffer: dict = None

    def rows(self):
        """(nnz,) row index of each entry."""
        return np.repeat(np.arange(self.n), np.diff(self.ptr))

    @property
    def dx(self):
        """(nnz, dim) x_i - x_j (computed, not stored)."""
        return self.x_all[self.rows()] - self.x_all[self.col]

    @property
    def r(self):
        """(nnz,) |x_i - x_j| (computed, not stored)."""
        return np.sqrt((self.dx**2).sum(axis=1))

    @property
    def dwdr(self):
        """(nnz,) dW/dr(r_ij) = F_ij r_ij (computed, not stored)."""
        return self.Fij * self.r

    @property
    def w(self):
        """(nnz,) W(r_ij), evaluated on first use (only the density sum and the colour
        function need it; not storing it saves 8 bytes per pair, 10 % of a step's memory)."""
        if self._w is None:
            buf = self._w_buffer
            nnz = self.col.shape[0]
            if buf is not None:
                if buf.get("w") is None or buf["w"].shape[0] < nnz:
                    buf["w"] = np.empty(int(nnz * 1.2) + 16)
                out = buf["w"][:nnz]
            else:
                out = np.empty(nnz)
            _kernel_of_pairs(self.ptr, self.col, self.x_all, self.n, self.h, self.kind, out)
            self._w = out
        return self._w

    @property
    def nnz(self):
        return self.col.shape[0]


@njit(cache=True)
def _bin(x_all, lo, cell, ncell):
    n_all, dim = x_all.shape
    cid = np.empty(n_all, dtype=np.int64)
    coords = np.empty((n_all, dim), dtype=np.int64)
    for i in range(n_all):
        lin = 0
        stride = 1
        for d in range(dim):
            c = int((x_all[i, d] - lo[d]) / cell)
            if c < 0:
                c = 0
            if c >= ncell[d]:
                c = ncell[d] - 1
            coords[i, d] = c
            lin += c * stride
            stride *= ncell[d]
        cid[i] = lin
    ntot = 1
    for d in range(dim):
        ntot *= ncell[d]
    start = np.zeros(ntot + 1, dtype=np.int64)
    for i in range(n_all):
        start[cid[i] + 1] += 1
    for c in range(ntot):
        start[c + 1] += start[c]
    # stable counting sort by cell (O(n); the merge sort it replaces took 3 ms at 58k)
    fill = start[:-1].copy()
    order = np.empty(n_all, dtype=np.uint32)
    for i in range(n_all):
        order[fill[cid[i]]] = i
        fill[cid[i]] += 1
    return coords, order, start


@njit(parallel=True, cache=True)
def _count(x_all, n, coords, order, start, ncell, offsets, rc2):
    dim = x_all.shape[1]
    counts = np.zeros(n, dtype=np.int64)
    for i in prange(n):
        c = 0
        for o in range(offsets.shape[0]):
            lin = 0
            stride = 1
            ok = True
            for d in range(dim):
                cc = coords[i, d] + offsets[o, d]
                if cc < 0 or cc >= ncell[d]:
                    ok = False
                    break
                lin += cc * stride
                stride *= ncell[d]
            if not ok:
                continue
            for k in range(start[lin], start[lin + 1]):
                j = order[k]
                if j == i:
                    continue
                r2 = 0.0
                for d in range(dim):
                    t = x_all[i, d] - x_all[j, d]
                    r2 += t * t
                if r2 < rc2:
                    c += 1
        counts[i] = c
    return counts


@njit(parallel=True, cache=True)
def _fill(x_all, n, coords, order, start, ncell, offsets, rc2, ptr, h, kind, col, fo,
          w0, sumw, want_xu, xu):
    dim = x_all.shape[1]
    inv_h, cw, cf = kernel_consts(kind, h, dim)
    for i in prange(n):
        c = ptr[i]
        s = w0
        g = np.zeros(dim)
        for o in range(offsets.shape[0]):
            lin = 0
            stride = 1
            ok = True
            for d in range(dim):
                cc = coords[i, d] + offsets[o, d]
                if cc < 0 or cc >= ncell[d]:
                    ok = False
                    break
                lin += cc * stride
                stride *= ncell[d]
            if not ok:
                continue
            for k in range(start[lin], start[lin + 1]):
                j = order[k]
                if j == i:
                    continue
                r2 = 0.0
                for d in range(dim):
                    t = x_all[i, d] - x_all[j, d]
                    r2 += t * t
                if r2 < rc2:
                    r = np.sqrt(r2)
                    col[c] = j
                    fo[c] = F_of_q(kind, r * inv_h, cf)
                    s += w_of_q(kind, r * inv_h, cw)
                    if want_xu:
                        for d in range(dim):
                            g[d] += (x_all[i, d] - x_all[j, d]) / (r2 * r)
                    c += 1
        sumw[i] = s
        if want_xu:
            for d in range(dim):
                xu[i, d] = g[d]


@njit(parallel=True, cache=True)
def _kernel_of_pairs(ptr, col, x_all, n, h, kind, out):
    dim = x_all.shape[1]
    inv_h, cw, _ = kernel_consts(kind, h, dim)
    for i in prange(n):
        for k in range(ptr[i], ptr[i + 1]):
            j = col[k]
            if dim == 2:
                t0 = x_all[i, 0] - x_all[j, 0]
                t1 = x_all[i, 1] - x_all[j, 1]
                r2 = t0 * t0 + t1 * t1
            else:
                r2 = 0.0
                for d in range(dim):
                    t = x_all[i, d] - x_all[j, d]
                    r2 += t * t
            out[k] = w_of_q(kind, np.sqrt(r2) * inv_h, cw)


@njit(cache=True)
def _bbox(x):
    """(min, max) over rows; NumPy's x.min(axis=0) on an (n, 2) array took 1.25 ms at 42k."""
    dim = x.shape[1]
    lo = np.empty(dim)
    hi = np.empty(dim)
    for d in range(dim):
        lo[d] = x[0, d]
        hi[d] = x[0, d]
    for i in range(x.shape[0]):
        for d in range(dim):
            v = x[i, d]
            if v < lo[d]:
                lo[d] = v
            if v > hi[d]:
                hi[d] = v
    return lo, hi


@njit(cache=True)
def _inverse(order):
    """Position of each point in the cell-sorted order (the fill skips a row's own point
    by position, without gathering ``order``)."""
    inv = np.empty(order.shape[0], dtype=np.int64)
    for k in range(order.shape[0]):
        inv[order[k]] = k
    return inv


@njit(cache=True)
def _gather_rows(x_all, order):
    xs = np.empty_like(x_all)
    for k in range(order.shape[0]):
        for d in range(x_all.shape[1]):
            xs[k, d] = x_all[order[k], d]
    return xs


@njit(cache=True, inline="always")
def _cell_window(coords, i, ncx, ncy):
    """The 3 x 3 cells around point i's cell, clipped to the grid: (x0, x1, y0, y1)."""
    cx = coords[i, 0]
    cy = coords[i, 1]
    return max(cx - 1, 0), min(cx + 1, ncx - 1), max(cy - 1, 0), min(cy + 1, ncy - 1)


@njit(parallel=True, cache=True)
def _count_2d(x_all, xs, n, coords, order, start, ncx, ncy, rc2):
    """2D count pass. The three cells of a cell row are consecutive in the sorted
    order, so each row scans three contiguous runs of the sorted copy ``xs``. The test
    is added, not branched on: on disordered particles the branch was mispredicted so
    often that the pass took 8.2 ms instead of 2.1 (40k, Taylor-Green after 300 steps).
    The row's own point is always in range and is subtracted."""
    counts = np.zeros(n, dtype=np.int64)
    for i in prange(n):
        c = 0
        xi = x_all[i, 0]
        yi = x_all[i, 1]
        x0, x1, y0, y1 = _cell_window(coords, i, ncx, ncy)
        for yy in range(y0, y1 + 1):
            for k in range(start[yy * ncx + x0], start[yy * ncx + x1 + 1]):
                ex = xi - xs[k, 0]
                ey = yi - xs[k, 1]
                c += ex * ex + ey * ey < rc2
        counts[i] = c - 1
    return counts


@njit(parallel=True, cache=True)
def _fill_2d(x_all, xs, n, coords, inv, start, order, ncx, ncy, rc2, ptr, h, kind, col, fo,
             w0, sumw, want_xu, xu):
    """2D fill pass: the candidates in range are first collected without branching
    into a scratch list of the chunk, then written. While r_ij is at hand it also sums
    ``sumw[i] = w0 + sum_j W_ij`` and, with ``want_xu``, ``xu[i] = sum_j x_ij / r_ij^3``
    (the density and the shifting sums: separate passes cost 3 ms each at 58k)."""
    maxocc = 0
    for c in range(start.shape[0] - 1):
        maxocc = max(maxocc, start[c + 1] - start[c])
    nchunk = max(1, min(n, 512))
    inv_h, cw, cf = kernel_consts(kind, h, 2)
    for ch in prange(nchunk):
        cand = np.empty(9 * maxocc + 1, dtype=np.int64)
        for i in range(ch * n // nchunk, (ch + 1) * n // nchunk):
            xi = x_all[i, 0]
            yi = x_all[i, 1]
            x0, x1, y0, y1 = _cell_window(coords, i, ncx, ncy)
            m = 0
            for yy in range(y0, y1 + 1):
                for k in range(start[yy * ncx + x0], start[yy * ncx + x1 + 1]):
                    ex = xi - xs[k, 0]
                    ey = yi - xs[k, 1]
                    cand[m] = k
                    m += (ex * ex + ey * ey < rc2) & (k != inv[i])
            c = ptr[i]
            s = w0
            s0 = 0.0
            s1 = 0.0
            for t in range(m):
                k = cand[t]
                ex = xi - xs[k, 0]
                ey = yi - xs[k, 1]
                r2 = ex * ex + ey * ey
                r = np.sqrt(r2)
                q = r * inv_h
                col[c] = order[k]
                fo[c] = F_of_q(kind, q, cf)
                s += w_of_q(kind, q, cw)
                if want_xu:
                    ir3 = 1.0 / (r2 * r)
                    s0 += ex * ir3
                    s1 += ey * ir3
                c += 1
            sumw[i] = s
            if want_xu:
                xu[i, 0] = s0
                xu[i, 1] = s1


_OFFSETS = {dim: np.array(list(itertools.product((-1, 0, 1), repeat=dim)), dtype=np.int64)
            for dim in (1, 2, 3)}


def _buffers(workspace, nnz, dim):
    """Output arrays of length nnz, reused across steps from ``workspace`` (a dict) when
    it is given: fresh allocations of tens of MB cost more in page faults than the fill."""
    if workspace is None:
        return np.empty(nnz, dtype=np.uint32), np.empty(nnz)
    cap = workspace.get("cap", 0)
    if cap < nnz:
        cap = int(nnz * 1.2) + 16
        workspace.update(cap=cap, col=np.empty(cap, dtype=np.uint32), F=np.empty(cap))
    return workspace["col"][:nnz], workspace["F"][:nnz]


def build_neighbors(x_all: np.ndarray, n: int, h: float, kind: int, rc: float | None = None,
                    workspace: dict | None = None, w0: float = 0.0,
                    shift_sums: bool = False) -> NeighborList:
    """Neighbours (r < rc, default 2h) of the first ``n`` points among all of ``x_all``.

    With a ``workspace`` dict the output arrays are views of buffers kept there and are
    overwritten by the next call with the same workspace.
    """
    x_all = np.ascontiguousarray(x_all, dtype=np.float64)
    n_all, dim = x_all.shape
    rc = 2.0 * h if rc is None else rc
    lo, hi = _bbox(x_all)
    lo -= 1e-12
    span = hi - lo
    ncell = np.maximum(np.floor(span / rc).astype(np.int64), 1)
    cell = float(rc)
    # Cells of side >= rc: ncell = floor(span/rc) keeps every cell at least rc wide,
    # except that the last cell absorbs the remainder (clamped in _bin), which is wider.
    coords, order, start = _bin(x_all, lo, cell, ncell)
    if n_all >= 2**32:
        raise ValueError(f"{n_all} points: the neighbour list indexes with 32 bits")
    offsets = _OFFSETS[dim]
    rc2 = rc * rc
    if dim == 2:
        xs = _gather_rows(x_all, order)
        counts = _count_2d(x_all, xs, n, coords, order, start, ncell[0], ncell[1], rc2)
    else:
        counts = _count(x_all, n, coords, order, start, ncell, offsets, rc2)
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=ptr[1:])
    nnz = int(ptr[-1])
    col, fo = _buffers(workspace, nnz, dim)
    sumw = np.empty(n)
    xu = np.empty((n if shift_sums else 0, dim))
    if dim == 2:
        _fill_2d(x_all, xs, n, coords, _inverse(order), start, order, ncell[0], ncell[1], rc2,
                 ptr, h, kind, col, fo, w0, sumw, shift_sums, xu)
    else:
        _fill(x_all, n, coords, order, start, ncell, offsets, rc2, ptr, h, kind, col, fo,
              w0, sumw, shift_sums, xu)
    return NeighborList(ptr=ptr, col=col, Fij=fo, x_all=x_all, sumw=sumw,
                        xu=xu if shift_sums else None, n=n, n_all=n_all, h=h,
                        kind=kind, _w_buffer=workspace)
