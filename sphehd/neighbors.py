"""Cell-linked-list neighbour search producing a CSR neighbour list.

Rows are the ``n`` fluid particles; columns index the extended set (fluid particles
followed by their ghosts and periodic images, SPEC 3), so periodicity needs no minimum
image convention: periodic partners are present as translated copies. For each pair the
list stores the column and ``F_ij = (dW/dr)/r`` (so grad_i W_ij = F_ij x_ij); the pair
vectors x_ij = x_i - x_j and distances come from the positions ``x_all`` it keeps (the
pair loops are faster that way and a pair costs 12 bytes instead of 36). ``dx``, ``r``,
``dwdr`` and ``w`` are computed on first use (tests, diagnostics).

Algorithm, in 2D and 3D alike: points are binned into cells of side at least ``rc``
(the kernel support), x the fastest-varying cell index, sorted by cell with a stable
counting sort and copied in that order. A query scans the 3^dim cells around its own
cell: the three cells along x of each of the 3^(dim - 1) cell rows are one contiguous
run of the sorted copy. Two passes, count then fill, run in parallel and write only
their own row (gather, DESIGN principle 5); the distance test is added, not branched on.
Against scanning cell by cell through the unsorted positions: 2D at 58k particles,
count 8.8 -> 2.6 ms and fill 13.8 -> 9.9 ms; 3D at 27k on one thread, 204 -> 100 ms.
:func:`neighbors_of_points` is the same search for points that are not among the binned
ones (diagnostics, interpolation).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from .kernels import F_of_q, kernel_consts, w_of_q
from .operators import check_dim, pair_r2, stack_vector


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
    """Stable counting sort of the points by cell (cell c of coordinate d holds
    lo[d] + c cell <= x_d < lo[d] + (c + 1) cell, the outer cells clamped): (coords,
    order, start), the points of linear cell c being order[start[c]:start[c + 1]] and
    coords (n_all, dim) each point's cell."""
    n_all, dim = x_all.shape
    coords = _cells_of(x_all, lo, cell, ncell)
    cid = np.empty(n_all, dtype=np.int64)
    for i in range(n_all):
        lin = 0
        stride = 1
        for d in range(dim):
            lin += coords[i, d] * stride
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
    # O(n) (a merge sort took 3 ms at 58k)
    fill = start[:-1].copy()
    order = np.empty(n_all, dtype=np.uint32)
    for i in range(n_all):
        order[fill[cid[i]]] = i
        fill[cid[i]] += 1
    return coords, order, start


@njit(cache=True)
def _cells_of(x, lo, cell, ncell):
    """(m, dim) cell of each point, clamped to the grid."""
    m, dim = x.shape
    coords = np.empty((m, dim), dtype=np.int64)
    for i in range(m):
        for d in range(dim):
            c = int((x[i, d] - lo[d]) / cell)
            if c < 0:
                c = 0
            if c >= ncell[d]:
                c = ncell[d] - 1
            coords[i, d] = c
    return coords


@njit(cache=True, inline="always")
def _scan(xq, cq, q, xs, start, ncell, rc2, skip, cand, store, dim):
    """Number of points of the sorted copy ``xs`` closer than sqrt(rc2) to query ``q`` (in
    cell ``cq[q]``) but its own point (sorted position ``skip``, -1: none); with ``store``
    their sorted positions go to ``cand``. The test is added, not branched on: on
    disordered particles the branch was mispredicted so often that the 2D count took
    8.2 ms instead of 2.1 (40k, Taylor-Green after 300 steps)."""
    xi = stack_vector(3, np.float64)
    c0 = stack_vector(3, np.int64)
    c1 = stack_vector(3, np.int64)
    cc = stack_vector(3, np.int64)      # cell of the current run, cc[0] unused
    nrun = 1
    for d in range(dim):
        xi[d] = xq[q, d]
        c0[d] = max(cq[q, d] - 1, 0)
        c1[d] = min(cq[q, d] + 1, ncell[d] - 1)
        cc[d] = c0[d]
        if d > 0:
            nrun *= c1[d] - c0[d] + 1
    m = 0
    for t in range(nrun):
        row = 0             # linear index of cell (0, cc[1], ..., cc[dim - 1])
        stride = 1
        for d in range(1, dim):
            stride *= ncell[d - 1]
            row += cc[d] * stride
        for k in range(start[row + c0[0]], start[row + c1[0] + 1]):
            r2 = 0.0
            for d in range(dim):
                e = xi[d] - xs[k, d]
                r2 += e * e
            if store:
                cand[m] = k
                m += (r2 < rc2) & (k != skip)
            else:
                m += r2 < rc2
        for d in range(1, dim):     # next run: cc[1] fastest
            if cc[d] < c1[d]:
                cc[d] += 1
                break
            cc[d] = c0[d]
    if not store and skip >= 0:
        m -= 1              # the query's own point, at r = 0
    return m


@njit(parallel=True, cache=True)
def _count(xq, cq, own, xs, start, ncell, rc2):
    """Number of neighbours of each query (its own point ``own`` excepted; -1: none)."""
    m, dim = xq.shape
    check_dim(dim)
    counts = np.empty(m, dtype=np.int64)
    cand = np.empty(0, dtype=np.int64)      # not written
    for q in prange(m):
        if dim == 2:
            counts[q] = _scan(xq, cq, q, xs, start, ncell, rc2, own[q], cand, False, 2)
        else:
            counts[q] = _scan(xq, cq, q, xs, start, ncell, rc2, own[q], cand, False, 3)
    return counts


@njit(cache=True)
def _max_occupancy(start):
    m = 0
    for c in range(start.shape[0] - 1):
        m = max(m, start[c + 1] - start[c])
    return m


@njit(parallel=True, cache=True)
def _fill_columns(xq, cq, own, xs, order, start, ncell, rc2, ptr, col):
    """Fill pass of :func:`neighbors_of_points`: the columns only."""
    m, dim = xq.shape
    check_dim(dim)
    size = 3**dim * _max_occupancy(start) + 1
    nchunk = max(1, min(m, 512))
    for ch in prange(nchunk):
        cand = np.empty(size, dtype=np.int64)
        for q in range(ch * m // nchunk, (ch + 1) * m // nchunk):
            if dim == 2:
                c = _scan(xq, cq, q, xs, start, ncell, rc2, own[q], cand, True, 2)
            else:
                c = _scan(xq, cq, q, xs, start, ncell, rc2, own[q], cand, True, 3)
            for t in range(c):
                col[ptr[q] + t] = order[cand[t]]


@njit(cache=True, inline="always")
def _fill_row(xq, cq, i, own, xs, order, start, ncell, rc2, ptr, kind, inv_h, cw, cf, col,
              fo, w0, sumw, want_xu, xu, cand, dim):
    m = _scan(xq, cq, i, xs, start, ncell, rc2, own[i], cand, True, dim)
    xi = stack_vector(3, np.float64)
    e = stack_vector(3, np.float64)
    g = stack_vector(3, np.float64)
    for d in range(dim):
        xi[d] = xq[i, d]
        g[d] = 0.0
    c = ptr[i]
    s = w0
    for t in range(m):
        k = cand[t]
        r2 = 0.0
        for d in range(dim):
            e[d] = xi[d] - xs[k, d]
            r2 += e[d] * e[d]
        r = np.sqrt(r2)
        q = r * inv_h
        col[c] = order[k]
        fo[c] = F_of_q(kind, q, cf)
        s += w_of_q(kind, q, cw)
        if want_xu:
            ir3 = 1.0 / (r2 * r)
            for d in range(dim):
                g[d] += e[d] * ir3
        c += 1
    sumw[i] = s
    if want_xu:
        for d in range(dim):
            xu[i, d] = g[d]


@njit(parallel=True, cache=True)
def _fill(xq, cq, own, xs, order, start, ncell, rc2, ptr, h, kind, col, fo, w0, sumw,
          want_xu, xu):
    """Fill pass of :func:`build_neighbors`: the candidates in range are first collected
    without branching into a scratch list of the chunk, then written. While r_ij is at
    hand it also sums ``sumw[i] = w0 + sum_j W_ij`` and, with ``want_xu``,
    ``xu[i] = sum_j x_ij / r_ij^3`` (the density and the shifting sums: separate passes
    cost 3 ms each at 58k)."""
    n, dim = xq.shape
    check_dim(dim)
    size = 3**dim * _max_occupancy(start) + 1
    nchunk = max(1, min(n, 512))
    inv_h, cw, cf = kernel_consts(kind, h, dim)
    for ch in prange(nchunk):
        cand = np.empty(size, dtype=np.int64)
        for i in range(ch * n // nchunk, (ch + 1) * n // nchunk):
            if dim == 2:
                _fill_row(xq, cq, i, own, xs, order, start, ncell, rc2, ptr, kind, inv_h,
                          cw, cf, col, fo, w0, sumw, want_xu, xu, cand, 2)
            else:
                _fill_row(xq, cq, i, own, xs, order, start, ncell, rc2, ptr, kind, inv_h,
                          cw, cf, col, fo, w0, sumw, want_xu, xu, cand, 3)


@njit(parallel=True, cache=True)
def _kernel_of_pairs(ptr, col, x_all, n, h, kind, out):
    dim = x_all.shape[1]
    inv_h, cw, _ = kernel_consts(kind, h, dim)
    for i in prange(n):
        for k in range(ptr[i], ptr[i + 1]):
            out[k] = w_of_q(kind, np.sqrt(pair_r2(x_all, i, col[k])) * inv_h, cw)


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
    """Neighbours (r < rc, default 2h) of the first ``n`` points among all of ``x_all``
    (n_all, dim).

    With a ``workspace`` dict the output arrays are views of buffers kept there and are
    overwritten by the next call with the same workspace.
    """
    x_all = np.ascontiguousarray(x_all, dtype=np.float64)
    n_all, dim = x_all.shape
    rc = 2.0 * h if rc is None else rc
    lo, hi = _bbox(x_all)
    lo -= 1e-12
    # Cells of side >= rc: ncell = floor(span/rc) keeps every cell at least rc wide,
    # except that the last cell absorbs the remainder (clamped in _bin), which is wider.
    ncell = np.maximum(np.floor((hi - lo) / rc).astype(np.int64), 1)
    cell = float(rc)
    coords, order, start = _bin(x_all, lo, cell, ncell)
    if n_all >= 2**32:
        raise ValueError(f"{n_all} points: the neighbour list indexes with 32 bits")
    xs = _gather_rows(x_all, order)
    xq, cq = x_all[:n], coords[:n]
    own = _inverse(order)[:n]
    rc2 = rc * rc
    counts = _count(xq, cq, own, xs, start, ncell, rc2)
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=ptr[1:])
    nnz = int(ptr[-1])
    col, fo = _buffers(workspace, nnz, dim)
    sumw = np.empty(n)
    xu = np.empty((n if shift_sums else 0, dim))
    _fill(xq, cq, own, xs, order, start, ncell, rc2, ptr, h, kind, col, fo, w0, sumw,
          shift_sums, xu)
    return NeighborList(ptr=ptr, col=col, Fij=fo, x_all=x_all, sumw=sumw,
                        xu=xu if shift_sums else None, n=n, n_all=n_all, h=h,
                        kind=kind, _w_buffer=workspace)


def neighbors_of_points(points: np.ndarray, x: np.ndarray, rc: float):
    """The points of ``x`` (n, dim) closer than ``rc`` to each of ``points`` (m, dim), as
    CSR arrays ``(ptr, col)``: the neighbours of point q are ``x[col[ptr[q]:ptr[q + 1]]]``
    (int64 indices; a point of ``points`` that is also in ``x`` finds itself). The same
    search as :func:`build_neighbors` on cells of side rc from the minimum of ``x``; a
    row lists its neighbours by cell row (the last coordinate slowest), then cell along
    x, then index.

    Example: ``ptr, col = neighbors_of_points(grid, x, 2 * h)``, then
    ``np.repeat(np.arange(len(grid)), np.diff(ptr))`` gives the row of each entry.
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    points = np.ascontiguousarray(points, dtype=np.float64)
    m = points.shape[0]
    if x.shape[0] == 0 or m == 0:
        return np.zeros(m + 1, dtype=np.int64), np.empty(0, dtype=np.int64)
    if x.shape[0] >= 2**32:
        raise ValueError(f"{x.shape[0]} points: the search indexes with 32 bits")
    rc = float(rc)
    lo, hi = _bbox(x)
    ncell = ((hi - lo) / rc).astype(np.int64) + 1
    _, order, start = _bin(x, lo, rc, ncell)
    xs = _gather_rows(x, order)
    cq = _cells_of(points, lo, rc, ncell)
    own = np.full(m, -1, dtype=np.int64)
    counts = _count(points, cq, own, xs, start, ncell, rc * rc)
    ptr = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(counts, out=ptr[1:])
    col = np.empty(int(ptr[-1]), dtype=np.int64)
    _fill_columns(points, cq, own, xs, order, start, ncell, rc * rc, ptr, col)
    return ptr, col
