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
