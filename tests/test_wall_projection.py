"""The projection step at walls does not amplify any velocity (physics/pressure.py)."""
import dataclasses

import numpy as np
import pytest

from sphehd.boundaries import Box, ScalarBC
from sphehd.cases._common import lattice_particles
from sphehd.materials import Fluid
from sphehd.model import FieldBCs, Model
from sphehd.numerics import Numerics
from sphehd.physics import pressure
from sphehd import timestepping as ts


def projection_matrix(bcs=None, n=16, jitter=0.0):
    """P with v^(n+1) = P v* at frozen positions (no density terms, tight PPE)."""
    dx = 1.0 / n
    num = dataclasses.replace(Numerics(), density_relax=0.0, void_relax=0.0, ppe_rtol=1e-12)
    model = Model(lattice_particles((0.0, 0.0), (1.0, 1.0), dx, jitter=jitter),
                  Box((0.0, 0.0), (1.0, 1.0)), dx, [Fluid(rho=1000.0, mu=1.0)], [],
                  bcs=bcs, numerics=num)
    model.ppe.rtol = 1e-12
    ctx = ts.prepare(model)
    npart = model.particles.n
    dt = 0.01

    def P(v):
        A, b, pmap, _ = pressure.assemble_ppe(model, ctx, v, dt)
        p, _ = model.ppe.solve(A, b, nullspace_constant=not pressure.has_dirichlet(model),
                               weights=model.particles.vol, b_scale=1.0)
        return v + dt * pressure.pressure_acceleration(model, ctx, p, pmap)

    M = np.empty((2 * npart, 2 * npart))
    for k in range(2 * npart):
        e = np.zeros(2 * npart)
        e[k] = 1.0
        M[:, k] = P(e.reshape(npart, 2)).ravel()
    return M


@pytest.mark.parametrize("bcs,jitter,bound", [
    (None, 0.0, 1e-6),
    (FieldBCs(pressure={"y+": ScalarBC("dirichlet", 0.0)}), 0.0, 1e-6),
    (None, 0.1, 4e-4)], ids=["all_neumann", "dirichlet_top", "jittered"])
def test_projection_has_no_eigenvalue_above_one_at_walls(bcs, jitter, bound):
    # Measured on this 16 x 16 lattice in a closed no-slip box, largest |eigenvalue|:
    # 1 + 5e-15 (lattice) and 1.00021 (jitter 0.1: the difference-form gradient and
    # divergence are not exactly adjoint inside the box); the projection-consistent ghost
    # pressure of SPEC 3 gives 1.0435 and 1.059 (docs/decisions.md).
    top = np.abs(np.linalg.eigvals(projection_matrix(bcs, jitter=jitter))).max()
    print("largest |eigenvalue|:", top)
    assert top < 1.0 + bound
