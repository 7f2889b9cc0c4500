"""Uniform body force g (momentum equation, SPEC 1).

Time-step bound (SPEC 5): dt <= C_body sqrt(h / |g|), C_body = 0.25 (Monaghan 1992).
"""
from __future__ import annotations

import numpy as np

from .base import Term


class Gravity(Term):
    name = "gravity"

    def __init__(self, g):
        self.g = np.asarray(g, dtype=np.float64)

    def acceleration(self, model, ctx):
        return np.broadcast_to(self.g, (model.particles.n, self.g.size))

    def uniform_acceleration(self, model):
        """g: the PPE's wall ghosts carry its hydrostatic pressure jump
        (:mod:`sphehd.physics.pressure`)."""
        return self.g

    def max_dt(self, model):
        a = float(np.linalg.norm(self.g))
        if a == 0.0:
            return np.inf, "body"
        return model.numerics.c_body * np.sqrt(model.h / a), "body"
