"""Linear systems: CSR assembly results in, solution and statistics out (SPEC 4).

Every solve in the code goes through :func:`solve` (DESIGN principle 11). The Krylov
method (``"bicgstab"`` or ``"cg"``, CG only for SPD systems) is preconditioned by one
V-cycle of a pyamg hierarchy: Ruge-Stuben (``"rs"``, default) or smoothed aggregation
(``"sa"``); the cycle and the Krylov method's products run on all cores
(:mod:`sphehd.amg`). :class:`LinearSolver` keeps the hierarchy across steps (the number of
unknowns is fixed because ghosts fold into their sources) and rebuilds it when it is
``max_age`` solves old, when the iteration count rises above ``rebuild_factor`` times
the count seen right after the last rebuild (plus 2), or when the iterations spent above
that count since the rebuild add up to more than ``rebuild_excess`` (a set-up costs about
as much as 20 V-cycles at 58k unknowns, so a stale hierarchy is kept while its extra
iterations cost less than a new one). Slowly moving particles (the drop cases: 4-5
iterations over 150 steps on one hierarchy) then rebuild rarely and fast flows (Taylor-
Green: 6 to 16 iterations within 50 steps) often. The rule counts iterations, not
seconds, so runs and restarts stay reproducible. The matrix the hierarchy was built
from is part of the solver state, so a restart rebuilds the very same hierarchy.

Singular systems (all-Neumann pressure, SPEC 3): with ``nullspace_constant=True`` the
right-hand side is projected onto the range (its mean is subtracted; the matrix is
symmetric so the range is orthogonal to the constants) and the solution's weighted mean
is removed afterwards.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .amg import ParallelMatrix, ParallelVCycle, pcg


class SolverError(RuntimeError):
    """A linear solve did not converge (message says which system and how far it got)."""


@dataclass
class SolveInfo:
    name: str
    iterations: int
    residual: float      # final relative residual ||b - A x|| / ||b||
    setup_s: float       # AMG setup seconds (0 when the hierarchy was reused)
    solve_s: float
    rebuilt: bool


def csr_from_arrays(data, indices, indptr, n, canonical=True):
    """CSR matrix from arrays. ``canonical``: no duplicate entries (rows need not be
    sorted: :func:`sphehd.operators.assemble_laplacian` leaves the fluid rows unsorted),
    so nothing is summed; else duplicates are summed (sorting the rows)."""
    A = sp.csr_matrix((data, indices, indptr.astype(np.int32) if indptr[-1] < 2**31 else indptr),
                      shape=(n, n), copy=False)
    if canonical:
        A.has_sorted_indices = False
    else:
        A.sum_duplicates()
    return A


def _build_hierarchy(A, amg):
    """pyamg hierarchy of A. pyamg's spectral-radius estimate starts from a random vector
    of NumPy's global generator, so the same matrix gave different hierarchies (and
    restarts that were not bitwise reproducible); we seed it for the build and restore
    the caller's generator state afterwards."""
    import pyamg
    if amg not in ("sa", "rs"):
        raise ValueError(f"amg {amg!r} not in ('sa', 'rs')")
    if amg == "sa" and not A.has_sorted_indices:
        # smoothed aggregation sorts A in place (the step's pattern is shared and
        # read-only); Ruge-Stuben takes the rows unsorted (same hierarchy, no copy:
        # the copy was a third of the set-up's memory peak at 1M particles)
        A = A.sorted_indices()
    state = np.random.get_state()
    np.random.seed(20261214)
    try:
        if amg == "sa":
            return pyamg.smoothed_aggregation_solver(A, symmetry="symmetric", max_coarse=200)
        # One forward Gauss-Seidel sweep before and one backward sweep after keep the
        # V-cycle symmetric (so CG may use it) at half the cost of pyamg's default
        # symmetric sweeps; measured on the 40k Taylor-Green PPE: 7 CG iterations of
        # 7 ms against 6 of 10 ms, and against 14 of 8 ms with smoothed aggregation.
        return pyamg.ruge_stuben_solver(
            A, max_coarse=200,
            presmoother=("gauss_seidel", {"sweep": "forward"}),
            postsmoother=("gauss_seidel", {"sweep": "backward"}))
    finally:
        np.random.set_state(state)


class LinearSolver:
    """A named linear system solved repeatedly (PPE, potential, ...), with AMG reuse."""

    def __init__(self, name, method="bicgstab", amg="sa", rtol=1e-8, maxiter=500,
                 max_age=200, rebuild_factor=1.5, rebuild_excess=20, extrapolate=False):
        if method not in ("bicgstab", "cg"):
            raise ValueError(f"solver method {method!r} not in ('bicgstab', 'cg')")
        if amg not in ("sa", "rs"):
            raise ValueError(f"amg {amg!r} not in ('sa', 'rs')")
        self.name = name
        self.method = method
        self.amg = amg
        self.rtol = rtol
        self.maxiter = maxiter
        self.max_age = max_age
        self.rebuild_factor = rebuild_factor
        self.rebuild_excess = rebuild_excess
        self.excess = 0
        self._M = None
        self.age = 0
        self.base_iters = None
        self.last_iters = 0
        self.A_built = None
        self.x_prev = None
        self.x_prev2 = None
        # Start from the linear extrapolation 2 x_n - x_(n-1) of the last two solutions
        # (a system solved once per step with slowly changing fields): measured over 60
        # steps at resolution 100, PPE iterations 358 -> 332 (Taylor-Green) and
        # 213 -> 129 (ehd_drop) against starting from x_n.
        self.extrapolate = extrapolate

    # --- state for checkpoints -----------------------------------------------------
    def state(self) -> dict:
        st = {"age": self.age, "base_iters": -1 if self.base_iters is None else self.base_iters,
              "last_iters": self.last_iters, "excess": self.excess}
        if self._M is not None:
            # the hierarchy itself: rebuilding it from the saved finest level would not
            # give the same one (see amg.ParallelVCycle.arrays)
            st.update({"amg_" + k: v for k, v in self._M.arrays().items()})
        if self.x_prev is not None:
            st["x_prev"] = self.x_prev
        if self.x_prev2 is not None:
            st["x_prev2"] = self.x_prev2
        return st

    def set_state(self, st: dict) -> None:
        self.age = int(st["age"])
        b = int(st["base_iters"])
        self.base_iters = None if b < 0 else b
        self.last_iters = int(st["last_iters"])
        self.excess = int(st.get("excess", 0))
        if "amg_nlev" in st:
            self._M = ParallelVCycle.from_arrays({k[4:]: v for k, v in st.items()
                                                  if k.startswith("amg_")})
            self.A_built = self._M.level0_matrix()
        elif "A_data" in st:          # checkpoints of earlier versions
            n = int(st["A_n"])
            A = sp.csr_matrix((st["A_data"], st["A_indices"], st["A_indptr"]), shape=(n, n))
            A.has_sorted_indices = False
            self._M = ParallelVCycle(_build_hierarchy(A, self.amg))
            self.A_built = self._M.level0_matrix()
        self.x_prev = st.get("x_prev")
        self.x_prev2 = st.get("x_prev2")

    # --- solve ---------------------------------------------------------------------
    def _needs_rebuild(self, A):
        if self._M is None or self.A_built is None or self.A_built.shape != A.shape:
            return True
        if self.age >= self.max_age:
            return True
        if self.base_iters is not None and \
                self.last_iters > self.rebuild_factor * self.base_iters + 2:
            return True
        if self.excess > self.rebuild_excess:
            return True
        return False

    def solve(self, A, b, x0=None, nullspace_constant=False, weights=None, b_scale=0.0):
        return solve(A, b, x0=x0, nullspace_constant=nullspace_constant, weights=weights,
                     solver=self, b_scale=b_scale)


def _ensure_hierarchy(solver: LinearSolver, A):
    """Build the solver's AMG hierarchy on ``A`` when it is missing or stale; returns
    (rebuilt, set-up seconds)."""
    n = A.shape[0]
    t0 = time.perf_counter()
    if not solver._needs_rebuild(A):
        return False, 0.0
    # The old hierarchy goes first, and pyamg gets A without a copy: at 1M particles
    # the copies made the AMG set-up the memory peak of the step.
    solver._M = None
    solver.A_built = A
    try:
        solver._M = ParallelVCycle(_build_hierarchy(A, solver.amg))
        solver.A_built = solver._M.level0_matrix()
    except (ValueError, ZeroDivisionError, FloatingPointError) as e:
        solver.A_built = None
        raise SolverError(f"{solver.name}: AMG set-up failed ({e}; {n} unknowns, "
                          f"diagonal from {A.diagonal().min():.3e} to "
                          f"{A.diagonal().max():.3e})") from e
    solver.age = 0
    solver.base_iters = None
    solver.excess = 0
    return True, time.perf_counter() - t0


def _count(solver: LinearSolver, iters: int, rebuilt: bool) -> None:
    """Age and iteration bookkeeping that decides the next rebuild."""
    solver.age += 1
    solver.last_iters = iters
    if rebuilt:
        solver.base_iters = iters
    elif solver.base_iters is not None:
        solver.excess += max(0, iters - solver.base_iters)


def solve(A, b, x0=None, rtol=None, method=None, amg=None, nullspace_constant=False,
          weights=None, solver: LinearSolver | None = None, name="system", b_scale=0.0):
    """Solve ``A x = b``; return ``(x, SolveInfo)``; raise :class:`SolverError` on failure.

    ``solver`` carries the method, tolerance and reusable AMG hierarchy; without it a
    one-off solver is made from ``rtol``, ``method`` and ``amg``. ``x0`` defaults to the
    solver's previous solution when the size matches (warm start). ``b_scale`` is the norm
    the right-hand side would have without cancellation (e.g. for the PPE that of
    V |v|/(h dt)); residuals below 1e-10 b_scale count as converged, so a right-hand side
    that is round-off (an exactly divergence-free start) does not chase noise.

    When the hierarchy is (re)built, pyamg works on ``A`` itself (Ruge-Stuben takes its
    rows unsorted) and the cycle keeps its own copy of the finest level in the
    smoother's row layout (``A_built``); ``A`` may be freed after the step.
    """
    if solver is None:
        solver = LinearSolver(name, method=method or "bicgstab", amg=amg or "sa",
                              rtol=1e-8 if rtol is None else rtol)
    n = A.shape[0]
    b = np.asarray(b, dtype=np.float64)
    if nullspace_constant:
        b = b - b.mean()
    rebuilt, setup_s = _ensure_hierarchy(solver, A)
    if x0 is None and solver.x_prev is not None and solver.x_prev.shape[0] == n:
        x0 = solver.x_prev
        if solver.extrapolate and solver.x_prev2 is not None and solver.x_prev2.shape[0] == n:
            x0 = 2.0 * solver.x_prev - solver.x_prev2
    bnorm = float(np.linalg.norm(b))
    t1 = time.perf_counter()
    atol = 1e-10 * float(b_scale)
    if bnorm <= atol:
        x = np.zeros(n)
        iters = 0
        res = 0.0
    else:
        Aop = ParallelMatrix(A)
        if solver.method == "cg":
            x, iters, rnorm, ok = pcg(Aop, b, x0, solver._M, solver.rtol, atol,
                                      solver.maxiter)
            info = 0 if ok else 1
            res = rnorm / bnorm
        else:
            count = [0]

            def cb(_xk):
                count[0] += 1

            x, info = spla.bicgstab(Aop, b, x0=x0, rtol=solver.rtol, atol=atol,
                                    maxiter=solver.maxiter, M=solver._M, callback=cb)
            iters = count[0]
            res = float(np.linalg.norm(b - Aop.matvec(x))) / bnorm
        if not np.all(np.isfinite(x)) or (info != 0 and res * bnorm > 10 * max(solver.rtol * bnorm, atol)):
            raise SolverError(
                f"{solver.name}: {solver.method}+{solver.amg} did not converge "
                f"(info={info}, {iters} iterations, relative residual {res:.3e}, "
                f"tolerance {solver.rtol:.1e}, {n} unknowns)")
    if nullspace_constant:
        if weights is None:
            x = x - x.mean()
        else:
            x = x - np.dot(weights, x) / weights.sum()
    solve_s = time.perf_counter() - t1
    _count(solver, iters, rebuilt)
    solver.x_prev2 = solver.x_prev if solver.extrapolate else None
    solver.x_prev = x.copy()
    return x, SolveInfo(name=solver.name, iterations=iters, residual=res, setup_s=setup_s,
                        solve_s=solve_s, rebuilt=rebuilt)


def solve_coupled(apply, A0, b, x0, solver: LinearSolver, b_scale=0.0, restart=30):
    """Solve a coupled nonsymmetric system K x = b of k blocks of size n, K given by
    ``apply`` (x -> K x), by GMRES preconditioned with the AMG cycle of the SPD block
    ``A0`` (n x n) on each block; return ``(x, SolveInfo)``.

    Used where an SPD block-diagonal part dominates and a smaller coupling ties the
    blocks (the backward-Euler step of the full viscous term: one Helmholtz block per
    velocity component, coupled by grad(mu).grad(v)^T at the interface). The hierarchy
    is kept and rebuilt by the rules of :class:`LinearSolver`; ``b_scale`` as in
    :func:`solve`. Raises :class:`SolverError` when GMRES does not reach the tolerance."""
    n = A0.shape[0]
    N = b.shape[0]
    k = N // n
    if k * n != N:
        raise ValueError(f"{solver.name}: right-hand side of {N} not a multiple of {n}")
    rebuilt, setup_s = _ensure_hierarchy(solver, A0)
    M0 = solver._M

    def prec(r):
        out = np.empty(N)
        for c in range(k):
            out[c * n:(c + 1) * n] = M0.matvec_inplace(r[c * n:(c + 1) * n])
        return out

    t1 = time.perf_counter()
    bnorm = float(np.linalg.norm(b))
    atol = 1e-10 * float(b_scale)
    if bnorm <= atol:
        x, iters, res = np.zeros(N), 0, 0.0
    else:
        Kop = spla.LinearOperator((N, N), matvec=apply, dtype=np.float64)
        Mop = spla.LinearOperator((N, N), matvec=prec, dtype=np.float64)
        count = [0]

        def cb(_res):
            count[0] += 1

        x, info = spla.gmres(Kop, b, x0=x0, rtol=solver.rtol, atol=atol, restart=restart,
                             maxiter=max(1, solver.maxiter // restart), M=Mop, callback=cb,
                             callback_type="pr_norm")
        iters = count[0]
        res = float(np.linalg.norm(b - apply(x))) / bnorm
        if not np.all(np.isfinite(x)) or \
                (info != 0 and res * bnorm > 10 * max(solver.rtol * bnorm, atol)):
            raise SolverError(
                f"{solver.name}: gmres+{solver.amg} (block preconditioner) did not converge "
                f"(info={info}, {iters} iterations, relative residual {res:.3e}, "
                f"tolerance {solver.rtol:.1e}, {N} unknowns)")
    solve_s = time.perf_counter() - t1
    _count(solver, iters, rebuilt)
    return x, SolveInfo(name=solver.name, iterations=iters, residual=res, setup_s=setup_s,
                        solve_s=solve_s, rebuilt=rebuilt)
