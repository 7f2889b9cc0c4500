"""Physical terms, one per module (DESIGN principle 1).

A momentum term has ``acceleration(model, ctx) -> (n, dim)`` and
``max_dt(model) -> (dt, name)``; the projection stages themselves live in
:mod:`sphehd.timestepping`.
"""
from .gravity import Gravity
from .viscosity import Viscosity

__all__ = ["Gravity", "Viscosity"]
