"""A parallel V-cycle on a pyamg hierarchy (SPEC 4: the preconditioner of every solve).

pyamg builds the hierarchy (Ruge-Stuben or smoothed aggregation: the levels' A, P and R);
this module applies one V-cycle of it with Numba kernels that use every core. pyamg's own
cycle runs its Gauss-Seidel sweeps and sparse products on one thread and spends part of
its time in Python (``np.linalg.norm`` three times per cycle); on the 57k-unknown PPE of
``ehd_drop`` the parallel cycle takes about half the time on 2 cores.

Smoother: hybrid Gauss-Seidel (block Jacobi between ``N_BLOCKS`` contiguous row blocks,
Gauss-Seidel inside each block), one forward sweep before the coarse correction and one
backward sweep after it, as in hypre's hybrid smoothers (Yang & Henson, "Parallel
smoothers for algebraic multigrid", 2002). Couplings to other blocks read the values from
the start of the sweep, so the result does not depend on the thread count or the thread
schedule (bitwise reproducible restarts). With R = P^T, the forward/backward pair makes
the cycle a symmetric operator, so CG may use it; the smoother converges in the A-norm
because D minus the off-block couplings stays diagonally dominant for the SPH Laplacians
the code assembles.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

N_BLOCKS = 16     # fixed, so results are independent of the number of threads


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
def _residual(indptr, indices, data, x, b, out):
    # b_i minus each product in turn (not b_i minus the row sum): the rounding the
    # validated runs were made with
    for i in prange(out.shape[0]):
        s = b[i]
        for k in range(indptr[i], indptr[i + 1]):
            s -= data[k] * x[indices[k]]
        out[i] = s


@njit(parallel=True, cache=True)
def _prolong_add(indptr, indices, data, e, x):
    for i in prange(x.shape[0]):
        x[i] += _row_dot(indptr, indices, data, e, i)


@njit(parallel=True, cache=True)
def _copy(src, dst):
    for i in prange(src.shape[0]):
        dst[i] = src[i]


@njit(parallel=True, cache=True)
def _hybrid_gs(indptr, indices, data, dinv, x, b, xold, nb, forward):
    """One hybrid Gauss-Seidel sweep; ``xold`` holds x from before the sweep."""
    n = x.shape[0]
    for blk in prange(nb):
        lo = blk * n // nb
        hi = (blk + 1) * n // nb
        for t in range(hi - lo):
            i = lo + t if forward else hi - 1 - t
            s = b[i]
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                if j == i:
                    continue
                if lo <= j < hi:
                    s -= data[k] * x[j]
                else:
                    s -= data[k] * xold[j]
            x[i] = s * dinv[i]


class _Csr:
    """Arrays of a CSR matrix for the kernels. Unsigned indices: Numba then skips the
    negative-index wrap-around test on every gather, which made the product 1.3x slower
    than SciPy's on one thread (with them: equal on one thread, 2.3x faster on two; 57k
    PPE). SciPy's int32 index arrays (non-negative) are reinterpreted as uint32 without
    a copy, and the values are used in place, so the cycle holds no second copy of
    the matrices."""
    __slots__ = ("indptr", "indices", "data", "shape")

    def __init__(self, M, dtype=np.float64):
        M = M.tocsr()
        if not M.has_sorted_indices:
            M.sort_indices()
        self.indptr = _unsigned(M.indptr)
        self.indices = _unsigned(M.indices)
        self.data = M.data if M.data.dtype == dtype and M.data.flags.c_contiguous \
            else np.ascontiguousarray(M.data, dtype=dtype)
        self.shape = M.shape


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
        self.A = [_Csr(lv.A, dtype) for lv in levels]
        self.P = [_Csr(lv.P, dtype) for lv in levels[:-1]]
        self.R = [_Csr(lv.R, dtype) for lv in levels[:-1]]
        self.dinv = []
        for lv in levels[:-1]:
            d = lv.A.diagonal()
            if np.any(d == 0):
                raise ValueError("AMG level with a zero diagonal: Gauss-Seidel undefined")
            self.dinv.append(1.0 / d)
        self.coarse = np.linalg.pinv(levels[-1].A.toarray())
        self.nb = [max(1, min(n_blocks, a.shape[0] // 64)) for a in self.A]
        self.x = [np.zeros(a.shape[0]) for a in self.A]
        self.b = [np.zeros(a.shape[0]) for a in self.A]
        self.r = [np.zeros(a.shape[0]) for a in self.A]
        self.xold = [np.zeros(a.shape[0]) for a in self.A]
        n = self.A[0].shape[0]
        self.shape = (n, n)
        self.dtype = np.dtype(np.float64)

    def _cycle(self, lvl):
        x, b = self.x[lvl], self.b[lvl]
        if lvl == len(self.A) - 1:
            x[:] = self.coarse @ b
            return
        A, R, P = self.A[lvl], self.R[lvl], self.P[lvl]
        x[:] = 0.0
        xold = self.xold[lvl]
        xold[:] = 0.0
        _hybrid_gs(A.indptr, A.indices, A.data, self.dinv[lvl], x, b, xold, self.nb[lvl], True)
        _residual(A.indptr, A.indices, A.data, x, b, self.r[lvl])
        csr_matvec(R.indptr, R.indices, R.data, self.r[lvl], self.b[lvl + 1])
        self._cycle(lvl + 1)
        _prolong_add(P.indptr, P.indices, P.data, self.x[lvl + 1], x)
        _copy(x, xold)
        _hybrid_gs(A.indptr, A.indices, A.data, self.dinv[lvl], x, b, xold, self.nb[lvl], False)

    def matvec(self, b):
        self.b[0][:] = np.ravel(b)
        self._cycle(0)
        return self.x[0].copy()

    def __matmul__(self, b):
        return self.matvec(b)

    __call__ = matvec


class ParallelMatrix:
    """``A @ x`` with the parallel CSR product, for the Krylov iterations."""

    def __init__(self, A):
        self._A = _Csr(A)
        self.shape = A.shape
        self.dtype = np.dtype(np.float64)

    def matvec(self, x):
        out = np.empty(self.shape[0])
        csr_matvec(self._A.indptr, self._A.indices, self._A.data,
                   np.ascontiguousarray(np.ravel(x), dtype=np.float64), out)
        return out

    def __matmul__(self, x):
        return self.matvec(x)
