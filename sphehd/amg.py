"""A parallel V-cycle on a pyamg hierarchy (SPEC 4: the preconditioner of every solve).

pyamg builds the hierarchy (Ruge-Stuben or smoothed aggregation: the levels' A, P and R);
this module applies one V-cycle of it with Numba kernels that use every core. pyamg's own
cycle runs its Gauss-Seidel sweeps and sparse products on one thread and spends part of
its time in Python (``np.linalg.norm`` three times per cycle); on the 57k-unknown PPE of
``ehd_drop`` the parallel cycle takes about half the time on 2 cores.

Row layout: each level's rows are copied once per hierarchy with the entries of the row's
own block first (columns below the row, then above), then the other blocks' entries, then
the diagonal (:func:`_split_rows`), so the sweeps test nothing per entry; the pre-smoothing
sweep starts from zero and reads only the columns below the row, and the residual after
it needs only the entries it skipped. Levels of up to ``SERIAL_ROWS`` rows run their part
of the cycle in one serial call (the parallel launches cost more than the work there).
On the 58k ``ehd_drop`` PPE this took the cycle from 4.5 to 2.4 ms.

Smoother: hybrid Gauss-Seidel (block Jacobi between ``N_BLOCKS`` contiguous row blocks,
Gauss-Seidel inside each block), one forward sweep before the coarse correction and one
backward sweep after it, as in hypre's hybrid smoothers (Yang & Henson, "Parallel
smoothers for algebraic multigrid", 2002). Couplings to other blocks read the values from
the start of the sweep, so the result does not depend on the thread count or the thread
schedule (bitwise reproducible restarts). With R = P^T, the forward/backward pair makes
the cycle a symmetric operator, so CG may use it; the smoother converges in the A-norm
because D minus the off-block couplings stays diagonally dominant for the SPH Laplacians
the code assembles.

Coarsest level: a dense pseudo-inverse with singular values below ``COARSE_RCOND`` times
the largest cut. For a singular system (the all-Neumann PPE) the coarse matrix has one
near-zero eigenvalue whose inverse (7e18 on the 14k ehd_drop PPE with NumPy's default
cut) multiplied every constant component of the residual; CG tolerated it in double
precision, but it made any perturbation of the cycle (a float32 preconditioner, tried)
diverge.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit, prange

N_BLOCKS = 16     # fixed, so results are independent of the number of threads
COARSE_RCOND = 1e-10   # coarsest level: pseudo-inverse cut (module docstring)
SERIAL_ROWS = 2048     # levels up to this size run their part of the cycle on one thread


@njit(cache=True, inline="always")
def _row_dot(indptr, indices, data, x, i):
    """sum_k A[i, k] x[k] over row i's stored entries."""
    s = 0.0
    for k in range(indptr[i], indptr[i + 1]):
        s += data[k] * x[indices[k]]
    return s


@njit(parallel=True, cache=True)
def csr_matvec(indptr, indices, data, x, out):
    """out = A x (gather: each row writes only out[i])."""
    for i in prange(out.shape[0]):
        out[i] = _row_dot(indptr, indices, data, x, i)


@njit(parallel=True, cache=True)
def _prolong_add(indptr, indices, data, e, x):
    for i in prange(x.shape[0]):
        x[i] += _row_dot(indptr, indices, data, e, i)


@njit(parallel=True, cache=True)
def _copy(src, dst):
    for i in prange(src.shape[0]):
        dst[i] = src[i]


@njit(cache=True, inline="always")
def _gs_row(indptr, indices, data, split, dinv, x, b, xold, i):
    s = b[i]
    for k in range(indptr[i], split[i]):
        s -= data[k] * x[indices[k]]
    for k in range(split[i], indptr[i + 1] - 1):
        s -= data[k] * xold[indices[k]]
    x[i] = s * dinv[i]


@njit(cache=True, inline="always")
def _gs_row_from_zero(indptr, indices, data, mid, dinv, x, b, i):
    """:func:`_gs_row` of a forward sweep that starts from x = 0: only the block's
    columns below i hold values yet (the other products are exact zeros), so the row
    stops at ``mid[i]``. Same result, half the work."""
    s = b[i]
    for k in range(indptr[i], mid[i]):
        s -= data[k] * x[indices[k]]
    x[i] = s * dinv[i]


@njit(cache=True, inline="always")
def _residual_row_after_zero_sweep(indptr, indices, data, mid, x, i):
    """b_i - (A x)_i right after :func:`_forward_gs_from_zero`: the sweep zeroed row i's
    residual over the entries it used, so what is left is minus the products with the
    entries it skipped (from ``mid[i]`` to the diagonal). Half a product, and no
    cancellation between b_i and the sum."""
    s = 0.0
    for k in range(mid[i], indptr[i + 1] - 1):
        s -= data[k] * x[indices[k]]
    return s


@njit(parallel=True, cache=True)
def _residual_after_zero_sweep(indptr, indices, data, mid, x, out):
    for i in prange(out.shape[0]):
        out[i] = _residual_row_after_zero_sweep(indptr, indices, data, mid, x, i)


@njit(parallel=True, cache=True)
def _forward_gs_from_zero(indptr, indices, data, mid, dinv, x, b, nb):
    """Forward hybrid Gauss-Seidel sweep from x = 0 (the pre-smoothing of every level);
    x need not be zeroed first: each row is written before it is read."""
    n = x.shape[0]
    for blk in prange(nb):
        for i in range(blk * n // nb, (blk + 1) * n // nb):
            _gs_row_from_zero(indptr, indices, data, mid, dinv, x, b, i)


@njit(cache=True)
def _down_serial(indptr, indices, data, mid, dinv, nb, x, b, r, rp, ri, rd, bc):
    """The part of a V-cycle level before the coarse correction, on one thread, in one
    call: the same operations in the same order as the parallel kernels (so the same
    result). Small levels pay mostly the parallel launch of six kernels otherwise."""
    n = x.shape[0]
    for blk in range(nb):
        for i in range(blk * n // nb, (blk + 1) * n // nb):
            _gs_row_from_zero(indptr, indices, data, mid, dinv, x, b, i)
    for i in range(n):
        r[i] = _residual_row_after_zero_sweep(indptr, indices, data, mid, x, i)
    for i in range(bc.shape[0]):
        bc[i] = _row_dot(rp, ri, rd, r, i)


@njit(cache=True)
def _up_serial(indptr, indices, data, split, dinv, nb, x, b, xold, pp, pi, pd, xc):
    """The part of a V-cycle level after the coarse correction (see :func:`_down_serial`)."""
    n = x.shape[0]
    for i in range(n):
        x[i] += _row_dot(pp, pi, pd, xc, i)
        xold[i] = x[i]
    for blk in range(nb):
        lo = blk * n // nb
        hi = (blk + 1) * n // nb
        for t in range(hi - lo):
            _gs_row(indptr, indices, data, split, dinv, x, b, xold, hi - 1 - t)


@njit(parallel=True, cache=True)
def _hybrid_gs(indptr, indices, data, split, dinv, x, b, xold, nb, forward):
    """One hybrid Gauss-Seidel sweep; ``xold`` holds x from before the sweep.

    The rows are in the layout of :func:`_split_rows`: entries in the row's own block
    first (up to ``split[i]``), then those in other blocks, then the diagonal, so the
    inner loops test nothing (the per-entry block test made the sweep 1.7x a product)."""
    n = x.shape[0]
    for blk in prange(nb):
        lo = blk * n // nb
        hi = (blk + 1) * n // nb
        for t in range(hi - lo):
            _gs_row(indptr, indices, data, split, dinv, x, b, xold,
                    lo + t if forward else hi - 1 - t)


@njit(parallel=True, cache=True)
def _split_rows(indptr, indices, data, nb, out_indices, out_data, split, dinv, mid):
    """Reorder each row of a CSR matrix for :func:`_hybrid_gs`: the off-diagonal entries
    whose column lies in the row's block, then the other off-diagonal entries, then the
    diagonal (last). ``mid[i]`` is where the in-block entries with column > i start
    (the rows come sorted, so those with column < i come first). Returns False when a
    row has no diagonal or a zero one."""
    n = indptr.shape[0] - 1
    ok = np.ones(nb, dtype=np.bool_)
    for blk in prange(nb):
        lo = blk * n // nb
        hi = (blk + 1) * n // nb
        for i in range(lo, hi):
            w = indptr[i]
            d = 0.0
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                if j < i and lo <= j:
                    out_indices[w] = j
                    out_data[w] = data[k]
                    w += 1
            mid[i] = w
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                if j > i and j < hi:
                    out_indices[w] = j
                    out_data[w] = data[k]
                    w += 1
            split[i] = w
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                if j < lo or j >= hi:
                    out_indices[w] = j
                    out_data[w] = data[k]
                    w += 1
            for k in range(indptr[i], indptr[i + 1]):
                if indices[k] == i:
                    d += data[k]
            if w + 1 != indptr[i + 1] or d == 0.0:
                ok[blk] = False
                d = 1.0
            else:
                out_indices[w] = i
                out_data[w] = d
            dinv[i] = 1.0 / d
    return ok.all()


@njit(cache=True, inline="always")
def _sum_blocks(part):
    t = 0.0
    for blk in range(N_BLOCKS):
        t += part[blk]
    return t


@njit(parallel=True, cache=True)
def _dot(a, b):
    """a . b summed over N_BLOCKS fixed blocks, then the blocks in order: the same
    rounding with any number of threads."""
    n = a.shape[0]
    part = np.zeros(N_BLOCKS)
    for blk in prange(N_BLOCKS):
        s = 0.0
        for i in range(blk * n // N_BLOCKS, (blk + 1) * n // N_BLOCKS):
            s += a[i] * b[i]
        part[blk] = s
    return _sum_blocks(part)


@njit(parallel=True, cache=True)
def _residual_vec(indptr, indices, data, x, b, out):
    for i in prange(out.shape[0]):
        out[i] = b[i] - _row_dot(indptr, indices, data, x, i)


@njit(parallel=True, cache=True)
def _cg_update(x, r, p, q, alpha):
    """x += alpha p, r -= alpha q; returns |r|^2 (fixed blocks, as :func:`_dot`)."""
    n = x.shape[0]
    part = np.zeros(N_BLOCKS)
    for blk in prange(N_BLOCKS):
        s = 0.0
        for i in range(blk * n // N_BLOCKS, (blk + 1) * n // N_BLOCKS):
            x[i] += alpha * p[i]
            r[i] -= alpha * q[i]
            s += r[i] * r[i]
        part[blk] = s
    return _sum_blocks(part)


@njit(parallel=True, cache=True)
def _cg_direction(p, z, beta):
    for i in prange(p.shape[0]):
        p[i] = z[i] + beta * p[i]


def pcg(A, b, x0, M, rtol, atol, maxiter):
    """Preconditioned conjugate gradients (Hestenes & Stiefel 1952) with the products,
    the V-cycle and the vector updates in parallel Numba kernels (SciPy's ``cg`` spent
    about 0.3 ms per iteration at 58k unknowns in NumPy calls between them).

    Same stopping rule as SciPy's ``cg``: stop when |r| < max(atol, rtol |b|), checked
    before each preconditioner application; ``x0`` None starts from zero. Returns
    ``(x, iterations, |r|, converged)`` with r the recursively updated residual.
    """
    n = b.shape[0]
    b = np.ascontiguousarray(b, dtype=np.float64)
    tol = max(float(atol), float(rtol) * float(np.sqrt(_dot(b, b))))
    x = np.zeros(n) if x0 is None else np.array(x0, dtype=np.float64)
    r = np.empty(n)
    _residual_vec(A.indptr, A.indices, A.data, x, b, r)
    rr = _dot(r, r)
    p = np.empty(n)
    q = np.empty(n)
    rho_prev = 0.0
    for it in range(maxiter):
        if np.sqrt(rr) < tol:
            return x, it, float(np.sqrt(rr)), True
        z = M.matvec_inplace(r)
        rho = _dot(r, z)
        if it == 0:
            p[:] = z
        else:
            _cg_direction(p, z, rho / rho_prev)
        csr_matvec(A.indptr, A.indices, A.data, p, q)
        pq = _dot(p, q)
        if not pq > 0.0:      # breakdown (or NaN): not SPD in this direction
            return x, it + 1, float(np.sqrt(rr)), False
        rr = _cg_update(x, r, p, q, rho / pq)
        rho_prev = rho
    return x, maxiter, float(np.sqrt(rr)), bool(np.sqrt(rr) < tol)


class _Csr:
    """Arrays of a CSR matrix for the kernels. Unsigned indices: Numba then skips the
    negative-index wrap-around test on every gather, which made the product 1.3x slower
    than SciPy's on one thread (with them: equal on one thread, 2.3x faster on two; 57k
    PPE). SciPy's int32 index arrays (non-negative) are reinterpreted as uint32 without
    a copy, and the values are used in place, so the cycle holds no second copy of
    the matrices."""
    __slots__ = ("indptr", "indices", "data", "shape", "split", "mid")

    def __init__(self, M, dtype=np.float64):
        self.split = None
        self.mid = None
        M = M.tocsr()      # rows need not be sorted (the kernels only sum over them)
        self.indptr = _unsigned(M.indptr)
        self.indices = _unsigned(M.indices)
        self.data = M.data if M.data.dtype == dtype and M.data.flags.c_contiguous \
            else np.ascontiguousarray(M.data, dtype=dtype)
        self.shape = M.shape


def _split(a: _Csr, nb: int):
    """A copy of ``a`` in the row layout of :func:`_split_rows`, and 1 / its diagonal."""
    n = a.shape[0]
    out = _Csr.__new__(_Csr)
    out.indptr = a.indptr
    out.shape = a.shape
    out.indices = np.empty_like(a.indices)
    out.data = np.empty_like(a.data)
    out.split = np.empty(n, dtype=a.indptr.dtype)
    out.mid = np.empty(n, dtype=a.indptr.dtype)
    dinv = np.empty(n)
    if not _split_rows(a.indptr, a.indices, a.data, nb, out.indices, out.data, out.split,
                       dinv, out.mid):
        raise ValueError("AMG level with a zero or missing diagonal: Gauss-Seidel undefined")
    return out, dinv


def _unsigned(a):
    a = np.ascontiguousarray(a)
    if a.dtype == np.int32:
        return a.view(np.uint32)
    if a.dtype == np.int64:
        return a.view(np.uint64)
    return a.astype(np.uint64)


class ParallelVCycle:
    """One V-cycle of a pyamg ``MultilevelSolver``'s hierarchy as ``M @ b``.

    Usable wherever SciPy takes a preconditioner (it has ``shape``, ``dtype``,
    ``matvec`` and ``__matmul__``)."""

    def __init__(self, ml, n_blocks: int = N_BLOCKS, dtype=np.float64):
        levels = ml.levels
        nlev = len(levels)
        self.nb = [max(1, min(n_blocks, lv.A.shape[0] // 64)) for lv in levels]
        self.A = []
        self.dinv = []
        for lvl, lv in enumerate(levels):
            a = _Csr(lv.A, dtype)
            if lvl < nlev - 1:
                a, dinv = _split(a, self.nb[lvl])
                self.dinv.append(dinv)
            self.A.append(a)
        self.P = [_Csr(lv.P, dtype) for lv in levels[:-1]]
        self.R = [_Csr(lv.R, dtype) for lv in levels[:-1]]
        self.coarse = np.linalg.pinv(levels[-1].A.toarray(), rcond=COARSE_RCOND, hermitian=True)
        self._work_vectors()

    def _work_vectors(self):
        """Per-level vectors of the cycle and the operator's shape (after self.A is set)."""
        self.x = [np.zeros(a.shape[0]) for a in self.A]
        self.b = [np.zeros(a.shape[0]) for a in self.A]
        self.r = [np.zeros(a.shape[0]) for a in self.A]
        self.xold = [np.zeros(a.shape[0]) for a in self.A]
        n = self.A[0].shape[0]
        self.shape = (n, n)
        self.dtype = np.dtype(np.float64)

    def arrays(self) -> dict:
        """The cycle's arrays by name (for checkpoints): a restart loads the very same
        hierarchy instead of rebuilding it (pyamg's result depends on the order of the
        entries in a row, which the matrix it was built from had and the saved finest
        level, in the smoother's layout, has not)."""
        out = {"nlev": np.array(len(self.A)), "nb": np.array(self.nb), "coarse": self.coarse}
        for lvl, a in enumerate(self.A):
            out[f"A{lvl}_indptr"], out[f"A{lvl}_indices"], out[f"A{lvl}_data"] = \
                a.indptr, a.indices, a.data
            out[f"A{lvl}_n"] = np.array(a.shape[0])
            if lvl < len(self.A) - 1:
                out[f"A{lvl}_split"], out[f"A{lvl}_mid"] = a.split, a.mid
                out[f"dinv{lvl}"] = self.dinv[lvl]
                for name, m in (("P", self.P[lvl]), ("R", self.R[lvl])):
                    out[f"{name}{lvl}_indptr"], out[f"{name}{lvl}_indices"], \
                        out[f"{name}{lvl}_data"] = m.indptr, m.indices, m.data
                    out[f"{name}{lvl}_shape"] = np.array(m.shape)
        return out

    @classmethod
    def from_arrays(cls, st: dict) -> "ParallelVCycle":
        """The cycle saved by :meth:`arrays`."""
        self = cls.__new__(cls)
        nlev = int(st["nlev"])
        self.nb = [int(v) for v in np.asarray(st["nb"])]
        self.coarse = np.asarray(st["coarse"])

        def csr(prefix, shape):
            m = _Csr.__new__(_Csr)
            m.indptr = np.asarray(st[prefix + "_indptr"])
            m.indices = np.asarray(st[prefix + "_indices"])
            m.data = np.asarray(st[prefix + "_data"])
            m.shape = shape
            m.split = m.mid = None
            return m

        self.A, self.P, self.R, self.dinv = [], [], [], []
        for lvl in range(nlev):
            k = int(st[f"A{lvl}_n"])
            a = csr(f"A{lvl}", (k, k))
            if lvl < nlev - 1:
                a.split, a.mid = np.asarray(st[f"A{lvl}_split"]), np.asarray(st[f"A{lvl}_mid"])
                self.dinv.append(np.asarray(st[f"dinv{lvl}"]))
                for name, lst in (("P", self.P), ("R", self.R)):
                    lst.append(csr(f"{name}{lvl}",
                                   tuple(int(v) for v in np.asarray(st[f"{name}{lvl}_shape"]))))
            self.A.append(a)
        self._work_vectors()
        return self

    def level0_matrix(self):
        """The finest level as a SciPy CSR matrix over the cycle's own arrays (rows in
        the smoother's order, so its indices are not sorted): the solver keeps this one
        instead of the assembled matrix, so the finest level is held once."""
        a = self.A[0]
        M = sp.csr_matrix((a.data, a.indices.view(np.int32) if a.indices.dtype == np.uint32
                           else a.indices.view(np.int64),
                           a.indptr.view(np.int32) if a.indptr.dtype == np.uint32
                           else a.indptr.view(np.int64)), shape=a.shape, copy=False)
        M.has_sorted_indices = False
        return M

    def _cycle(self, lvl):
        x, b = self.x[lvl], self.b[lvl]
        if lvl == len(self.A) - 1:
            x[:] = self.coarse @ b
            return
        A, R, P = self.A[lvl], self.R[lvl], self.P[lvl]
        if A.shape[0] <= SERIAL_ROWS:
            _down_serial(A.indptr, A.indices, A.data, A.mid, self.dinv[lvl], self.nb[lvl],
                         x, b, self.r[lvl], R.indptr, R.indices, R.data, self.b[lvl + 1])
            self._cycle(lvl + 1)
            _up_serial(A.indptr, A.indices, A.data, A.split, self.dinv[lvl], self.nb[lvl],
                       x, b, self.xold[lvl], P.indptr, P.indices, P.data, self.x[lvl + 1])
            return
        xold = self.xold[lvl]
        _forward_gs_from_zero(A.indptr, A.indices, A.data, A.mid, self.dinv[lvl], x, b,
                              self.nb[lvl])
        _residual_after_zero_sweep(A.indptr, A.indices, A.data, A.mid, x, self.r[lvl])
        csr_matvec(R.indptr, R.indices, R.data, self.r[lvl], self.b[lvl + 1])
        self._cycle(lvl + 1)
        _prolong_add(P.indptr, P.indices, P.data, self.x[lvl + 1], x)
        _copy(x, xold)
        _hybrid_gs(A.indptr, A.indices, A.data, A.split, self.dinv[lvl], x, b, xold, self.nb[lvl], False)

    def matvec(self, b):
        return self.matvec_inplace(b).copy()

    def matvec_inplace(self, b):
        """M b in the cycle's own buffer (overwritten by the next application)."""
        self.b[0][:] = np.ravel(b)
        self._cycle(0)
        return self.x[0]

    def __matmul__(self, b):
        return self.matvec(b)

    __call__ = matvec


class ParallelMatrix:
    """``A @ x`` with the parallel CSR product, for the Krylov iterations."""

    def __init__(self, A):
        self._A = _Csr(A)
        self.indptr, self.indices, self.data = self._A.indptr, self._A.indices, self._A.data
        self.shape = A.shape
        self.dtype = np.dtype(np.float64)

    def matvec(self, x):
        out = np.empty(self.shape[0])
        csr_matvec(self._A.indptr, self._A.indices, self._A.data,
                   np.ascontiguousarray(np.ravel(x), dtype=np.float64), out)
        return out

    def __matmul__(self, x):
        return self.matvec(x)
