"""Area of an iso-surface of a scalar field sampled on a regular 3D grid."""
from __future__ import annotations

from itertools import permutations

import numpy as np

# Kuhn (Freudenthal) decomposition of the unit cube: one tetrahedron per permutation
# (p0, p1, p2) of the axes, with vertices 0, e_p0, e_p0 + e_p1, e_p0 + e_p1 + e_p2, all
# sharing the main diagonal (0,0,0)-(1,1,1). The decomposition is the same in every
# cube, so the faces of neighbouring cubes are split into the same triangles.
_KUHN = []
for _p in permutations(range(3)):
    _o = np.zeros((4, 3), dtype=np.intp)
    _o[1, _p[0]] = 1
    _o[2, [_p[0], _p[1]]] = 1
    _o[3] = 1
    _KUHN.append(_o)
del _p, _o

# Surface pieces by sign pattern. The pattern code is sum_v 2^v [f_v >= level]; a code
# and its complement 15 - code give the same surface, so the key is min(code, 15-code).
# Each piece is a list of triangles, each triangle three tetrahedron edges (i, j) whose
# crossings are its vertices.
_TRIANGLES = {}
for _key, _a in {1: 0, 2: 1, 4: 2, 7: 3}.items():       # one vertex apart
    _b, _c, _d = (v for v in range(4) if v != _a)
    _TRIANGLES[_key] = (((_a, _b), (_a, _c), (_a, _d)),)
for _key, ((_a, _b), (_c, _d)) in {3: ((0, 1), (2, 3)), 5: ((0, 2), (1, 3)),
                                   6: ((1, 2), (0, 3))}.items():   # two and two
    # quadrilateral (a,c), (a,d), (b,d), (b,c) in cyclic order, split along a diagonal
    _TRIANGLES[_key] = (((_a, _c), (_a, _d), (_b, _d)), ((_a, _c), (_b, _d), (_b, _c)))
del _key, _a, _b, _c, _d


def iso_surface_area(F, spacing, level=0.5) -> float:
    """Area of the surface F = ``level`` of the field ``F`` sampled on a regular grid.

    ``F`` has shape (nx, ny, nz) and holds the values at the nodes
    x_ijk = (i hx, j hy, k hz); ``spacing`` is h (a float) or (hx, hy, hz).

    Method: marching tetrahedra. Every grid cell is split into the 6 tetrahedra of the
    Kuhn (Freudenthal) decomposition, which share the cell's main diagonal and match
    across cell faces. In each tetrahedron the surface is the level set of the linear
    interpolant of the four vertex values: nothing when all four lie on one side of
    ``level``, a triangle when one vertex lies apart from the other three, a planar
    quadrilateral (two triangles) when two lie on each side. Its vertices are the
    linear-interpolation crossings on the tetrahedron's edges. Values equal to
    ``level`` count as above it, so every crossed edge has distinct end values and the
    surface through grid nodes is counted once. The result is the sum of the triangle
    areas.

    The area is exact when F is linear in each tetrahedron (e.g. a plane for a linear
    F). For a smooth surface with non-vanishing gradient of F it converges at second
    order in the spacing. The surface is clipped at the grid's boundary (open pieces
    are not closed). Memory is a few bytes per cell plus arrays over the crossed
    tetrahedra.
    """
    F = np.asarray(F, dtype=float)
    if F.ndim != 3:
        raise ValueError(f"F must be a 3D array, got shape {F.shape}")
    h = np.broadcast_to(np.asarray(spacing, dtype=float), (3,)).copy()
    if np.any(np.array(F.shape) < 2):
        return 0.0
    level = float(level)
    above = (F >= level).view(np.uint8)
    m = tuple(n - 1 for n in F.shape)
    total = 0.0
    for off in _KUHN:
        code = np.zeros(m, dtype=np.uint8)
        for v, (ox, oy, oz) in enumerate(off):
            code |= above[ox:ox + m[0], oy:oy + m[1], oz:oz + m[2]] << np.uint8(v)
        key = np.minimum(code, np.uint8(15) - code)
        idx = np.nonzero(key)
        if idx[0].size == 0:
            continue
        k = key[idx]
        f = np.stack([F[idx[0] + ox, idx[1] + oy, idx[2] + oz] for ox, oy, oz in off],
                     axis=1)
        p = off * h              # vertex positions relative to the tetrahedron's origin
        for kk, tris in _TRIANGLES.items():
            fs = f[k == kk]
            if fs.shape[0] == 0:
                continue

            def crossing(i, j):
                d = fs[:, j] - fs[:, i]
                t = np.divide(level - fs[:, i], d, out=np.full_like(d, 0.5),
                              where=d != 0)
                t = np.clip(t, 0.0, 1.0)
                return p[i] + t[:, None] * (p[j] - p[i])

            for e0, e1, e2 in tris:
                q0 = crossing(*e0)
                cr = np.cross(crossing(*e1) - q0, crossing(*e2) - q0)
                total += 0.5 * np.sqrt(np.einsum("ij,ij->i", cr, cr)).sum()
    return float(total)
