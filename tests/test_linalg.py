import numpy as np
import pytest
import scipy.sparse as sp

from sphehd.linalg import LinearSolver, SolverError, solve


def poisson2d(n):
    e = np.ones(n)
    T = sp.diags([-e, 2 * e, -e], [-1, 0, 1], shape=(n, n))
    return (sp.kron(sp.eye(n), T) + sp.kron(T, sp.eye(n))).tocsr()


@pytest.mark.parametrize("method", ["cg", "bicgstab"])
@pytest.mark.parametrize("amg", ["sa", "rs"])
def test_solve_converges_and_reports(method, amg):
    A = poisson2d(30)
    x_true = np.random.default_rng(0).random(A.shape[0])
    b = A @ x_true
    x, info = solve(A, b, rtol=1e-10, method=method, amg=amg)
    assert np.linalg.norm(x - x_true) / np.linalg.norm(x_true) < 1e-7
    assert info.iterations > 0 and info.residual < 1e-9 and info.setup_s > 0


def test_nonconvergence_raises():
    A = poisson2d(30)
    s = LinearSolver("test", method="cg", rtol=1e-14, maxiter=1)
    with pytest.raises(SolverError, match="did not converge"):
        s.solve(A, np.ones(A.shape[0]))


def test_hierarchy_reused_then_rebuilt_by_age():
    A = poisson2d(20)
    s = LinearSolver("test", method="cg", rtol=1e-8, max_age=3)
    rebuilt = [s.solve(A, np.ones(A.shape[0]) * (k + 1))[1].rebuilt for k in range(7)]
    assert rebuilt == [True, False, False, True, False, False, True]


def test_parallel_vcycle_symmetric_thread_independent_and_effective():
    """The Numba V-cycle (hybrid Gauss-Seidel) is a symmetric operator (CG may use it),
    gives bitwise the same result on 1 and 2 threads, and preconditions CG about as
    well as pyamg's own cycle with the same smoothing sweeps (iterations within 2)."""
    import numba
    import scipy.sparse.linalg as spla

    from sphehd.amg import ParallelMatrix, ParallelVCycle
    from sphehd.linalg import _build_hierarchy
    A = poisson2d(60)
    ml = _build_hierarchy(A, "rs")
    M = ParallelVCycle(ml)
    rng = np.random.default_rng(1)
    u, v = rng.random(A.shape[0]), rng.random(A.shape[0])
    assert abs(u @ (M @ v) - v @ (M @ u)) <= 1e-12 * abs(u @ (M @ v))
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        y1 = M @ v
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        y2 = M @ v
    finally:
        numba.set_num_threads(old)
    assert np.array_equal(y1, y2)
    np.testing.assert_allclose(ParallelMatrix(A) @ v, A @ v, rtol=1e-14)
    b = A @ u
    counts = {}
    for name, prec in (("numba", M), ("pyamg", ml.aspreconditioner(cycle="V"))):
        its = [0]
        x, info = spla.cg(A, b, rtol=1e-10, M=prec, callback=lambda _x: its.__setitem__(0, its[0] + 1))
        assert info == 0
        counts[name] = its[0]
    assert counts["numba"] <= counts["pyamg"] + 2, counts


def test_extrapolated_warm_start_in_state():
    A = poisson2d(20)
    s = LinearSolver("test", method="cg", rtol=1e-10, extrapolate=True)
    for k in range(3):
        s.solve(A, np.ones(A.shape[0]) * (k + 1))
    st = s.state()
    assert "x_prev2" in st and "excess" in st
    t = LinearSolver("test", method="cg", rtol=1e-10, extrapolate=True)
    t.set_state(st)
    b = np.ones(A.shape[0]) * 4
    xa, ia = s.solve(A, b)
    xb, ib = t.solve(A, b)
    assert np.array_equal(xa, xb) and ia.iterations == ib.iterations


def test_amg_setup_failure_is_a_solver_error():
    A = poisson2d(20).tolil()
    A[5, :] = 0.0
    A[:, 5] = 0.0
    A = A.tocsr()
    with pytest.raises(SolverError, match="AMG set-up failed"):
        LinearSolver("bad", method="cg").solve(A, np.ones(A.shape[0]))
